#!/usr/bin/env bash
# Installs what is needed, builds, and runs every test. Run as root on a fresh machine (it installs
# Debian packages); afterwards any user can run it. Exit status is non-zero when a test fails.
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"
scripts/build.sh "$preset"
echo "test: running the test suite (preset '$preset')"
ctest --preset "$preset" -j "$(nproc)"
