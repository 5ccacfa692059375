#!/usr/bin/env bash
# Installs what is missing (with Chromium for the viewer tests), builds, and runs every test with
# ctest (what .ci/run runs).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh --test
bash scripts/build.sh
cd build && ctest --output-on-failure -j "$(nproc)" --timeout 900
