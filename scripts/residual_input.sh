#!/usr/bin/env bash
# The residual input (issue 14, lever 2): models/bending.json's recipe from scripts/train_models.sh
# (the same data commands and seeds, projection_correction, log_energy loss relative to the base,
# node weight 0.01, LR 1e-4, 60 epochs, patience 8, seed 1) with `rodsim generate
# --residual-input`, which adds D_j^-1 (b - S x_base)_j per joint to the edge inputs
# (rod/rod_graph.h). About 5 minutes on the shared 2-core machine (training: 231 s).
# The new model is evaluated on the held-out scenes of docs/learned_warm_start.md, section 1, in
# one run together with models/bending.json (so that time ratios share the machine's load), then
# the timed part is repeated. Models and tables go to out/residual_input/ (never to models/).
# Usage: scripts/residual_input.sh [data|train|heldout|timing|table|all]   (default all)
#   needs build/bin/rodsim (cmake --build build -j1 --target rodsim)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/with_load.sh
which=${1:-all}
rodsim=./build/bin/rodsim
out=out/residual_input
mkdir -p out/data $out
train=out/data/bending_projection_residual_train.bin
validation=out/data/bending_projection_residual_validation.bin
model=$out/bending_residual.json

if [ "$which" = all ] || [ "$which" = data ]; then
  # scripts/train_models.sh's bending data commands plus --residual-input (single-threaded on the
  # shared machine; bending-rod data do not depend on the thread count).
  /usr/bin/time -f "$train: %e s" $rodsim generate --scenario bending_rod --trajectories 256 \
    --steps 50 --seed 1 --encoding projection_correction --residual-input --system-blocks \
    --cg-tolerances 1e-2,1e-3,1e-4,1e-6 --out "$train" --quiet --threads 1
  /usr/bin/time -f "$validation: %e s" $rodsim generate --scenario bending_rod --trajectories 100 \
    --steps 50 --seed 2 --encoding projection_correction --residual-input --system-blocks \
    --cg-tolerances 1e-2,1e-3,1e-4,1e-6 --out "$validation" --quiet --threads 1
fi

if [ "$which" = all ] || [ "$which" = train ]; then
  /usr/bin/time -f "$model: %e s" $rodsim train --data "$train" --validation "$validation" \
    --loss log_energy --energy-reference base --node-weight 0.01 --learning-rate 1e-4 \
    --epochs 60 --patience 8 --seed 1 --threads 1 --out "$model" 2> "$out/train.log"
  tail -1 "$out/train.log"
fi

models=models/bending.json,$model

# Section 1's held-out run (20 bending rods, seed 3, 50 steps, Jacobi-CG, 4 outer iterations)
# with both models: every guess at the three tolerances, per_step.
if [ "$which" = all ] || [ "$which" = heldout ]; then
  with_load $out/heldout_bending.md $rodsim evaluate --study heldout --scenario bending_rod \
    --models "$models" --scenes 20 --tolerances 1e-6,1e-3,1e-2 --stopping per_step
fi

# Times move with the shared machine's load by more than guesses differ, so the run at each
# tolerance is repeated (iteration counts are the same in every repeat; checked by the table).
if [ "$which" = all ] || [ "$which" = timing ]; then
  repeat_with_load 5 $out/timing_bending.md $rodsim evaluate --study heldout \
    --scenario bending_rod --models "$models" --scenes 20 --tolerances 1e-6,1e-3,1e-2 \
    --stopping per_step
fi

# The table: iteration counts (exact, the same in every run) and, per guess, the minimum guess
# time (noise only adds time) and the median (range) of the projection ratio to zero.
if [ "$which" = all ] || [ "$which" = table ] || [ "$which" = timing ]; then
  python3 scripts/heldout_table.py $out/timing_bending.md > $out/table_bending.md
  cat $out/table_bending.md
fi
