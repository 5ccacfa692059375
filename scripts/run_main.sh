#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, and runs the main job: the rod
# simulator on its default scene (the paper's bending rod), writing a summary, a side-view plot
# and the 3D viewer page, then the same scene with the learned guess and both runs side by side.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
mkdir -p out
./build/bin/rodsim simulate --scene scenes/bending_rod.json \
  --summary out/bending_rod_summary.json --trajectory out/bending_rod_trajectory.json \
  --plot out/bending_rod.svg --view out/bending_rod.html "$@"
./build/bin/rodsim simulate --scene scenes/bending_rod.json --model models/bending.json \
  --summary out/bending_rod_learned_summary.json \
  --trajectory out/bending_rod_learned_trajectory.json --quiet
./build/bin/rodsim view \
  --trajectory out/bending_rod_trajectory.json,out/bending_rod_learned_trajectory.json \
  --summary out/bending_rod_summary.json,out/bending_rod_learned_summary.json \
  --labels "zero guess,learned guess (models/bending.json)" --out out/bending_rod_zero_vs_learned.html
echo "main job: wrote out/bending_rod_summary.json, out/bending_rod_trajectory.json, out/bending_rod.svg, out/bending_rod_learned_summary.json"
echo "main job: open out/bending_rod.html (this run in 3D) and out/bending_rod_zero_vs_learned.html (side by side) in a browser"
