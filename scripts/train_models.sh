#!/usr/bin/env bash
# Regenerates the shipped models from scratch with the project's own commands (data from the
# paper's Table 1 with fixed seeds, then training with a fixed seed). Not run by CI: CI only checks
# that the shipped models load and work. Takes about 2 minutes on 2 cores.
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
