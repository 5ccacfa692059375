#!/bin/bash
# Alternating against coupled on the shipped contact scenes (docs/contacts.md).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p "${OUT:-out/contact_modes}"
echo "| scene | mode | unconverged | worst residual | outer it./step | max length change | s |"
echo "|---|---|---|---|---|---|---|"
B=build/bin/rodsim
row() {  # scene, label, extra args
  local out=${OUT:-out/contact_modes}/$(basename $1 .json)_$2.json
  local start end
  start=$(date +%s.%N)
  # Unconverged steps exit 0 (only --strict makes them an error); a bad input stops the script.
  "$B" simulate --scene "$1" --summary "$out" --quiet --outer-iterations 25 "${@:3}" > /dev/null 2>&1
  end=$(date +%s.%N)
  python3 - "$out" "$1" "$2" "$(python3 -c "print('%.2f' % ($end - $start))")" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); c = s['convergence']; se = s['series']
outer = sum(se['outer_iterations']) / len(se['outer_iterations'])
print('| %s | %s | %d/%d | %.2g | %.1f | %.2g | %s |' % (sys.argv[2].split('/')[-1], sys.argv[3], c['unconverged_steps'], s['steps'], c['worst_residual'], outer, max(s['max_relative_length_change']), sys.argv[4]))
PY
}
# The alternation as the scenes shipped it before they switched to coupled (Jacobi-CG for the
# paper's two scenes, direct for the pile), with the same cap of 25.
for sc in scenes/helix_on_ground.json scenes/rod_on_rod.json; do
  row $sc alternating --solver cg --contact-projection alternating
  row $sc coupled --solver direct --contact-projection coupled
done
row scenes/rod_pile.json alternating --steps 60 --contact-projection alternating
row scenes/rod_pile.json coupled --steps 60 --solver direct --contact-projection coupled
