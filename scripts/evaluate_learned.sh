#!/usr/bin/env bash
# The evaluation tables of docs/learned_warm_start.md, each from one rodsim evaluate command, into
# out/evaluation/ (Markdown) with the per-step series as CSV, including the architecture study,
# the contact scenes and the Ceres starts. About 10 minutes on 2 cores.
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
  --tolerances 1e-6,1e-3 > $out/discretization_bending.md
$rodsim evaluate --study discretization --scenario helix --models models/helix.json \
  --tolerances 1e-6 --stopping per_step > $out/discretization_helix.md
$rodsim evaluate --study temporal --models models/bending.json --csv $out/temporal.csv \
  > $out/temporal.md
$rodsim evaluate --study stability --models models/bending.json --csv $out/stability.csv \
  > $out/stability.md
bash scripts/architecture_study.sh > $out/architecture.md
bash scripts/contact_speedups.sh > $out/contacts.md

# The Ceres step's starts: the Ceres step on the bending rod from p*, from p* + the previous step's
# correction, and from p* + a network's dp (50 steps).
{
  printf "| Ceres start | model | LM iterations / step | guess ms / step | step ms / step |\n|---|---|---:|---:|---:|\n"
  scene=$(mktemp --suffix=.json)
  summary=$(mktemp)
  for run in "inertial -" "previous_correction -" "predicted_correction models/bending_mse.json"; do
    read -r start model <<<"$run"
    python3 - "$start" "$scene" <<'PY'
import json, sys
s = json.load(open("scenes/bending_rod_ceres.json"))
s["solver"]["start"] = sys.argv[1]; s["steps"] = 50
json.dump(s, open(sys.argv[2], "w"))
PY
    args=(); [ "$model" != - ] && args=(--model "$model")
    $rodsim simulate --scene "$scene" "${args[@]}" --quiet --summary "$summary" >/dev/null
    python3 - "$summary" "$start" "$model" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); n = d["steps"]; s = d["seconds"]
print("| %s | %s | %.1f | %.4f | %.3f |" % (sys.argv[2], sys.argv[3], d["iterations"]["total"] / n,
      1e3 * s["guess"] / n, 1e3 * s["total"] / n))
PY
  done
  rm -f "$scene" "$summary"
} > $out/ceres_starts.md

# The figures of docs/learned_warm_start.md.
mkdir -p docs/figures
python3 scripts/plots.py series $out/temporal.csv docs/figures/temporal_bending.svg --window 20 \
  --title "CG iterations per step (bending rod, N = 30, rtol 1e-6, per_step; mean over 20 steps)" \
  --ylabel "CG iterations / step"
python3 scripts/plots.py series $out/stability.csv docs/figures/stability_bending.svg --log \
  --title "Relative rod length (bending rod, N = 30): solver kept vs network alone" \
  --ylabel "length / initial length"
$rodsim evaluate --study pareto --models models/bending.json --csv $out/pareto.csv \
  > $out/pareto.md
python3 scripts/plots.py pareto $out/pareto.csv docs/figures/pareto_bending_deviation.svg \
  --title "Bending rod N = 30: time per step against the deviation from the direct solver"
python3 scripts/plots.py pareto $out/pareto.csv docs/figures/pareto_bending_violation.svg \
  --y max_violation --title "Bending rod N = 30: time per step against the constraint violation"
$rodsim evaluate --study pareto --scenario helix --models models/helix.json --csv $out/pareto_helix.csv \
  > $out/pareto_helix.md
python3 scripts/plots.py pareto $out/pareto_helix.csv docs/figures/pareto_helix_deviation.svg \
  --title "Helix N = 50: time per step against the deviation from the direct solver"
