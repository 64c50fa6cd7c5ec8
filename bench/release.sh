#!/usr/bin/env bash
# Release and export benchmark at full scale: 60 generated journeys (about 85,000 frames) and a
# SHORT store of 3,600 model views at 986×653 with masks and 10,000 phone-sized query stills
# are ingested and accepted; then `release create` runs for each dataset (validation of the
# released records and the privacy scan included) and `export` writes rsm-loo, short30-st-sg
# and short100-st-sg, each checked with `verify`, and rsm-loo again to compare the bytes.
#
# usage: bench/release.sh [--work DIR] [--no-build]
#   --work DIR   keep generated files in DIR and reuse them on the next run
#   --no-build   use the release binaries already built
#
# Prints seconds per step, export sizes and peak memory (GNU time, when installed).
set -euo pipefail

# shellcheck source=bench/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

ensure_journeys
ensure_short_tree
# The generated volunteers' consent, recorded as a volunteer would.
for volunteer in "$work"/queries/*/; do
    [[ -f "$volunteer/volunteer.toml" ]] || echo 'consent = "short-consent-2014-v1"' >"$volunteer/volunteer.toml"
done
store="$work/store"
rm -rf "$work/exports"
mkdir -p "$work/exports"
echo "ingesting (not timed)"
ingest_and_accept "$store"

timed() {
    # timed NAME COMMAND...: runs the command, prints seconds (and peak RSS with GNU time).
    local name="$1"; shift
    local t0 t1 rss=""
    t0=$(now)
    if [[ -x /usr/bin/time ]]; then
        /usr/bin/time -f "%M" -o "$work/rss" "$@" >"$work/out" 2>"$work/err" || {
            cat "$work/err" >&2; exit 1; }
        rss="$(awk '{ printf "%.0f MB", $1 / 1024 }' "$work/rss")"
    else
        "$@" >"$work/out" 2>"$work/err" || { cat "$work/err" >&2; exit 1; }
    fi
    t1=$(now)
    printf '%-48s %8s s %10s\n' "$name" "$(elapsed "$t0" "$t1")" "$rss"
}

printf '%-48s %10s %10s\n' "step" "time" "peak RSS"
timed "release create rsm (60 journeys)" \
    "$curator" --store "$store" release create --dataset rsm --version 1.0.0 --notes bench \
    --allow-findings no-positions
timed "release create short (cold: views, stills analysed)" \
    "$curator" --store "$store" release create --dataset short --version 1.0.0 --notes bench
for bench in rsm-loo short30-st-sg short100-st-sg; do
    release=short-1.0.0
    [[ $bench == rsm-* ]] && release=rsm-1.0.0
    out="$work/exports/$bench"
    timed "export $bench" "$curator" --store "$store" export "$release" --benchmark "$bench" --out "$out"
    timed "verify $bench" "$curator" verify "$out"
    printf '  %s: %s files, %s\n' "$bench" "$(find "$out" -type f | wc -l)" "$(du -sh "$out" | cut -f1)"
done
# The generated stills repeat pictures across volunteers, so this split is refused by the
# near-duplicate check; what is timed is that check over 10,000 queries on three sides.
t0=$(now)
if "$curator" --store "$store" export short-1.0.0 --benchmark short-by-volunteer \
    --out "$work/exports/short-by-volunteer" >/dev/null 2>"$work/err"; then
    outcome="written"
else
    outcome="$(grep -o 'refused: [0-9]* file(s)' "$work/err" || echo failed) on two sides"
fi
t1=$(now)
printf '%-48s %8s s  (%s)\n' "export short-by-volunteer" "$(elapsed "$t0" "$t1")" "$outcome"
t0=$(now)
"$curator" --store "$store" export rsm-1.0.0 --benchmark rsm-loo --out "$work/exports/rsm-loo-again" >/dev/null
t1=$(now)
if diff -r "$work/exports/rsm-loo" "$work/exports/rsm-loo-again" >/dev/null; then same=identical; else same=DIFFERENT; fi
printf '%-48s %8s s  (%s)\n' "export rsm-loo again" "$(elapsed "$t0" "$t1")" "$same"
