#!/bin/bash
# Rod piles of 800 to 4,000 segments coming to rest under the coupled projection with
# warm-started multipliers: the guarantees (length, penetration, convergence), the wall time per
# step and per 1/30 s against the issue's 33 ms, the time per stage, and the cost per step against
# the number of active contacts (docs/contacts.md, "Pile scaling"). PILES picks the piles (default
# all four). Session 12: pile800 takes about 1 minute of CPU for 600 steps; pile1680 spent 65 s
# of CPU in a single step (step 35) and the larger piles did not finish 100 steps in 12 minutes,
# so they are not in the doc's table yet.
#   OUT=dir STEPS=600 PILES="pile800 pile1680" bash scripts/pile_scaling.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out/pile_scaling}
STEPS=${STEPS:-600}
mkdir -p "$OUT"
B=build/bin/rodsim
labels=()
run() {  # label, make_pile.py arguments
  local label=$1
  python3 scripts/make_pile.py --steps "$STEPS" "${@:2}" > "$OUT/$label.scene.json"
  # Unconverged steps exit 0 (only --strict makes them an error); they are in the table.
  /usr/bin/time -f "%e %U" -o "$OUT/$label.time" \
    "$B" simulate --scene "$OUT/$label.scene.json" --summary "$OUT/$label.json" \
      --trajectory "$OUT/$label.trajectory.json" --quiet > /dev/null
  python3 scripts/contact_penetration.py "$OUT/$label.trajectory.json" --last 3 > "$OUT/$label.pen"
  labels+=("$label")
}
PILES=${PILES:-pile800 pile1680 pile3200 pile4000}
for pile in $PILES; do
  case $pile in
    pile800) run pile800 --layers 8 --rods-per-layer 5 --length 1 --segments 20 ;;  # = rod_pile_resting
    pile1680) run pile1680 --layers 8 --rods-per-layer 7 --length 1.5 --segments 30 ;;
    pile3200) run pile3200 --layers 8 --rods-per-layer 10 --length 2 --segments 40 ;;
    pile4000) run pile4000 --layers 10 --rods-per-layer 10 --length 2 --segments 40 ;;
    *) echo "pile_scaling.sh: unknown pile '$pile' (pile800, pile1680, pile3200, pile4000)" >&2; exit 2 ;;
  esac
done
python3 scripts/pile_scaling.py "$OUT" "${labels[@]}"
