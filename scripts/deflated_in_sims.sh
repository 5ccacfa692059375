#!/usr/bin/env bash
# Prints CG iterations and projection time per step of the rod simulator for plain Jacobi-CG and
# deflated CG (its recycled space kept across the outer iterations and steps of the run), each
# from the zero guess and from projection(4): the table of docs/warmstart.md, "Recycled Krylov
# spaces in the simulators". The projection time is the guess plus the solves, the recycled
# space's set-up and harvest included (they are inside each solve's time); assembling S is the
# same for every row and left out.
# Usage: scripts/deflated_in_sims.sh [build dir] [k ...]   (default: build, k = 8 32)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
shift || true
dimensions=("$@")
[ ${#dimensions[@]} -gt 0 ] || dimensions=(8 32)
rodsim=$build/bin/rodsim
summary=$(mktemp --suffix=.json)
trap 'rm -f "$summary"' EXIT

# scene, steps, guesses, extra flags (net.json ships with direct: the rows choose the solver).
# Every classical guess on the single rods; zero and projection(4) on the long runs.
# The net's row was measured while net.json shipped with alternating contacts (docs/warmstart.md):
# its contacts stay a separate pass here, so S keeps the joints' rows that the recycled space is of.
scenes=("scenes/net.json|50|zero projection|--contact-projection alternating"
        "scenes/bending_rod.json|100|zero previous extrapolation projection|"
        "scenes/helix.json|100|zero previous extrapolation projection|"
        "scenes/helix_on_ground.json|100|zero projection|--contact-projection coupled")
printf "| scene | solver | guess | CG it/step | outer it/step | guess+solve ms/step | step ms | unconverged steps |\n"
printf "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |\n"
for entry in "${scenes[@]}"; do
  IFS='|' read -r scene steps guesses extra <<<"$entry"
  runs=()
  for solver in cg "${dimensions[@]/#/deflated_cg:}"; do
    for guess in $guesses; do runs+=("$solver|$guess"); done
  done
  for run in "${runs[@]}"; do
    IFS='|' read -r solver guess <<<"$run"
    # shellcheck disable=SC2206
    args=(--scene "$scene" --steps "$steps" --guess "$guess" $extra)
    if [[ $solver == deflated_cg:* ]]; then
      args+=(--solver deflated_cg --recycled-dimension "${solver#deflated_cg:}")
    else
      args+=(--solver cg)
    fi
    "$rodsim" simulate "${args[@]}" --quiet --summary "$summary" >/dev/null
    python3 - "$summary" "$scene" "$guess" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
steps = d["steps"]
s = d["seconds"]
# "solve" is the outer loop's time around each solve: for deflated CG it contains the recycled
# space's safeguard, Galerkin start and harvest.
print("| %s | %s | %s | %.1f | %.2f | %.2f | %.2f | %d |" % (
    sys.argv[2].split("/")[-1], d["solver"], d["warm_start"],
    d["iterations"]["total"] / steps,
    sum(d["outer_iterations"]["per_step"]) / steps,
    1e3 * (s["guess"] + s["solve"]) / steps, 1e3 * s["total"] / steps,
    d["convergence"]["unconverged_steps"]))
PY
  done
done
