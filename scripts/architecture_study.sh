#!/usr/bin/env bash
# The paper's Figure 4 for this project: trains the bending-rod model of scripts/train_models.sh
# (projection-correction target, log-energy loss) with one architecture parameter varied at a time around the
# paper's (3 blocks, 2 layers, width 32), then evaluates every model on held-out scenes.
# Shorter training than the shipped model (10 epochs) so that it runs in about 5 minutes.
# Usage: scripts/architecture_study.sh   (after scripts/train_models.sh has made the data)
set -euo pipefail
cd "$(dirname "$0")/.."
rodsim=./build/bin/rodsim
data=out/data/bending_projection_train.bin
validation=out/data/bending_projection_validation.bin
mkdir -p out/architecture
models=()
for spec in "1 2 32" "2 2 32" "3 2 32" "5 2 32" "3 1 32" "3 3 32" "3 2 8" "3 2 16" "3 2 64"; do
  read -r blocks layers width <<<"$spec"
  model=out/architecture/b${blocks}_l${layers}_w${width}.json
  $rodsim train --data $data --validation $validation --loss log_energy --energy-reference base \
    --node-weight 0 --learning-rate 1e-4 --epochs 10 --patience 3 \
    --seed 1 --blocks "$blocks" --layers "$layers" --width "$width" --out "$model" --quiet
  models+=("$model")
done
$rodsim evaluate --study architecture --models "$(IFS=,; echo "${models[*]}")" --scenes 20
