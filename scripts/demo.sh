#!/usr/bin/env bash
# Set-up, then the main job on data it makes itself: a synthetic route driven by day, at
# dusk and in the rain; a two-sequence map of the day and dusk drives (correspondences from
# their positions); the rain drive localized against it online, frame by frame, with its
# accuracy against the rain drive's true positions and the time per query.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
OUT=${OUT:-out/demo}
SEQLOC=${BUILD_DIR:-build}/apps/seqloc
CONFIG=configs/default.yaml
mkdir -p "$OUT"
"$SEQLOC" synth --out "$OUT/drives" --seed 7 --traversals day,dusk,rain --frames 600 --force
echo
"$SEQLOC" build-map --config "$CONFIG" --force --out "$OUT/map" \
  --drive day="$OUT/drives/day" --poses "$OUT/drives/day/poses.csv" \
  --drive dusk="$OUT/drives/dusk" --poses "$OUT/drives/dusk/poses.csv"
echo
"$SEQLOC" localize --config "$CONFIG" --map "$OUT/map" --query "$OUT/drives/rain" \
  --out "$OUT/rain.csv" --truth-poses "$OUT/drives/rain/poses.csv" --picture "$OUT/rain.png"
echo
echo "online answers in $OUT/rain.csv, final path in $OUT/rain.final.csv, picture $OUT/rain.png"
