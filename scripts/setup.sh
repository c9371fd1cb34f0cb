#!/usr/bin/env bash
# Installs every Debian package seqloc needs (apt-get update first, only when something
# is missing) and builds it in Release into build/. Safe to run again.
#   scripts/setup.sh            install + build
#   BUILD_DIR=... JOBS=... scripts/setup.sh
# Then it installs the Python package `seqloc` for Debian's /usr/bin/python3 (cmake --install
# --component python: BUILD/python/seqloc copied to /usr/local/lib/python3.X/dist-packages/seqloc,
# which is on Debian's sys.path), so `/usr/bin/python3 -c "import seqloc"` works from any folder.
# SEQLOC_PYTHON_INSTALL=0 skips that step. The C++ package (libseqloc.so, <seqloc/seqloc.hpp>,
# find_package(seqloc)) is installed with `cmake --install build [--prefix P] --component dev`.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config
  libopencv-dev libeigen3-dev libflann-dev liblz4-dev zlib1g-dev libboost-graph-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev libspdlog-dev nlohmann-json3-dev
  libhiredis-dev redis-server redis-tools
  libfaiss-dev
  python3 python3-numpy python3-dev python3-pytest pybind11-dev
  clang-14 libclang-rt-14-dev ccache
  # ROS 1 (optional targets in ros/; the tests use all of it): roscpp, bags, cv_bridge,
  # the message headers and generators (gencpp, genpy), and the master and tools
  # (rosmaster, rosbag play, rostopic echo, rosservice call).
  libroscpp-dev librosbag-storage-dev libcv-bridge-dev pluginlib-dev
  libstd-msgs-dev libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev libstd-srvs-dev
  libdiagnostic-msgs-dev ros-std-msgs ros-geometry-msgs python3-genmsg python3-gencpp python3-genpy
  ros-core python3-rosbag python3-std-msgs python3-geometry-msgs python3-sensor-msgs
  python3-diagnostic-msgs python3-std-srvs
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
if [ "${SEQLOC_PYTHON_INSTALL:-1}" = 1 ]; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO cmake --install "$BUILD_DIR" --component python --prefix /usr/local
fi
