#!/usr/bin/env bash
# The unit tests under sanitizers (clang 14), each build in a folder of its own:
#   build-asan  AddressSanitizer + UndefinedBehaviorSanitizer (with -DSEQLOC_FUZZ=ON: the same
#               instrumented libraries also link the fuzz targets of scripts/fuzz.sh)
#   build-tsan  ThreadSanitizer, for the threaded parts: parallel map load / save and the
#               writer lock (test_map_concurrency, test_map_io), parallel map build
#               (test_map_build), parallel describing (test_describer, OpenCV's pool: not
#               instrumented itself, but the work it runs is) and the FAB-MAP thread pool
#               (test_fabmap).
# Tests that run the seqloc binary (suites named *Cli) or need ../shared/data (*RealData*)
# stay in the Release run (scripts/test.sh). Exit 1 on any test failure or sanitizer report.
#   scripts/sanitize.sh [asan|tsan|all]   (default all)   JOBS=2
set -euo pipefail
cd "$(dirname "$0")/.."
WHAT=${1:-all}
JOBS=${JOBS:-$(nproc)}
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(cd .. && pwd)}
LAUNCHER=()
if command -v ccache >/dev/null; then LAUNCHER=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi

ASAN_TESTS=(test_api test_candidate_index test_describer test_descriptor_config test_distance
  test_eval_baselines test_eval_metrics test_eval_robust test_fabmap test_graph_search
  test_graph_synthetic test_hostile_inputs
  test_hashing test_hashing_float test_hashing_localizer test_image_file test_image_list test_image_prep test_ldb
  test_localizer test_map_build test_map_concurrency test_map_io test_map_model test_npy test_parallel test_pq
  test_recorded_drive test_sequence_distance test_synth_matrix test_text_descriptors)
TSAN_TESTS=(test_map_concurrency test_map_io test_map_build test_describer test_fabmap test_parallel)

configure() {  # folder sanitizers [extra cmake args]
  local dir=$1 san=$2
  shift 2
  CC=clang-14 CXX=clang++-14 cmake -S . -B "$dir" "${LAUNCHER[@]}" \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only" \
    -DSEQLOC_SANITIZE="$san" -DSEQLOC_WERROR=OFF -DCMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE=PRE_TEST \
    "$@" >/dev/null
}

run_one() {  # folder test: runs it, prints one line, exit status 1 on a failure
  local dir=$1 t=$2
  if ! (cd "$dir/tests" && "./$t" --gtest_filter='-*RealData*:*real_data*:*Cli.*' >"$t.log" 2>&1); then
    echo "sanitize: $dir/tests/$t FAILED (log: $dir/tests/$t.log)"
    tail -40 "$dir/tests/$t.log"
    return 1
  fi
  echo "sanitize: $t passed ($(grep -c '^\[       OK' "$dir/tests/$t.log") tests)"
}

run_tests() {  # folder tests...: JOBS at a time
  local dir=$1
  shift
  /usr/bin/python3 tests/fixtures/make_fixtures.py "$dir/tests/fixtures" >/dev/null
  local failed=0 running=0
  for t in "$@"; do
    run_one "$dir" "$t" &
    running=$((running + 1))
    if [ "$running" -ge "$JOBS" ]; then  # the next starts when any one ends
      wait -n || failed=1
      running=$((running - 1))
    fi
  done
  while [ "$running" -gt 0 ]; do
    wait -n || failed=1
    running=$((running - 1))
  done
  return $failed
}

status=0
if [ "$WHAT" = asan ] || [ "$WHAT" = all ]; then
  configure build-asan address,undefined -DSEQLOC_FUZZ=ON
  cmake --build build-asan -j "$JOBS" --target "${ASAN_TESTS[@]}"
  # OpenCV's VideoCapture asks libgphoto2 for cameras on every open, and libgphoto2 leaves
  # libusb's device lists behind (LeakSanitizer reports them; a suppression cannot name the
  # frames with the fast unwinder): the gphoto2 backend is off in these runs.
  OPENCV_VIDEOIO_PRIORITY_GPHOTO2=0 ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    run_tests build-asan "${ASAN_TESTS[@]}" || status=1
fi
if [ "$WHAT" = tsan ] || [ "$WHAT" = all ]; then
  configure build-tsan thread
  cmake --build build-tsan -j "$JOBS" --target "${TSAN_TESTS[@]}"
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/scripts/tsan.supp run_tests build-tsan "${TSAN_TESTS[@]}" ||
    status=1
fi
exit $status
