#!/usr/bin/env bash
# Installs what the build needs (scripts/install-deps.sh) and builds a preset (default: release).
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"
scripts/install-deps.sh
echo "build: configuring and building preset '$preset' (first build takes several minutes)"
cmake --preset "$preset" > /dev/null
cmake --build --preset "$preset"
