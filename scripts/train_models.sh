#!/usr/bin/env bash
# Regenerates the shipped models from scratch with the project's own commands (data from the
# paper's Table 1 with fixed seeds, then training with a fixed seed). Not run by CI: CI only checks
# that the shipped models load and work. Takes about 6 minutes on 2 cores; retraining gives the
# same weights bit for bit on one machine (seeded data and shuffling, fixed-order reductions);
# with -march=native on AVX-512 the helix data can differ in the last bits between thread counts
# (docs/learned_warm_start.md, "Shipped models").
#   models/bending_mse.json  the paper's recipe: world-frame encoding, dlambda from scratch, MSE
#   models/bending.json      rod-relative positions, the correction to the projection(4) guess,
#                            trained on log10 of the energy-norm error relative to that guess's,
#                            with S stored per sample, on trajectories driven by Jacobi-CG at the
#                            tolerances of run time (docs/learned_warm_start.md)
#   models/helix.json        the same recipe on the helix data set
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
mkdir -p out/data models
rodsim=./build/bin/rodsim

$rodsim generate --scenario bending_rod --trajectories 256 --steps 50 --seed 1 \
  --out out/data/bending_train.bin --quiet
$rodsim generate --scenario bending_rod --trajectories 100 --steps 50 --seed 2 \
  --out out/data/bending_validation.bin --quiet
$rodsim train --data out/data/bending_train.bin --validation out/data/bending_validation.bin \
  --out models/bending_mse.json --epochs 30 --patience 5 --seed 1 --quiet

for scenario in bending_rod helix; do
  name=${scenario%_rod}
  $rodsim generate --scenario $scenario --trajectories 256 --steps 50 --seed 1 \
    --encoding projection_correction --system-blocks --cg-tolerances 1e-2,1e-3,1e-4,1e-6 \
    --out out/data/${name}_projection_train.bin --quiet
  $rodsim generate --scenario $scenario --trajectories 100 --steps 50 --seed 2 \
    --encoding projection_correction --system-blocks --cg-tolerances 1e-2,1e-3,1e-4,1e-6 \
    --out out/data/${name}_projection_validation.bin --quiet
  $rodsim train --data out/data/${name}_projection_train.bin \
    --validation out/data/${name}_projection_validation.bin --loss log_energy \
    --energy-reference base --node-weight 0.01 --learning-rate 1e-4 --epochs 60 --patience 8 \
    --seed 1 --out models/${name}.json --quiet
done
