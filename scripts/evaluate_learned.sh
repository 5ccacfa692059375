#!/usr/bin/env bash
# The evaluation tables of docs/learned_warm_start.md, each from one rodsim evaluate command, into
# out/evaluation/ (Markdown) with the per-step series as CSV. About 5 minutes on 2 cores.
# Usage: scripts/evaluate_learned.sh   (needs a built tree and the shipped models)
set -euo pipefail
cd "$(dirname "$0")/.."
rodsim=./build/bin/rodsim
out=out/evaluation
mkdir -p $out
bending=models/bending.json,models/bending_mse.json
$rodsim evaluate --study heldout --scenario bending_rod --models $bending --scenes 20 \
  --tolerances 1e-6,1e-3,1e-2 > $out/heldout_bending.md
$rodsim evaluate --study heldout --scenario helix --models models/helix.json --scenes 5 \
  --tolerances 1e-6,1e-3 --stopping per_step > $out/heldout_helix.md
$rodsim evaluate --study discretization --scenario bending_rod --models models/bending.json \
  --tolerances 1e-6,1e-3 --stopping per_step > $out/discretization_bending.md
$rodsim evaluate --study temporal --models models/bending.json --csv $out/temporal.csv \
  > $out/temporal.md
$rodsim evaluate --study stability --models models/bending.json --csv $out/stability.csv \
  > $out/stability.md
