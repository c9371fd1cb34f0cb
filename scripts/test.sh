#!/usr/bin/env bash
# Set-up (packages + Release build) and every test. Tests that need ../shared/data skip
# with a message when it is absent. SEQLOC_FULL=1: then the sanitizer builds and the fuzz runs.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
# The installed Python package imports from any folder (setup.sh installed it).
if [ "${SEQLOC_PYTHON_INSTALL:-1}" = 1 ]; then
  (cd / && env -u PYTHONPATH /usr/bin/python3 -c "import seqloc; print('python package:', seqloc.__file__)")
fi
# ctest runs the pytest tests too (python_tests: /usr/bin/python3 -m pytest python/tests).
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)"
# SEQLOC_FULL=1 also runs the unit tests under ASan + UBSan (build-asan) and the threaded
# parts under TSan (build-tsan), then every fuzz target for FUZZ_RUNS executions (10^5) on
# the ASan build. Not yet in the default run (CI): its time on a cold 2-core machine is not
# measured yet (issue 13); scripts/sanitize.sh and scripts/fuzz.sh run them on their own.
if [ "${SEQLOC_FULL:-0}" = 1 ]; then
  scripts/sanitize.sh all
  SEQLOC="$PWD/$BUILD_DIR/apps/seqloc" scripts/fuzz.sh "${FUZZ_RUNS:-100000}"
fi
