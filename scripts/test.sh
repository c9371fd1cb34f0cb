#!/usr/bin/env bash
# Set-up (packages + Release build) and every test. Tests that need ../shared/data skip
# with a message when it is absent. Then the sanitizer builds and the fuzz runs.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)"
# The unit tests under ASan + UBSan (build-asan) and the threaded parts under TSan
# (build-tsan), then every fuzz target for 10^5 executions (FUZZ_RUNS) on the ASan build.
# SEQLOC_FAST=1 skips both (the Release tests only).
if [ "${SEQLOC_FAST:-0}" != 1 ]; then
  scripts/sanitize.sh all
  SEQLOC="$PWD/$BUILD_DIR/apps/seqloc" scripts/fuzz.sh "${FUZZ_RUNS:-100000}"
fi
