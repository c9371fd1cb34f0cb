#!/bin/bash
# Regenerates docs/results.md and docs/results/ from ../shared/data: builds seqloc (the
# same set-up as scripts/test.sh), then runs every method of the evaluation harness on
# Nordland and Corridor (scripts/results.py). About two minutes on 2 cores after the build.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec /usr/bin/python3 scripts/results.py "$@"
