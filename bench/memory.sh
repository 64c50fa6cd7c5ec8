#!/usr/bin/env bash
# Memory of long wheel logs: one generated journey whose wheel log is padded to 1,000,000 rows
# (about 5.5 h standing still at 50 Hz before the walk, in the log's own form), aligned from
# its folder, then ingested and aligned and shown (with the plot) from the store. Prints the
# seconds and peak RSS of each command.
#
# usage: bench/memory.sh [--work DIR] [--no-build]
#   --work DIR   keep generated files in DIR and reuse them on the next run
#   --no-build   use the release binaries already built
#
# Target on a 2-core machine: under 200 MB for each command.
set -euo pipefail

# shellcheck source=bench/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

journey="$work/long/C1-P01"
if [[ ! -f "$work/long/padded" ]]; then
    rm -rf "$work/long"
    echo "generating one journey and padding its wheel log to 1,000,000 rows"
    "$testdata" journeys --count 1 --jpeg --out "$work/long" >/dev/null
    journey="$(dirname "$(find "$work/long" -name wheel.csv | head -1)")"
    python3 - "$journey/wheel.csv" <<'PY'
import sys
path = sys.argv[1]
lines = open(path).read().splitlines()
comments = [l for l in lines if l.startswith("#")]
header = next(l for l in lines if not l.startswith("#"))
rows = [l for l in lines if not l.startswith("#") and l != header]
first_time, first_value = rows[0].split(",", 1)
seconds = header.startswith("t_unix_s")
step = 0.02 if seconds else 20_000_000
start = float(first_time) if seconds else int(first_time)
pad = 1_000_000 - len(rows)
with open(path, "w") as out:
    out.write("\n".join(comments + [header]) + "\n")
    for k in range(pad, 0, -1):
        t = start - k * step
        out.write(f"{t:.3f},{first_value}\n" if seconds else f"{t},{first_value}\n")
    out.write("\n".join(rows) + "\n")
PY
    touch "$work/long/padded"
fi
journey="$(dirname "$(find "$work/long" -name wheel.csv | head -1)")"
rows=$(grep -vc '^#' "$journey/wheel.csv")

measure() {
    # measure LABEL COMMAND...: runs the command and prints its seconds and peak RSS.
    local label="$1" t0 t1
    shift
    t0=$(now)
    /usr/bin/time -f "%M" -o "$work/rss" "$@" >/dev/null 2>"$work/stderr" || {
        cat "$work/stderr" >&2
        return 1
    }
    t1=$(now)
    printf '%-44s %8s s %7s MB\n' "$label" "$(elapsed "$t0" "$t1")" \
        "$(awk '{ printf "%.0f", $1 / 1024 }' "$work/rss")"
}

store="$work/store"
rm -rf "$store"
"$curator" --store "$store" init >/dev/null
echo "wheel log: $((rows - 1)) rows, $(du -h "$journey/wheel.csv" | cut -f1)"
printf '%-44s %10s %10s\n' "command" "time" "peak RSS"
measure "align (the folder)" "$curator" --store "$store" align "$journey" --json
measure "ingest journey" "$curator" --store "$store" ingest journey "$journey"
measure "align 1 (stored)" "$curator" --store "$store" align 1 --json
measure "journey show 1 --plot" "$curator" --store "$store" journey show 1 --plot "$work/plot.svg"
echo "plot: $(du -h "$work/plot.svg" | cut -f1)"
