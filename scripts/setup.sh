#!/usr/bin/env bash
# Installs the Debian bookworm packages posefair needs (only those missing), then configures and
# builds Release into build/. Idempotent: a second run installs nothing and rebuilds only what
# changed. Used by scripts/run.sh and scripts/test.sh; needs root (or sudo) only to install.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake
  libeigen3-dev libabsl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc grpc-proto
  python3 python3-yaml openssl
  gnuplot-nox
  prometheus-cpp-dev prometheus
  libtinygltf-dev
  python3-grpcio python3-protobuf python3-numpy
  blender
  clang libclang-rt-14-dev
)
# Callers may add packages of their own (scripts/bench.sh adds Ceres for its comparison).
read -r -a EXTRA <<< "${EXTRA_PACKAGES:-}"
PACKAGES+=("${EXTRA[@]}")

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

BUILD_DIR=${BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=${BUILD_TYPE:-Release} ${CMAKE_ARGS:-} >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)"
