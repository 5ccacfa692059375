#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, and runs the main job: the rod
# simulator on its default scene (the paper's bending rod), writing a summary and a side-view plot.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
mkdir -p out
./build/bin/rodsim simulate --scene scenes/bending_rod.json \
  --summary out/bending_rod_summary.json --trajectory out/bending_rod_trajectory.json \
  --plot out/bending_rod.svg "$@"
./build/bin/rodsim simulate --scene scenes/bending_rod.json --model models/bending.json \
  --summary out/bending_rod_learned_summary.json --quiet
echo "main job: wrote out/bending_rod_summary.json, out/bending_rod_trajectory.json, out/bending_rod.svg, out/bending_rod_learned_summary.json"
