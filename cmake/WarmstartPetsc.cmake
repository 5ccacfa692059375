# Finds Debian's PETSc (pkg-config module "petsc", package petsc-dev) and the MPI it was built
# with (cmake/WarmstartPetscLibrary.cmake, shared with the installed package), for the optional
# PETSc plugin (petsc/, target warmstart_petsc) and its tests and programs.
# Defines the imported targets warmstart::petsc_library and MPI::MPI_C and sets WARMSTART_HAVE_PETSC;
# when either is missing, or WARMSTART_WITH_PETSC is OFF, it says so and the plugin is left out:
# nothing else in the project depends on it.
# Also sets WARMSTART_MPIEXEC (the launcher, e.g. /usr/bin/mpiexec) and WARMSTART_MPI_TEST_ENVIRONMENT
# (what OpenMPI needs to run tests as root and with more ranks than it detects slots, as on CI).
option(WARMSTART_WITH_PETSC "Build the PETSc plugin when PETSc and MPI are found" ON)
set(WARMSTART_HAVE_PETSC OFF)
if(NOT WARMSTART_WITH_PETSC)
  message(STATUS "warmstart_petsc: not built (WARMSTART_WITH_PETSC=OFF); the rest of the project "
                 "does not depend on it")
  return()
endif()
# warmstart::petsc_library: the same definition the installed package uses.
include(WarmstartPetscLibrary)
if(NOT WARMSTART_PETSC_LIBRARY_FOUND)
  message(STATUS "warmstart_petsc: not built: ${WARMSTART_PETSC_LIBRARY_REASON}; the rest of the "
                 "project does not depend on it")
  return()
endif()
# The tests and programs also need the launcher.
if(NOT MPIEXEC_EXECUTABLE)
  message(STATUS "warmstart_petsc: not built: PETSc ${PETSC_VERSION} found but no MPI for C with "
                 "a launcher (install openmpi-bin and libopenmpi-dev); the rest of the project "
                 "does not depend on it")
  return()
endif()
set(WARMSTART_HAVE_PETSC ON)
set(WARMSTART_MPIEXEC ${MPIEXEC_EXECUTABLE})
# OpenMPI refuses to run as root without both variables, and refuses more ranks than the slots it
# detects (a container may report fewer than its cores) without the oversubscribe setting; in
# containers that forbid ptrace its shared-memory transport's single-copy mode fails, so the
# tests use the copy-in/copy-out mode. Other MPI implementations ignore these variables.
set(WARMSTART_MPI_TEST_ENVIRONMENT OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_btl_vader_single_copy_mechanism=none)
message(STATUS "warmstart_petsc: PETSc ${PETSC_VERSION} with MPI (${MPIEXEC_EXECUTABLE})")
