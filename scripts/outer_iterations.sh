#!/usr/bin/env bash
# The learned guess in every outer iteration (issue 14, lever 2, second half): is it worth
# predicting the later outer iterations too, each from its own residual? Three models on the
# held-out bending rods of docs/learned_warm_start.md, section 1, in one run (so that time ratios
# share the machine's load), then the timed part repeated:
#   models/bending.json                         shipped, no residual input, trained on the first
#                                               outer iteration only
#   out/residual_input/bending_residual.json    scripts/residual_input.sh's model: the residual
#                                               input, first outer iteration only
#   out/outer_iterations/bending_all.json       this script's: the residual input scaled per
#                                               sample (--scale-by-residual) on data of every
#                                               outer iteration (--record-outer-iterations all)
# each with the network in the first outer iteration only (projection(4) in the later ones) and
# in every outer iteration (rodsim evaluate --learned-outer-iterations first,all). The new model
# has models/bending.json's recipe exactly (scripts/train_models.sh's bending data commands and
# seeds, projection_correction, log_energy relative to the base, node weight 0.01, LR 1e-4, 60
# epochs, patience 8, seed 1, 32 x 3 x 2) plus the three data options. Models and tables go to
# out/outer_iterations/ (never to models/). About 25 minutes on the shared 2-core machine, most
# of it training on four times the samples.
# The stage `unscaled` (also run by `all`) trains the same model without --scale-by-residual and
# measures its iteration counts alone (exact, so comparable with the table's): what the scale buys.
# Usage: scripts/outer_iterations.sh [data|train|heldout|timing|table|unscaled|all]  (default all)
#   needs build/bin/rodsim (cmake --build build -j1 --target rodsim)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/with_load.sh
which=${1:-all}
rodsim=./build/bin/rodsim
out=out/outer_iterations
mkdir -p out/data $out
train=out/data/bending_projection_scaled_residual_all_train.bin
validation=out/data/bending_projection_scaled_residual_all_validation.bin
model=$out/bending_all.json
residual_model=out/residual_input/bending_residual.json

if [ "$which" = all ] || [ "$which" = data ]; then
  # The first-iteration residual model, if it is not there yet (its own script's two stages).
  [ -f "$residual_model" ] || { bash scripts/residual_input.sh data; bash scripts/residual_input.sh train; }
  # scripts/train_models.sh's bending data commands plus the residual input with its per-sample
  # scale and every outer iteration recorded (single-threaded on the shared machine).
  for set in train validation; do
    if [ $set = train ]; then count=256 seed=1 file=$train; else count=100 seed=2 file=$validation; fi
    /usr/bin/time -f "$file: %e s" $rodsim generate --scenario bending_rod --trajectories $count \
      --steps 50 --seed $seed --encoding projection_correction --residual-input \
      --scale-by-residual --record-outer-iterations all --system-blocks \
      --cg-tolerances 1e-2,1e-3,1e-4,1e-6 --out "$file" --quiet --threads 1
  done
fi

if [ "$which" = all ] || [ "$which" = train ]; then
  /usr/bin/time -f "$model: %e s" $rodsim train --data "$train" --validation "$validation" \
    --loss log_energy --energy-reference base --node-weight 0.01 --learning-rate 1e-4 \
    --epochs 60 --patience 8 --seed 1 --threads 1 --out "$model" 2> "$out/train.log"
  tail -1 "$out/train.log"
fi

models=models/bending.json,$residual_model,$model
evaluate() {
  $rodsim evaluate --study heldout --scenario bending_rod --models "$models" --scenes 20 \
    --tolerances 1e-6,1e-3,1e-2 --stopping per_step --learned-outer-iterations first,all
}

# Section 1's held-out run (20 bending rods, seed 3, 50 steps, Jacobi-CG, 4 outer iterations).
if [ "$which" = all ] || [ "$which" = heldout ]; then
  with_load $out/heldout_bending.md evaluate
fi

# Times move with the shared machine's load by more than guesses differ: five repeats
# (iteration counts are the same in every repeat; the table checks it).
if [ "$which" = all ] || [ "$which" = timing ]; then
  repeat_with_load 5 $out/timing_bending.md evaluate
fi

# The table: iterations per step in the first and in the later outer iterations (exact), the
# first guess's energy error, the minimum guess time (noise only adds time) and the median (range)
# of the projection time (guess and inference included) relative to zero's.
if [ "$which" = all ] || [ "$which" = table ] || [ "$which" = timing ]; then
  python3 scripts/heldout_table.py $out/timing_bending.md --later > $out/table_bending.md
  cat $out/table_bending.md
fi

# The per-sample scale, ablated: the same data and training without --scale-by-residual.
if [ "$which" = all ] || [ "$which" = unscaled ]; then
  unscaled_train=out/data/bending_projection_residual_all_train.bin
  unscaled_validation=out/data/bending_projection_residual_all_validation.bin
  unscaled=$out/bending_all_unscaled.json
  for set in train validation; do
    if [ $set = train ]; then count=256 seed=1 file=$unscaled_train
    else count=100 seed=2 file=$unscaled_validation; fi
    $rodsim generate --scenario bending_rod --trajectories $count --steps 50 --seed $seed \
      --encoding projection_correction --residual-input --record-outer-iterations all \
      --system-blocks --cg-tolerances 1e-2,1e-3,1e-4,1e-6 --out "$file" --quiet --threads 1
  done
  /usr/bin/time -f "$unscaled: %e s" $rodsim train --data "$unscaled_train" \
    --validation "$unscaled_validation" --loss log_energy --energy-reference base \
    --node-weight 0.01 --learning-rate 1e-4 --epochs 60 --patience 8 --seed 1 --threads 1 \
    --out "$unscaled" 2> "$out/train_unscaled.log"
  tail -1 "$out/train_unscaled.log"
  $rodsim evaluate --study heldout --scenario bending_rod --models "$unscaled" --scenes 20 \
    --tolerances 1e-6,1e-3,1e-2 --stopping per_step --learned-outer-iterations first,all \
    > $out/heldout_unscaled.md
fi
