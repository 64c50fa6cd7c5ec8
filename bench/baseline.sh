#!/usr/bin/env bash
# Reference-baseline benchmark at the published scale: the appearance method (and random) over
# rsm-loo on 60 generated journeys (6 corridors × 10 passes of about 1,500 frames at 208×117,
# the passes of a corridor sharing its wall), and over short30-st-sg (about 2,800 ST-SG query
# stills against the 1,080 model views at 986×653 of the 30 SHORT-30 products).
#
# usage: bench/baseline.sh [--work DIR] [--no-build]
#   --work DIR   keep generated files in DIR and reuse them on the next run
#   --no-build   use the release binaries already built
#
# Targets on a 2-core machine: rsm-loo under 10 minutes, short30-st-sg under 1 minute.
set -euo pipefail

# shellcheck source=bench/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

if [[ ! -f "$work/journeys/truth.csv" ]]; then
    echo "generating 60 journeys (shared walls) into $work/journeys"
    "$testdata" journeys --count 60 --jpeg --shared-wall --out "$work/journeys" >/dev/null
fi
if [[ ! -d "$work/models/prd030" ]]; then
    echo "generating 30 products × 36 views at 986×653 with masks"
    "$testdata" models --products 1-30 --width 986 --height 653 --out "$work/models" >/dev/null
fi
if [[ ! -d "$work/queries" ]]; then
    echo "generating about 2,800 ST-SG query stills (3,900 stills in both sessions)"
    "$testdata" phone-jpegs --count 3900 --out "$work/queries" --products "$work/products.csv" >/dev/null
    for volunteer in "$work"/queries/*/; do
        echo 'consent = "short-consent-2014-v1"' >"$volunteer/volunteer.toml"
    done
fi
store="$work/store"
if [[ ! -f "$work/released" ]]; then
    echo "ingesting, aligning and releasing (not timed)"
    ingest_and_accept "$store"
    "$curator" --store "$store" release create --dataset rsm --version 1.0.0 --notes bench >/dev/null
    "$curator" --store "$store" release create --dataset short --version 1.0.0 --notes bench >/dev/null
    touch "$work/released"
fi

run() {
    # run RELEASE BENCHMARK METHOD: times `curator baseline` and prints its pooled figures.
    local t0 t1 rss=""
    t0=$(now)
    if [[ -x /usr/bin/time ]]; then
        /usr/bin/time -f "%M" -o "$work/rss" "$curator" --store "$store" baseline "$1" \
            --benchmark "$2" --method "$3" --json >"$work/$2-$3.json"
        rss="$(awk '{ printf "%.0f MB", $1 / 1024 }' "$work/rss")"
    else
        "$curator" --store "$store" baseline "$1" --benchmark "$2" --method "$3" --json >"$work/$2-$3.json"
    fi
    t1=$(now)
    local figures
    figures=$(python3 - "$work/$2-$3.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))["scores"]["pooled"]
if "auc" in p:
    print(f"{p['queries']} queries, median |e| {p['median_abs_error_m']:.2f} m, "
          f"mean {p['mean_abs_error_m']:.2f} m, AUC {100 * p['auc']:.2f} %")
else:
    print(f"{p['queries']} queries, mAP {100 * (p['map'] or 0):.2f} %, "
          f"top-1 {100 * (p['top1_accuracy'] or 0):.2f} %")
PY
)
    printf '%-34s %9s s %8s  %s\n' "$2 $3" "$(elapsed "$t0" "$t1")" "$rss" "$figures"
}

printf '%-34s %11s %8s  %s\n' "baseline" "time" "peak RSS" "pooled figures"
run rsm-1.0.0 rsm-loo appearance
run rsm-1.0.0 rsm-loo random
run short-1.0.0 short30-st-sg appearance
run short-1.0.0 short30-st-sg random
