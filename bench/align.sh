#!/usr/bin/env bash
# Alignment benchmark at RSM scale: 60 generated journeys of about 1,500 frames each (ten passes
# over six corridors of the published lengths) are ingested, then `curator align all` aligns
# every one with an estimated clock offset; and one generated 2,000-frame video journey is
# ingested (frame extraction with ffmpeg included).
#
# usage: bench/align.sh [--work DIR] [--no-build]
#   --work DIR   keep generated journeys in DIR and reuse them on the next run
#   --no-build   use the release binaries already built
#
# Target: aligning all 60 journeys in under 5 s on a 2-core machine.
set -euo pipefail

# shellcheck source=bench/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

ensure_journeys
frames=$(awk -F, 'NR > 1 { n += $3 } END { print n }' "$work/journeys/truth.csv")
rm -rf "$work/store"
"$curator" --store "$work/store" init >/dev/null

t0=$(now)
"$curator" --store "$work/store" ingest journey "$work"/journeys/C*-P* --json >"$work/ingest.json"
t1=$(now)
"$curator" --store "$work/store" align all --json >"$work/align.jsonl" 2>"$work/align.log"
t2=$(now)

# Offset error of each estimate against the generator's truth.
python3 - "$work/journeys/truth.csv" "$work/align.jsonl" <<'PY' > "$work/offsets.txt" || true
import csv, json, sys
truth = {row["journey"]: float(row["truth_offset_s"]) for row in csv.DictReader(open(sys.argv[1]))}
order = sorted(truth)
errors = []
for name, line in zip(order, open(sys.argv[2])):
    report = json.loads(line)
    if report.get("offset_s") is not None:
        errors.append(abs(report["offset_s"] - truth[name]))
errors.sort()
if errors:
    print(f"offset error over {len(errors)} journeys: median {errors[len(errors)//2]:.3f} s, max {errors[-1]:.3f} s")
PY

echo
printf '%-44s %10s\n' "step" "seconds"
printf '%-44s %10s\n' "ingest 60 journeys ($frames frames)" "$(elapsed "$t0" "$t1")"
printf '%-44s %10s\n' "align all 60 (estimated offsets)" "$(elapsed "$t1" "$t2")"
tail -1 "$work/align.log"
cat "$work/offsets.txt"

if command -v ffmpeg >/dev/null; then
    if [[ ! -f "$work/video/truth.csv" ]]; then
        "$testdata" journeys --count 1 --length 80 --video --out "$work/video" >/dev/null
    fi
    video_frames=$(awk -F, 'NR > 1 { print $3 }' "$work/video/truth.csv")
    t3=$(now)
    "$curator" --store "$work/store" ingest journey "$work"/video/C*-P* >/dev/null
    t4=$(now)
    printf '%-44s %10s\n' "ingest one $video_frames-frame video journey" "$(elapsed "$t3" "$t4")"
else
    echo "no ffmpeg: the video row is skipped (apt-get install ffmpeg)"
fi
align_s=$(elapsed "$t1" "$t2")
awk -v s="$align_s" 'BEGIN { printf "target: align all 60 in under 5 s: %s\n", (s < 5 ? "met" : "MISSED") }'
