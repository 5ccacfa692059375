#!/usr/bin/env bash
# Regenerates the figures of docs/viewer.md (and the README's screenshot): the side views of the
# bending rod and the helix on the ground in their planes, and the viewer screenshot that the
# test ViewerInChromiumShows.AContactScene makes. Run after a build (bash scripts/build.sh) with
# Chromium installed (bash scripts/install_deps.sh --test).
set -euo pipefail
cd "$(dirname "$0")/.."
rodsim=./build/bin/rodsim
$rodsim simulate --scene scenes/bending_rod.json --quiet --plot docs/figures/side_view_bending_rod_xy.svg
$rodsim simulate --scene scenes/helix_on_ground.json --quiet --plot docs/figures/side_view_helix_on_ground_xy.svg
$rodsim simulate --scene scenes/helix_on_ground.json --quiet --plot docs/figures/side_view_helix_on_ground_xz.svg \
  --plot-plane xz
(cd build && ctest -R 'ViewerInChromiumShows\.AContactScene$' --output-on-failure)
cp build/tests/viewer/contact/last.png docs/figures/viewer_helix_on_ground.png
echo "viewer_figures: wrote docs/figures/side_view_*.svg and docs/figures/viewer_helix_on_ground.png"
