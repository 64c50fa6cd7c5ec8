#!/usr/bin/env bash
# SHORT validation benchmark: 3,600 model views at the 986×653 rendition with their masks (100
# generated products) and 10,000 generated phone-sized query stills are ingested, then
# `curator validate short` runs cold (every blob's pixels analysed), and again after one view
# changed (only that blob is analysed; the checks run over everything).
#
# usage: bench/validate.sh [--work DIR] [--no-build]
#   --work DIR   keep generated files in DIR and reuse them on the next run
#   --no-build   use the release binaries already built
#
# Targets on a 2-core machine: under 15 s cold, under 1 s after one change.
set -euo pipefail

# shellcheck source=bench/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

ensure_short_tree
rm -rf "$work/store"
"$curator" --store "$work/store" init >/dev/null
"$curator" --store "$work/store" ingest products "$work/products.csv" >/dev/null
t0=$(now)
"$curator" --store "$work/store" ingest models "$work/models" >/dev/null
"$curator" --store "$work/store" ingest queries "$work/queries" >/dev/null || true
t1=$(now)
"$curator" --store "$work/store" validate short --json >"$work/cold.json" || true
t2=$(now)
# One view changes: the same picture saved again is new bytes, so one new blob to analyse.
python3 - "$work/models/prd050/prd050_e2_r06.jpg" <<'PY'
import sys
path = sys.argv[1]
data = open(path, "rb").read()
# Append a JPEG comment segment after SOI: different bytes, same picture.
open(path, "wb").write(data[:2] + b"\xff\xfe\x00\x08changed" + data[2:])
PY
"$curator" --store "$work/store" ingest models "$work/models" >/dev/null || true
t3=$(now)
"$curator" --store "$work/store" validate short --json >"$work/warm.json" || true
t4=$(now)
findings=$(python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(r['products'], 'products,', r['covered'], 'covered,', len(r['findings']), 'findings')" "$work/cold.json")

printf '%-52s %10s\n' "step" "seconds"
printf '%-52s %10s\n' "ingest 7,200 model files and 10,000 queries" "$(elapsed "$t0" "$t1")"
printf '%-52s %10s\n' "validate short, cold ($findings)" "$(elapsed "$t1" "$t2")"
printf '%-52s %10s\n' "validate short after one view changed" "$(elapsed "$t3" "$t4")"
awk -v c="$(elapsed "$t1" "$t2")" -v w="$(elapsed "$t3" "$t4")" 'BEGIN {
    printf "targets: cold under 15 s: %s; after one change under 1 s: %s\n",
        (c < 15 ? "met" : "MISSED"), (w < 1 ? "met" : "MISSED") }'
