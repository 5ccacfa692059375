#!/usr/bin/env bash
# The step's whole correction (issue 14, lever 2, its other half): instead of a guess for every
# outer iteration, predict the step's final accumulated multipliers once, start the step there
# (through solver.multiplier_warm_start "all" and its merit safeguard) and let the outer
# iterations correct from it. On the held-out bending rods of docs/learned_warm_start.md,
# section 1, in one run (so that time ratios share the machine's load), then the timed part
# repeated:
#   zero, projection(4)                         the per-iteration guesses, lambda = 0 at the start
#   previous multipliers                        the classical whole-step start: the previous
#                                               step's final lambda (rodsim evaluate
#                                               --multiplier-warm-start all), with zero and with
#                                               projection(4) in every outer iteration, each
#                                               with per_step's rtol measured from the start's
#                                               b and from the cold start's (--tolerance-reference
#                                               warm,cold: a good start makes the first b small,
#                                               which tightens the step's targets)
#   out/whole_step/bending_step.json            this script's model: the step's final lambda as a
#                                               correction to the previous step's (rodsim generate
#                                               --encoding step_correction) with the residual
#                                               input scaled per sample, as the start (rodsim
#                                               evaluate --step-models), with zero and with
#                                               projection(4) in every outer iteration, both
#                                               tolerance references
#   oracle step start                           the bound: each step starts from the final lambda
#                                               of the same step taken by the direct solver
#                                               (rodsim evaluate --step-oracle; its time means
#                                               nothing)
#   out/outer_iterations/bending_all.json       scripts/outer_iterations.sh's model in every outer
#                                               iteration, if it is there (the `every` stage makes
#                                               it with that script's data and training commands)
# The new model has models/bending.json's recipe (scripts/train_models.sh's bending data commands
# and seeds, log_energy relative to the base, node weight 0.01, LR 1e-4, 60 epochs, patience 8,
# seed 1, 32 x 3 x 2) with the step target, --residual-input and --scale-by-residual. Models and
# tables go to out/whole_step/ (never to models/); everything single-threaded.
# Usage: scripts/whole_step.sh [data|train|every|heldout|timing|table|all]  (default all; `every`
#   is not part of `all`: 13 minutes of training)
#   needs build/bin/rodsim (cmake --build build -j1 --target rodsim)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/with_load.sh
which=${1:-all}
rodsim=${RODSIM:-./build/bin/rodsim}
out=out/whole_step
mkdir -p out/data $out
train=out/data/bending_step_scaled_residual_train.bin
validation=out/data/bending_step_scaled_residual_validation.bin
model=$out/bending_step.json
every_model=out/outer_iterations/bending_all.json

if [ "$which" = all ] || [ "$which" = data ]; then
  # scripts/train_models.sh's bending data commands with the step target and the scaled residual
  # input (its base: the previous step's final lambda; its system: the first outer iteration's).
  for set in train validation; do
    if [ $set = train ]; then count=256 seed=1 file=$train; else count=100 seed=2 file=$validation; fi
    /usr/bin/time -f "$file: %e s" $rodsim generate --scenario bending_rod --trajectories $count \
      --steps 50 --seed $seed --encoding step_correction --residual-input --scale-by-residual \
      --system-blocks --cg-tolerances 1e-2,1e-3,1e-4,1e-6 --out "$file" --quiet --threads 1
  done
fi

if [ "$which" = all ] || [ "$which" = train ]; then
  /usr/bin/time -f "$model: %e s" $rodsim train --data "$train" --validation "$validation" \
    --loss log_energy --energy-reference base --node-weight 0.01 --learning-rate 1e-4 \
    --epochs 60 --patience 8 --seed 1 --threads 1 --out "$model" 2> "$out/train.log"
  tail -1 "$out/train.log"
fi

# The every-outer-iteration model, with scripts/outer_iterations.sh's own data and train commands
# (its data stage would also make scripts/residual_input.sh's model, which this table omits).
if [ "$which" = every ]; then
  mkdir -p out/outer_iterations
  for set in train validation; do
    if [ $set = train ]; then count=256 seed=1; else count=100 seed=2; fi
    file=out/data/bending_projection_scaled_residual_all_$set.bin
    /usr/bin/time -f "$file: %e s" $rodsim generate --scenario bending_rod --trajectories $count \
      --steps 50 --seed $seed --encoding projection_correction --residual-input \
      --scale-by-residual --record-outer-iterations all --system-blocks \
      --cg-tolerances 1e-2,1e-3,1e-4,1e-6 --out "$file" --quiet --threads 1
  done
  /usr/bin/time -f "$every_model: %e s" $rodsim train \
    --data out/data/bending_projection_scaled_residual_all_train.bin \
    --validation out/data/bending_projection_scaled_residual_all_validation.bin \
    --loss log_energy --energy-reference base --node-weight 0.01 --learning-rate 1e-4 \
    --epochs 60 --patience 8 --seed 1 --threads 1 --out "$every_model" \
    2> out/outer_iterations/train.log
  tail -1 out/outer_iterations/train.log
fi

models=models/bending.json
served=first
if [ -f "$every_model" ]; then models=$every_model served=all; fi
evaluate() {
  $rodsim evaluate --study heldout --scenario bending_rod --models "$models" \
    --learned-outer-iterations $served --scenes 20 --tolerances 1e-6,1e-3,1e-2 \
    --stopping per_step --multiplier-warm-start all --step-models "$model" --step-oracle \
    --tolerance-reference warm,cold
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
# first guess's energy error, the minimum guess time (the whole start's, inference included) and
# the median (range) of the projection time relative to zero's; then the starts kept and undone.
if [ "$which" = all ] || [ "$which" = table ] || [ "$which" = timing ]; then
  { python3 scripts/heldout_table.py $out/timing_bending.md --later
    echo
    sed -n '/^Whole-step starts/,/^Direct solver/p' $out/heldout_bending.md | grep -v '^Direct'
  } > $out/table_bending.md
  cat $out/table_bending.md
fi
