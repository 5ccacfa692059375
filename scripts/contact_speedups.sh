#!/usr/bin/env bash
# The contact-scene measurement: the two contact scenes of the paper with the zero, previous and
# projection guesses and the shipped learned model in the first outer iteration (later ones: the
# scene's zero guess, or projection with --guess projection);
# CG iterations, projection time (guess + solve) and total time per step, and the speed-up of the
# total time against zero and previous (the paper reports about 10% for the helix on the ground,
# 6% for the two rods). One run per row on a shared machine: iterations are exact, times noisy.
# The paper's setting, which the scenes shipped until they switched to the coupled direct
# projection: Jacobi-CG at rtol 1e-6, contacts as an alternating pass, 4 outer iterations.
# Usage: scripts/contact_speedups.sh   (needs a built tree)
set -euo pipefail
cd "$(dirname "$0")/.."
rodsim=./build/bin/rodsim
summary=$(mktemp)
paper=(--solver cg --preconditioner jacobi --tolerance 1e-6 --contact-projection alternating
       --outer-iterations 4)
printf "| scene | guess | CG it / step | projection ms / step | contacts ms / step | total ms / step | total speed-up vs zero | vs previous |\n"
printf "|---|---|---:|---:|---:|---:|---:|---:|\n"
for pair in "scenes/helix_on_ground.json models/helix.json" "scenes/rod_on_rod.json models/bending.json"; do
  read -r scene model <<<"$pair"
  zero_total=""; previous_total=""
  for run in zero previous projection learned learned+later-projection; do
    label=$run; case $run in learned*) label="$run ($model)";; esac
    case $run in
      learned) args=(--model "$model") ;;
      learned+later-projection) args=(--model "$model" --guess projection) ;;
      *) args=(--guess "$run") ;;
    esac
    "$rodsim" simulate --scene "$scene" "${paper[@]}" "${args[@]}" --quiet --summary "$summary" >/dev/null
    line=$(python3 - "$summary" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
n = d["steps"]; s = d["seconds"]
print(d["iterations"]["total"] / n, 1e3 * (s["guess"] + s["solve"]) / n,
      1e3 * s["contacts"] / n, 1e3 * s["total"] / n)
PY
)
    read -r iterations projection contacts total <<<"$line"
    [ -z "$zero_total" ] && zero_total=$total
    [ "$run" = previous ] && previous_total=$total
    python3 -c "
import sys
z, p, t = float('$zero_total'), float('${previous_total:-$zero_total}'), float('$total')
print('| $scene | $label | %.1f | %.4f | %.4f | %.4f | %.2f | %.2f |' % ($iterations, $projection, $contacts, t, z / t, p / t))"
  done
done
rm -f "$summary"
