#!/usr/bin/env bash
# Configures (Release, once) and builds the project into ./build with both cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
[ -f build/CMakeCache.txt ] || cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" -- --no-print-directory >build/build.log 2>&1 || { cat build/build.log; exit 1; }
grep -E "warning|error" build/build.log || true
