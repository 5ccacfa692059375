#!/usr/bin/env bash
# Reproduces the "Tried and measured, not shipped" table of docs/learned_warm_start.md: the
# recipes that lost, each trained with the project's commands (same seeds as the shipped models)
# and evaluated on the held-out bending rods. About 12 minutes on 2 cores.
# Usage: scripts/tried_recipes.sh   (needs a built tree)
set -euo pipefail
cd "$(dirname "$0")/.."
rodsim=./build/bin/rodsim
data=out/tried/data; models=out/tried/models
mkdir -p $data $models
generate() {  # name, generate flags...
  local name=$1; shift
  $rodsim generate --scenario bending_rod --trajectories 256 --steps 50 --seed 1 "$@" \
    --system-blocks --out $data/${name}_train.bin --quiet
  $rodsim generate --scenario bending_rod --trajectories 100 --steps 50 --seed 2 "$@" \
    --system-blocks --out $data/${name}_validation.bin --quiet
}
train() {  # model, data name, train flags...
  local model=$1 name=$2; shift 2
  $rodsim train --data $data/${name}_train.bin --validation $data/${name}_validation.bin \
    --seed 1 --quiet --out $models/$model.json "$@"
}
generate paper --encoding paper
generate correction --encoding correction
generate correction_cg --encoding correction --cg-tolerances 1e-2,1e-3,1e-4,1e-6
generate rhs --encoding rhs_scaled
generate projection_cg --encoding projection_correction --cg-tolerances 1e-2,1e-3,1e-4,1e-6
train paper_energy paper --loss energy --epochs 30
train correction_energy correction --loss energy --epochs 30
train correction_cg_energy correction_cg --loss energy --epochs 80 --lr-decay 0.97 --patience 10
train rhs_mse rhs --loss mse --epochs 30
train rhs_mse_energy rhs --initial $models/rhs_mse.json --loss energy --epochs 20 --learning-rate 3e-4
train projection_jacobi projection_cg --loss log_jacobi --energy-reference base --node-weight 0.01 \
  --learning-rate 1e-4 --epochs 30 --patience 8
list=$(ls $models/*.json | grep -v rhs_mse.json | paste -sd, -)
$rodsim evaluate --study heldout --models "$list" --scenes 20 --tolerances 1e-6,1e-3,1e-2 \
  --stopping per_step
