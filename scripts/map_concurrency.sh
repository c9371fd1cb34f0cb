#!/usr/bin/env bash
# Concurrent writers and readers of one map, through the command line:
#   scripts/map_concurrency.sh [PAIRS] [LOADS]     (defaults 100 and 1000)
# 1. PAIRS times, two `seqloc map add` at once on a one-drive map: both must land (the map
#    then has three sequences); prints the lost drives.
# 2. LOADS `seqloc map info` while another process runs `map add` / rebuilds in a loop: every
#    load must succeed (a mixed version fails its checksums); prints the failed loads.
# Exit 1 when a drive was lost or a load failed. SEQLOC=path/to/seqloc (default build/apps/seqloc).
set -euo pipefail
cd "$(dirname "$0")/.."
PAIRS=${1:-100}
LOADS=${2:-1000}
SEQLOC=${SEQLOC:-$PWD/build/apps/seqloc}
CONFIG=$PWD/configs/default.yaml
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

"$SEQLOC" synth --out "$WORK/synth" --traversals day,dusk,night --frames 12 --size 64x48 >/dev/null
for t in day dusk night; do
  "$SEQLOC" describe --config "$CONFIG" --images "$WORK/synth/$t" --out "$WORK/$t.npy" >/dev/null
done
"$SEQLOC" build-map --external --config "$CONFIG" --correspondences index \
  --drive day="$WORK/day.npy" --out "$WORK/base" >/dev/null

lost=0
for i in $(seq 1 "$PAIRS"); do
  rm -rf "$WORK/m"
  cp -a "$WORK/base" "$WORK/m"
  "$SEQLOC" map add "$WORK/m" --config "$CONFIG" --correspondences index \
    --drive dusk="$WORK/dusk.npy" >"$WORK/a.log" 2>&1 &
  a=$!
  "$SEQLOC" map add "$WORK/m" --config "$CONFIG" --correspondences index \
    --drive night="$WORK/night.npy" >"$WORK/b.log" 2>&1 &
  b=$!
  wait $a || { echo "pair $i: first map add failed"; cat "$WORK/a.log"; }
  wait $b || { echo "pair $i: second map add failed"; cat "$WORK/b.log"; }
  n=$("$SEQLOC" map info "$WORK/m" | sed -n 's/^sequences: \([0-9]*\),.*/\1/p')
  lost=$((lost + 3 - n))
done
echo "concurrent map add: $PAIRS pairs, $lost lost drive(s)"

rm -rf "$WORK/w"
cp -a "$WORK/base" "$WORK/w"
(
  k=0
  while [ ! -e "$WORK/stop" ]; do
    k=$((k + 1))
    if [ $((k % 4)) -eq 0 ]; then
      "$SEQLOC" build-map --external --force --config "$CONFIG" --correspondences index \
        --drive day="$WORK/day.npy" --out "$WORK/w" >/dev/null
    else
      "$SEQLOC" map add "$WORK/w" --config "$CONFIG" --correspondences index \
        --drive "x$k=$WORK/dusk.npy" >/dev/null
    fi
  done
  echo "$k" >"$WORK/writes"
) &
writer=$!
failed=0
for i in $(seq 1 "$LOADS"); do
  if ! "$SEQLOC" map info "$WORK/w" >"$WORK/r.log" 2>&1; then
    failed=$((failed + 1))
    head -3 "$WORK/r.log"
  fi
done
touch "$WORK/stop"
wait $writer
echo "loads during a write loop: $LOADS loads, $failed failed, $(cat "$WORK/writes") writes meanwhile"
[ "$lost" -eq 0 ] && [ "$failed" -eq 0 ]
