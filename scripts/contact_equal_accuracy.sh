#!/usr/bin/env bash
# The coupled projection against the alternation at equal accuracy (docs/contacts.md, "Equal
# accuracy"): scripts/contact_modes.sh compares them at one cap of 25 outer iterations, where the
# alternation leaves most steps unconverged; here the alternation's cap climbs until its peak rod
# length change is the coupled projection's (within EQUAL_WITHIN), so the two are timed at the
# same error, or until it stalls or runs out of caps: then the closest run is compared.
#
# Per scene: coupled (the shipped setting, direct solver) with multiplier_warm_start none and all;
# then the alternation with the direct solver, and with Jacobi-CG on the two paper scenes (the
# solver they shipped with before they switched to coupled), at caps CAPS. A ladder stops at the
# first cap whose max_relative_length_change is <= EQUAL_WITHIN x the coupled none run's
# ("reached"), or when two raises in a row did not bring it 10% below the best so far ("stalled"),
# or at the last cap. EQUAL_WITHIN is 1.05, not 1: the largest change over rods can be a rod's
# elastic stretch under its load (rod_on_rod's fixed rod, 3.5e-5), which is physics, not error,
# and differs by about a percent between two trajectories; where a scene has at most two rods each
# rod's change is shown.
# Every run passes constraint_tolerance 1e-5 (the default, which the scenes keep) and writes every
# step to a trajectory, from which scripts/contact_penetration.py takes the run's deepest
# penetrations.
# CPU seconds are user time (/usr/bin/time %U), steadier than wall time on the shared machine.
#
# The penetrations: the deepest ground penetration and the deepest overlap of segments of two
# different rods over every step, relative to the radius ("-" where the scene has no ground or only
# one rod: the helix's self contacts are not measured by contact_penetration.py).
#
# Usage: [OUT=dir] [PILE_STEPS=60] [CAPS="25 50 100 200 400"] [SCENES="..."] \
#        scripts/contact_equal_accuracy.sh   (needs build/bin/rodsim; one simulation at a time, nice)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out/contact_equal_accuracy}
PILE_STEPS=${PILE_STEPS:-60}
CAPS=${CAPS:-"25 50 100 200 400"}
SCENES=${SCENES:-"scenes/helix_on_ground.json scenes/rod_on_rod.json scenes/rod_pile.json"}
TOLERANCE=1e-5  # solver.constraint_tolerance's default, passed so that every run states it
EQUAL_WITHIN=${EQUAL_WITHIN:-1.05}
rodsim=build/bin/rodsim
mkdir -p "$OUT"

# run NAME SCENE STEPS ARGS...: one simulation, its summary, trajectory, times and penetrations
# in $OUT/NAME.*; prints nothing. Exit status 3 (non-finite) is recorded, not fatal: the summary
# says "finite": false and the row shows it.
run() {
  local name=$1 scene=$2 steps=$3
  shift 3
  local status=0
  nice -n 10 /usr/bin/time -f '%U %e' -o "$OUT/$name.time" \
    "$rodsim" simulate --scene "$scene" --steps "$steps" --quiet --summary "$OUT/$name.summary.json" \
    --trajectory "$OUT/$name.trajectory.json" --frame-every 1 --constraint-tolerance "$TOLERANCE" "$@" \
    >/dev/null 2>"$OUT/$name.stderr" || status=$?
  if [ "$status" -ne 0 ] && [ "$status" -ne 3 ]; then
    echo "rodsim failed ($status) for $name: $(tail -n 3 "$OUT/$name.stderr")" >&2
    exit 1
  fi
  nice -n 10 python3 scripts/contact_penetration.py "$OUT/$name.trajectory.json" --last "$steps" \
    >"$OUT/$name.penetration"
}

# row NAME SCENE SCENE_LABEL PROJECTION SOLVER START CAP: appends a table row to $OUT/rows.md and a
# machine-readable line (name, scene, length change, CPU s, wall s) to $OUT/runs.tsv.
row() {
  python3 - "$OUT" "$@" <<'PY'
import json, re, sys
out, name, scene_file, scene, projection, solver, start, cap = sys.argv[1:]
s = json.load(open(f"{out}/{name}.summary.json"))
scene_json = json.load(open(scene_file))
c = s["convergence"]
outer = s["series"]["outer_iterations"]
length = max(s["max_relative_length_change"])
user, wall = open(f"{out}/{name}.time").read().split()[-2:]
text = open(f"{out}/{name}.penetration").read()
ground = "%.2g" % float(re.search(r"ground penetration / r:\s*(\S+)", text).group(1))
rod = "%.2g" % float(re.search(r"rod-rod overlap / r:\s*(\S+)", text).group(1))
if "ground" not in scene_json:
    ground = "-"
if len(scene_json["rods"]) < 2:
    rod = "-"
finite = "" if s.get("finite", True) else " (non-finite)"
if len(s["max_relative_length_change"]) <= 2:
    finite += " (%s)" % ", ".join("%.2g" % v for v in s["max_relative_length_change"])
with open(f"{out}/rows.md", "a") as f:
    f.write("| %s | %s | %s | %s | %s | %d/%d | %.2g | %.1f | %.2g%s | %s | %s | %.2f | %.2f |\n" % (
        scene, projection, solver, start, cap, c["unconverged_steps"], s["steps"],
        c["worst_residual"], sum(outer) / len(outer), length, finite, ground, rod,
        float(user), float(wall)))
with open(f"{out}/runs.tsv", "a") as f:
    f.write("%s\t%s\t%s\t%s\t%.6g\t%s\t%s\n" % (name, scene, projection + " " + solver, cap,
                                               length, user, wall))
print(length)
PY
}

