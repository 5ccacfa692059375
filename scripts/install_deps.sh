#!/usr/bin/env bash
# Installs what the project builds with, only what is missing: the Debian packages, Node.js and
# npm (Debian's, when the machine has no node) and the viewer's npm packages exactly as
# viewer/package-lock.json pins them (npm ci: three.js, esbuild). With --test also Debian's
# chromium, in which the viewer tests load pages, and what the Python module and its tests need
# (docs/python.md): Debian's Python headers, pybind11, numpy, scipy, pytest and torch (the
# PyTorch interop; 165 packages, about 3.5 minutes of apt on the project's machine), and Debian's
# PETSc 3.18 with OpenMPI for the PETSc plugin and its tests under mpiexec (docs/petsc.md;
# petsc-dev and openmpi-bin: 99 packages, about 1 minute of apt). Idempotent and silent when
# everything is present; needs root (or sudo) to install.
set -euo pipefail
cd "$(dirname "$0")/.."
packages=(build-essential cmake libeigen3-dev libsuitesparse-dev libceres-dev nlohmann-json3-dev
          libgtest-dev libbenchmark-dev)
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then packages+=(nodejs npm); fi
if [ "${1:-}" = "--test" ]; then
  packages+=(chromium python3-dev pybind11-dev python3-numpy python3-scipy python3-pytest
             python3-torch petsc-dev openmpi-bin)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "install_deps: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo_cmd apt-get update -qq
  $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
# The viewer's bundle inputs; without them CMake leaves the viewer out and says why.
lock=viewer/package-lock.json installed=viewer/node_modules/.package-lock.json
if [ ! -f "$installed" ] || [ "$lock" -nt "$installed" ]; then
  echo "install_deps: npm ci in viewer/ (three.js, esbuild, as package-lock.json pins them)"
  (cd viewer && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error) ||
    echo "install_deps: warning: npm ci failed; the viewer will not be built" >&2
fi
