#!/usr/bin/env bash
# libFuzzer runs of every reader of outside bytes (fuzz/*.cpp), built with ASan + UBSan in
# build-asan (scripts/sanitize.sh configures it with -DSEQLOC_FUZZ=ON):
#   scripts/fuzz.sh [RUNS]      executions per target (default 100000; CI uses the default,
#                               longer runs: e.g. scripts/fuzz.sh 10000000, or
#                               FUZZ_TIME=3600 for an hour per target)
# The mutations start from a fixed seed (FUZZ_SEED, default 1), so a run is reproducible and
# CI does not pass or fail by luck; a campaign for new findings sets FUZZ_SEED=0 (libFuzzer
# then picks one) or a seed of its own.
# Seeds: the test fixtures (.npy from tests/fixtures/make_fixtures.py), the shipped configs, a
# small synthetic drive, map, pose file and FAB-MAP model made with the Release build, and
# tests/fuzz_regressions/<target>/ (inputs that once failed; each is also a regression test
# in the unit tests). A crash, sanitizer report, leak or an allocation over 1 GB fails the
# run; the input is saved in build-asan/fuzz/artifacts/.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${1:-100000}
JOBS=${JOBS:-$(nproc)}
SEQLOC=${SEQLOC:-$PWD/build/apps/seqloc}
B=build-asan
# The slowest first (10^5 executions on one core, loaded machine: config 48 s since it parses
# once per input, fabmap_model ~50 s, npy 30-69 s, ...), so the rest fill the other cores.
TARGETS=(config fabmap_model npy text_matrix text_descriptor pose_csv truth_csv image
  map_manifest map_frames_csv map_correspondences_csv)
# FUZZ_TARGETS="config npy" runs only those.
ALL_TARGETS=("${TARGETS[@]}")
if [ -n "${FUZZ_TARGETS:-}" ]; then read -r -a TARGETS <<<"$FUZZ_TARGETS"; fi

if [ ! -f "$B/CMakeCache.txt" ]; then
  echo "fuzz: $B is not configured (scripts/sanitize.sh asan does it)" >&2
  exit 1
fi
cmake --build "$B" -j "$JOBS" --target "${TARGETS[@]/#/fuzz_}"

SEEDS=$B/fuzz/seeds
rm -rf "$SEEDS" "$B/fuzz/corpus"
mkdir -p "$SEEDS" "$B/fuzz/corpus" "$B/fuzz/artifacts"
for t in "${ALL_TARGETS[@]}"; do mkdir -p "$SEEDS/$t" "$B/fuzz/corpus/$t"; done
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT

/usr/bin/python3 tests/fixtures/make_fixtures.py "$W/npy" >/dev/null
cp "$W"/npy/*.npy "$SEEDS/npy/"
cp configs/*.yaml "$SEEDS/config/"
printf '2 3\n1 2 3\n4 5 6\n' >"$SEEDS/text_matrix/m.txt"
printf '3 4\n0.5 1 1.5 2\n0 0 0 0\n-1 2e3 3 4\n' >"$SEEDS/text_matrix/m2.txt"
printf '2 1 2\n0.1 0.2 0.3 0.4\n' >"$SEEDS/text_descriptor/d.txt"
printf 'query_index,matching_ref_indices\n0,0 1\n1,1 2 3\n3,\n' >"$SEEDS/truth_csv/t.csv"
"$SEQLOC" synth --out "$W/s" --traversals day,night --frames 12 --size 64x48 >/dev/null
cp "$W/s/day/poses.csv" "$SEEDS/pose_csv/poses.csv"
printf 'timestamp,lat,lon\n0.5,59.9,10.75\n1.5,59.91,10.76\n' >"$SEEDS/pose_csv/latlon.csv"
cp "$W/s/day/frame_000000.png" "$W/s/night/frame_000003.png" "$SEEDS/image/"
/usr/bin/python3 - "$SEEDS/image" <<'PY'
import sys, zlib, struct
# A PNG header claiming 100000 x 100000 pixels (no data): the decoder must refuse it.
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 100000, 100000, 8, 2, 0, 0, 0)) + chunk(b"IEND", b"")
open(sys.argv[1] + "/huge_header.png", "wb").write(png)
PY
"$SEQLOC" build-map --config configs/default.yaml --drive day="$W/s/day" --poses "$W/s/day/poses.csv" \
  --drive night="$W/s/night" --poses "$W/s/night/poses.csv" --out "$W/map" >/dev/null
cp "$W/map/manifest.yaml" "$SEEDS/map_manifest/"
cp "$W/map/day.frames.csv" "$SEEDS/map_frames_csv/"
cp "$W/map/correspondences.csv" "$SEEDS/map_correspondences_csv/"
# A small model (40 words) keeps each execution fast.
sed 's/words: 1000}/words: 40}/' configs/fabmap.yaml >"$W/fabmap.yaml"
"$SEQLOC" fabmap train --images "$W/s/day" --config "$W/fabmap.yaml" --out "$W/m.fabmap" >/dev/null
cp "$W/m.fabmap" "$SEEDS/fabmap_model/"
for t in "${ALL_TARGETS[@]}"; do
  if [ -d "tests/fuzz_regressions/$t" ]; then cp tests/fuzz_regressions/$t/* "$SEEDS/$t/" 2>/dev/null || true; fi
done

# Work files of the targets in memory when /dev/shm is there.
if [ -d /dev/shm ] && [ -w /dev/shm ]; then export TMPDIR=/dev/shm; fi

run_target() {  # target: runs it, prints one line, exit status 1 on a finding
  local t=$1 log=$B/fuzz/$1.log start
  local limit=(-runs="$RUNS")
  if [ -n "${FUZZ_TIME:-}" ]; then limit=(-max_total_time="$FUZZ_TIME"); fi
  start=$(date +%s)
  if ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 \
     UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     "$B/fuzz/fuzz_$t" "${limit[@]}" -max_len=65536 -timeout=20 -rss_limit_mb=2048 \
       -seed="${FUZZ_SEED:-1}" -malloc_limit_mb=1024 -print_final_stats=1 -artifact_prefix="$B/fuzz/artifacts/$t-" \
       "$B/fuzz/corpus/$t" "$SEEDS/$t" >"$log" 2>&1; then
    local runs
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    echo "fuzz: $t: ${runs:-?} executions in $(( $(date +%s) - start )) s, no crash (corpus $(ls "$B/fuzz/corpus/$t" | wc -l) inputs)"
  else
    echo "fuzz: $t FAILED (log: $log; input in $B/fuzz/artifacts/)"
    grep -E "ERROR|SUMMARY|==[0-9]+==|terminate|what\(\)" "$log" | head -15
    return 1
  fi
}

# JOBS targets at a time (one core each): the next starts when any one ends (wait -n), so
# the short targets fill the other cores while the slowest runs.
status=0
running=0
for t in "${TARGETS[@]}"; do
  run_target "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$JOBS" ]; then
    wait -n || status=1
    running=$((running - 1))
  fi
done
while [ "$running" -gt 0 ]; do
  wait -n || status=1
  running=$((running - 1))
done
exit $status
