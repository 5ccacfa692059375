#!/usr/bin/env bash
# Prints CG iterations and projection time per step on one scene for every classical guess and
# the shipped learned model, at two tolerances (the first table of docs/learned_warm_start.md).
# Usage: scripts/compare_guesses.sh [scene.json] [model.json]   (needs a built tree)
set -euo pipefail
cd "$(dirname "$0")/.."
scene=${1:-scenes/bending_rod.json}
model=${2:-models/bending.json}
rodsim=./build/bin/rodsim
summary=$(mktemp)
scaled=$(mktemp --suffix=.json)
python3 - "$scene" "$scaled" <<'PY'
import json, sys
scene = json.load(open(sys.argv[1]))
scene.setdefault("warm_start", {})["energy_optimal_scaling"] = True
json.dump(scene, open(sys.argv[2], "w"))
PY
printf "%-8s %-34s %12s %14s %14s\n" rtol guess "CG it/step" "solve ms/step" "guess ms/step"
for tolerance in 1e-6 1e-3; do
  for run in zero previous extrapolation projection learned learned+scale; do
    case $run in
      learned) args=(--scene "$scene" --model "$model") ;;
      learned+scale) args=(--scene "$scaled" --model "$model") ;;
      *) args=(--scene "$scene" --guess "$run") ;;
    esac
    "$rodsim" simulate "${args[@]}" --tolerance "$tolerance" --quiet --summary "$summary" >/dev/null
    python3 - "$summary" "$tolerance" "$run" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
steps = d["steps"]
print("%-8s %-34s %12.1f %14.4f %14.4f" % (sys.argv[2], sys.argv[3] + " (" + d["warm_start"] + ")",
      d["iterations"]["total"] / steps, 1e3 * d["seconds"]["solve"] / steps,
      1e3 * d["seconds"]["guess"] / steps))
PY
  done
done
rm -f "$summary" "$scaled"