: >"$OUT/rows.md"
: >"$OUT/runs.tsv"
: >"$OUT/ladders.md"
for scene in $SCENES; do
  base=$(basename "$scene" .json)
  steps=$(python3 -c "import json, sys; print(json.load(open(sys.argv[1]))['steps'])" "$scene")
  label=$base
  solvers="direct cg"
  if [ "$base" = rod_pile ]; then
    steps=$PILE_STEPS
    label="$base ($steps steps)"
    solvers=direct  # the pile shipped the alternation with its direct solver
  fi
  for start in none all; do
    run "${base}_coupled_$start" "$scene" "$steps" --solver direct --contact-projection coupled \
      --multiplier-warm-start "$start"
    length=$(row "${base}_coupled_$start" "$scene" "$label" coupled direct "$start" 25)
    [ "$start" = none ] && target=$length
  done
  for solver in $solvers; do
    best=""; misses=0; verdict="not reached at the last cap"
    for cap in $CAPS; do
      name="${base}_alternating_${solver}_$cap"
      run "$name" "$scene" "$steps" --solver "$solver" --contact-projection alternating \
        --outer-iterations "$cap"
      length=$(row "$name" "$scene" "$label" alternating "$solver" none "$cap")
      if python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) <= float(sys.argv[3]) * float(sys.argv[2]) else 1)" \
          "$length" "$target" "$EQUAL_WITHIN"; then
        verdict="reached at cap $cap"
        break
      fi
      if [ -z "$best" ] || python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < 0.9 * float(sys.argv[2]) else 1)" \
          "$length" "$best"; then
        best=$length; misses=0
      else
        misses=$((misses + 1))
        if [ "$misses" -ge 2 ]; then
          verdict="stalled at cap $cap (best $(printf %.2g "$best"))"
          break
        fi
      fi
    done
    echo "| $label | alternating, $solver | $(printf %.2g "$target") | $verdict |" >>"$OUT/ladders.md"
  done
done

echo "| scene | projection | solver | multiplier start | cap | unconverged | worst residual | outer it./step | max length change | ground penetration / r | rod-rod overlap / r | CPU s | wall s |"
echo "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
cat "$OUT/rows.md"
echo
echo "| scene | ladder | coupled (none) length change | result (reached: <= $EQUAL_WITHIN x it) |"
echo "|---|---|---:|---|"
cat "$OUT/ladders.md"
echo
# At equal (or the closest reached) length error: the coupled none run against the alternation's
# first run at or below it, else its run with the smallest length change.
echo "| scene | alternation | its cap | its length change (/ coupled none's) | its CPU s | coupled none: length change, CPU s | coupled all: length change, CPU s | alternation CPU / coupled none | / coupled all |"
echo "|---|---|---:|---:|---:|---:|---:|---:|---:|"
python3 - "$OUT/runs.tsv" "$EQUAL_WITHIN" <<'PY'
import sys
within = float(sys.argv[2])
ratio = lambda a, b: "%.2f" % (float(a) / float(b)) if float(b) > 0 else "-"
rows = [line.rstrip("\n").split("\t") for line in open(sys.argv[1])]
scenes = list(dict.fromkeys(r[1] for r in rows))
for scene in scenes:
    mine = [r for r in rows if r[1] == scene]
    none = next(r for r in mine if r[0].endswith("_coupled_none"))
    warm = next(r for r in mine if r[0].endswith("_coupled_all"))
    target = float(none[4])
    for ladder in dict.fromkeys(r[2] for r in mine if r[2].startswith("alternating")):
        runs = [r for r in mine if r[2] == ladder]
        hit = [r for r in runs if float(r[4]) <= within * target]
        pick = hit[0] if hit else min(runs, key=lambda r: float(r[4]))
        print("| %s | %s | %s%s | %.2g (%s) | %.2f | %.2g, %.2f | %.2g, %.2f | %s | %s |" % (
            scene, ladder.replace("alternating ", ""), pick[3], "" if hit else " (closest)",
            float(pick[4]), "%.3g" % (float(pick[4]) / target) if target > 0 else "-", float(pick[5]), float(none[4]), float(none[5]), float(warm[4]),
            float(warm[5]), ratio(pick[5], none[5]), ratio(pick[5], warm[5])))
PY
python3 - "$OUT/runs.tsv" <<'PY'
import sys
rows = [line.split("\t") for line in open(sys.argv[1])]
print("\nTotal CPU of the simulations: %.1f s user, %.1f s wall (%d runs)" % (
    sum(float(r[5]) for r in rows), sum(float(r[6]) for r in rows), len(rows)))
PY
