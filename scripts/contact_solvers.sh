#!/bin/bash
# The coupled projection's two contact solvers on rod piles (docs/contacts.md, "A contact-space
# projected solver"): the active-set loop over S (one CHOLMOD factorisation per set change) and
# the contact-space projected Gauss-Seidel (S_jj factorised once per outer iteration, W formed
# from per-rod solves). Same scene, same build, one run each after the other; prints
# pile_scaling.py's tables (guarantees, stage split, cost per contact) and the contact-space
# counters. PILES picks the piles (pile800 = scenes/rod_pile_resting.json; pile1680 of the
# "Pile scaling" section), STEPS the steps, SOLVERS the contact solvers.
#   OUT=dir STEPS=600 PILES="pile800" bash scripts/contact_solvers.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out/contact_solvers}
STEPS=${STEPS:-600}
SOLVERS=${SOLVERS:-active_set contact_space}
mkdir -p "$OUT"
B=build/bin/rodsim
labels=()
run() {  # pile label, make_pile.py arguments
  local pile=$1
  python3 scripts/make_pile.py --steps "$STEPS" "${@:2}" > "$OUT/$pile.scene.json"
  for solver in $SOLVERS; do
    local label=$pile.$solver
    # Unconverged steps exit 0 (only --strict makes them an error); they are in the table.
    /usr/bin/time -f "%e %U" -o "$OUT/$label.time" \
      "$B" simulate --scene "$OUT/$pile.scene.json" --contact-solver "$solver" \
        --summary "$OUT/$label.json" --trajectory "$OUT/$label.trajectory.json" --quiet > /dev/null
    python3 scripts/contact_penetration.py "$OUT/$label.trajectory.json" --last 3 > "$OUT/$label.pen"
    labels+=("$label")
  done
}
PILES=${PILES:-pile800}
for pile in $PILES; do
  case $pile in
    pile800) run pile800 --layers 8 --rods-per-layer 5 --length 1 --segments 20 ;;
    pile1680) run pile1680 --layers 8 --rods-per-layer 7 --length 1.5 --segments 30 ;;
    *) echo "contact_solvers.sh: unknown pile '$pile' (pile800, pile1680)" >&2; exit 2 ;;
  esac
done
python3 scripts/pile_scaling.py "$OUT" "${labels[@]}"
echo
python3 - "$OUT" "${labels[@]}" <<'PY'
import json, os, sys
out, labels = sys.argv[1], sys.argv[2:]
print("| run | outer iterations | CPU s | numeric factorisations | contact-space solves | "
      "sweeps | sweeps / solve | unconverged inner solves | forming W s | sweeps s | "
      "max constraint violation |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for label in labels:
    with open(os.path.join(out, label + ".json")) as f:
        s = json.load(f)
    with open(os.path.join(out, label + ".time")) as f:
        wall, user = (float(v) for v in f.read().split()[-2:])
    f = s.get("factorization") or {}
    c = s.get("contact_space") or {}
    solves = c.get("solves", 0)
    print("| %s | %d | %.1f | %s | %s | %s | %s | %s | %s | %s | %.2g |" % (
        label, sum(s["series"]["outer_iterations"]), user,
        f.get("factorizations", "-"), solves or "-", c.get("sweeps", "-"),
        "%.1f" % (c["sweeps"] / solves) if solves else "-", c.get("unconverged_solves", "-"),
        "%.2f" % c["forming_seconds"] if c else "-", "%.2f" % c["sweep_seconds"] if c else "-",
        s["max_constraint_violation"]))
PY
