#!/usr/bin/env bash
# Installs every Debian package seqloc needs (apt-get update first, only when something
# is missing) and builds it in Release into build/. Safe to run again.
#   scripts/setup.sh            install + build
#   BUILD_DIR=... JOBS=... scripts/setup.sh
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config
  libopencv-dev libeigen3-dev libflann-dev liblz4-dev zlib1g-dev libboost-graph-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev libspdlog-dev
  libhiredis-dev redis-server redis-tools
  libfaiss-dev
  python3 python3-numpy
  clang-14 libclang-rt-14-dev ccache
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${PACKAGES[@]}"
fi

BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DSEQLOC_WERROR=ON
cmake --build "$BUILD_DIR" -j "$JOBS"
