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
#   models/tree.json         the same recipe on rod trees (rodsim generate --scenario tree: depth,
#                            branching, angle, taper, E and segments drawn per trajectory); its
#                            own entry, run alone with `scripts/train_models.sh tree` (about 20
#                            minutes of CPU on 2 cores; docs/learned_warm_start.md, "Assemblies")
#   models/net.json          the same recipe on rod nets (rodsim generate --scenario net: rows,
#                            columns, spacing, segments per cell, radius, E and pinning drawn per
#                            trajectory; exact targets from the block Cholesky through the loops);
#                            its own entry, run alone with `scripts/train_models.sh net` (about
#                            11 minutes on the shared 2-core machine: 29 s of data, 10.5 minutes
#                            of training; docs/learned_warm_start.md, section 9)
# Usage: scripts/train_models.sh [all|rods|tree|net]   (default all)
set -euo pipefail
cd "$(dirname "$0")/.."
which=${1:-all}
bash scripts/build.sh
mkdir -p out/data models
rodsim=./build/bin/rodsim

if [ "$which" = all ] || [ "$which" = rods ]; then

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
fi

# An assembly model (tree or net): CG-driven data with exact targets from rodsim generate
# --scenario $1, seeds 1 (training) and 2 (validation; held-out evaluation uses seed 3), 96 + 24
# trajectories of 40 steps, learning rate 3e-6. Progress is printed (no --quiet): minutes.
train_assembly() {
  local name=$1
  $rodsim generate --scenario "$name" --trajectories 96 --steps 40 --seed 1 \
    --encoding projection_correction --system-blocks --cg-tolerances 1e-2,1e-3,1e-4,1e-6 \
    --out "out/data/${name}_projection_train.bin" --quiet
  $rodsim generate --scenario "$name" --trajectories 24 --steps 40 --seed 2 \
    --encoding projection_correction --system-blocks --cg-tolerances 1e-2,1e-3,1e-4,1e-6 \
    --out "out/data/${name}_projection_validation.bin" --quiet
  $rodsim train --data "out/data/${name}_projection_train.bin" \
    --validation "out/data/${name}_projection_validation.bin" --loss log_energy \
    --energy-reference base --node-weight 0.01 --learning-rate 3e-6 --epochs 150 --patience 20 \
    --seed 1 --out "models/${name}.json"
}

if [ "$which" = all ] || [ "$which" = tree ]; then
  # Trees: learning rate 3e-6, not the rods' 1e-4: on trees every rate from 1e-4 to 1e-6 made the
  # first epoch's guess worse than projection(4) (log10 energy ratio +1 to +4), 3e-6 recovered
  # furthest (+0.12 best validation in 60 epochs on a 32-trajectory set; best seen: 1e-4 +1.1 in
  # 15 epochs, 1e-5 +0.36 in 22, 1e-6 +0.30 in 10, a multilevel network (--levels 3) at 3e-6
  # +0.29 in 25).
  train_assembly tree
fi

if [ "$which" = all ] || [ "$which" = net ]; then
  # Nets: the trees' recipe. As on trees the first epoch's guess is worse than projection(4)
  # (+0.50 validation) and training crawls back (best +0.18 at epoch 95 of 115); the rods' 1e-4
  # gave +1.73 after one epoch and a best of +0.81 at epoch 7 of 15.
  train_assembly net
fi
