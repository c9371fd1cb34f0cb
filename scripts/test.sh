#!/usr/bin/env bash
# The README's test command (and CI's, .ci/run): set-up (packages + Release build), every
# test, then the sanitizer builds and the fuzz runs. Tests that need ../shared/data skip
# with a message when it is absent.
#   1. scripts/setup.sh, then ctest on the Release build (unit, real data, CLI, results page);
#   2. scripts/sanitize.sh all: the unit tests under ASan + UBSan (build-asan), the threaded
#      parts under TSan (build-tsan);
#   3. scripts/fuzz.sh: every libFuzzer target FUZZ_RUNS times (10^5) on the ASan build.
# Measured on 2 idle cores from a cold clone (packages installed, no ccache): Release build
# 8 min, ctest 4, sanitizers 10, fuzzing 5: about 27 minutes.
# SEQLOC_QUICK=1 stops after step 1 (the loop while developing).
set -euo pipefail
cd "$(dirname "$0")/.."
stage() { echo "test: $1 ($(date -u +%H:%M:%S))"; }
stage "set-up and Release build"
scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
stage "ctest on $BUILD_DIR"
# The installed Python package imports from any folder (setup.sh installed it).
if [ "${SEQLOC_PYTHON_INSTALL:-1}" = 1 ]; then
  (cd / && env -u PYTHONPATH /usr/bin/python3 -c "import seqloc; print('python package:', seqloc.__file__)")
fi
# ctest runs the pytest tests too (python_tests: /usr/bin/python3 -m pytest python/tests).
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)"
if [ "${SEQLOC_QUICK:-0}" = 1 ]; then
  stage "done (SEQLOC_QUICK=1: sanitizers and fuzzing skipped)"
  exit 0
fi
stage "sanitizers (ASan + UBSan, TSan)"
scripts/sanitize.sh all
stage "fuzzing"
SEQLOC="$PWD/$BUILD_DIR/apps/seqloc" scripts/fuzz.sh "${FUZZ_RUNS:-100000}"
stage "done"
