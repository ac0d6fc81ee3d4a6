#!/usr/bin/env bash
# Installs the Debian 12 packages this project builds, tests and runs with. Idempotent: packages already
# present are left alone and nothing is downloaded when all are there. Needs root (it calls apt-get).
set -euo pipefail

PACKAGES=(
  # toolchain
  g++ cmake ninja-build pkg-config git ca-certificates
  # service stack
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto libabsl-dev
  # vision and store
  libopencv-dev libopencv-contrib-dev libeigen3-dev libsqlite3-dev libpcl-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # sample images used by the demo and the end-to-end tests (box.png, box_in_scene.png, ...)
  opencv-doc
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages: ${missing[*]}" >&2
  echo "install-deps: run as root (sudo $0) to install them" >&2
  exit 1
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "install-deps: done"
