#!/usr/bin/env bash
# Remakes the tables of docs/petsc.md: the heat equation and the net's rod projection systems
# under PETSc's guesses and the library's (the rod runs include the rod network per rank,
# "learned", with models/net.json), on 1 and 2 ranks (about 25 minutes on a loaded 2-core
# machine). Needs the build with the PETSc plugin (scripts/install_deps.sh --test, then
# scripts/build.sh). OpenMPI as root needs the two variables; yield_when_idle keeps waiting ranks
# from spinning when the machine has fewer free cores than ranks.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_mpi_yield_when_idle=1
for ranks in 1 2; do
  echo "== mpiexec -n $ranks build/bin/petsc_sequences -problem rod -steps 30 -repeats 2"
  mpiexec -n "$ranks" build/bin/petsc_sequences -problem rod -steps 30 -repeats 2
done
for ranks in 1 2; do
  echo "== mpiexec -n $ranks build/bin/petsc_sequences -grid 160 -steps 40 -repeats 3"
  mpiexec -n "$ranks" build/bin/petsc_sequences -grid 160 -steps 40 -repeats 3
done
