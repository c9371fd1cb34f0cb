#!/usr/bin/env bash
# Set-up, then the main job on data it makes itself: render a synthetic route driven
# twice (day and night), describe both drives with the default config, print what came out.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
OUT=${OUT:-out/demo}
SEQLOC=${BUILD_DIR:-build}/apps/seqloc
mkdir -p "$OUT"
"$SEQLOC" synth --out "$OUT/drives" --seed 7 --traversals day,night --frames 400 --force
for drive in day night; do
  echo
  "$SEQLOC" describe --config configs/default.yaml --images "$OUT/drives/$drive" \
    --out "$OUT/$drive.npy" --json "$OUT/$drive.json"
done
echo
echo "descriptors in $OUT/day.npy and $OUT/night.npy (numpy.load them; bits LSB first)"
