#!/usr/bin/env bash
# Ingest benchmark: how curator's query ingest and inspect compare with the tools a maintainer
# would otherwise use (sha256sum for hashing, exiftool for metadata) on the same files.
#
# usage: bench/ingest.sh [--count N] [--keep] [--work DIR] [--no-build] [--strict]
#
#   --count N    phone JPEGs to generate (default 10000, about 100 KB each)
#   --keep       keep the work folder (default: a mktemp folder under /tmp, removed at exit)
#   --work DIR   use DIR as the work folder and keep it; files already generated there for the
#                same count are reused, which saves the generation step on repeated runs
#   --no-build   use the binaries already in the target folder
#   --strict     exit 1 when a target is missed or a curator step cannot run
#
# All runs are warm-cache: nothing is dropped from the page cache, and one pass of cat over the
# files comes first, so the figures compare CPU and syscall costs, not the disk.
set -euo pipefail

count=10000
keep=0
work=""
build=1
strict=0
while [[ $# -gt 0 ]]; do
    case "$1" in
        --count) count="${2:?--count needs a number}"; shift 2 ;;
        --keep) keep=1; shift ;;
        --work) work="${2:?--work needs a folder}"; keep=1; shift 2 ;;
        --no-build) build=0; shift ;;
        --strict) strict=1; shift ;;
        -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "bench/ingest.sh: unknown argument $1 (try --help)" >&2; exit 2 ;;
    esac
done
if ! [[ "$count" =~ ^[1-9][0-9]*$ ]]; then
    echo "bench/ingest.sh: --count must be a positive whole number, found $count" >&2
    exit 2
fi

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
curator="$target_dir/release/curator"
testdata="$target_dir/release/curator-testdata"

# GNU time is the measuring instrument; bash's `time` keyword cannot report peak memory.
if ! /usr/bin/time -f '%e' true 2>/dev/null; then
    echo "bench/ingest.sh: GNU time is not at /usr/bin/time: apt-get install time" >&2
    exit 1
fi
have_exiftool=1
if ! command -v exiftool >/dev/null; then
    echo "note: exiftool is not on PATH, so its row is skipped: apt-get install libimage-exiftool-perl" >&2
    have_exiftool=0
fi

if [[ $build -eq 1 ]]; then
    echo "building release binaries in $target_dir"
    # Built separately so that a curator that does not compile yet still lets the generator,
    # sha256sum and exiftool rows run.
    (cd "$root" && cargo build --release -q -p curator-testdata)
    if ! (cd "$root" && cargo build --release -q -p curator); then
        echo "note: curator did not build; its rows are skipped" >&2
    fi
fi
if [[ ! -x "$testdata" ]]; then
    echo "bench/ingest.sh: $testdata is missing: build it with cargo build --release -p curator-testdata" >&2
    exit 1
fi

# The curator rows need this interface: say plainly when the binary does not have it (yet).
curator_ok=1
curator_missing=""
if [[ ! -x "$curator" ]]; then
    curator_ok=0
    curator_missing="$curator does not exist"
else
    top_help="$("$curator" --help 2>&1 || true)"
    ingest_help="$("$curator" ingest --help 2>&1 || true)"
    for command in init ingest inspect; do
        if ! grep -qE "^ +$command( |$)" <<<"$top_help"; then
            curator_ok=0
            curator_missing+="no \`curator $command\` command; "
        fi
    done
    for command in products queries; do
        if ! grep -qE "^ +$command( |$)" <<<"$ingest_help"; then
            curator_ok=0
            curator_missing+="no \`curator ingest $command\` command; "
        fi
    done
    if ! grep -q -- "--store" <<<"$top_help"; then
        curator_ok=0
        curator_missing+="no --store option; "
    fi
fi
if [[ $curator_ok -eq 0 ]]; then
    echo "note: skipping the curator rows: ${curator_missing%; }" >&2
    echo "      expected: curator --store DIR init | ingest products FILE | ingest queries DIR [--json];" \
        "curator inspect [--json] FILE..." >&2
fi

if [[ -z "$work" ]]; then
    work="$(mktemp -d /tmp/curator-bench.XXXXXX)"
fi
mkdir -p "$work"
work="$(cd "$work" && pwd)"
cleanup() {
    if [[ $keep -eq 1 ]]; then
        echo "kept the work folder $work"
    else
        rm -rf "$work"
    fi
}
trap cleanup EXIT
cd "$work"

# Generation is deterministic, so a stamp for the count is enough to know the files are right.
# The stamp stays outside queries/, where the ingest would see it as a stray file.
stamp="generated-$count.stamp"
if [[ -f "$stamp" && -f products.csv ]]; then
    echo "reusing $count generated files in $work/queries"
    generate_s="reused"
else
    rm -rf queries products.csv store generated-*.stamp
    echo "generating $count phone jpegs in $work/queries"
    /usr/bin/time -f '%e' -o generate.time "$testdata" phone-jpegs --count "$count" --out queries \
        --products products.csv >/dev/null
    generate_s="$(tail -n1 generate.time) s"
    : >"$stamp"
fi

files=()
mapfile -d '' files < <(find queries -type f -name '*.jpg' -print0 | sort -z)
file_count=${#files[@]}
bytes="$(find queries -type f -name '*.jpg' -printf '%s\n' | awk '{ total += $1 } END { printf "%d", total }')"
echo "files: $file_count, $(awk -v b="$bytes" 'BEGIN { printf "%.1f", b / 1e6 }') MB; generation: $generate_s"

echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg) (other work on the machine skews every row)"
echo "warm-up: one pass of cat over the files (every run below is warm-cache)"
find queries -type f -name '*.jpg' -print0 | xargs -0 cat >/dev/null

labels=()
seconds=()
rss_kib=()
statuses=()

# measure LABEL STDOUT COMMAND...: runs COMMAND under GNU time with its output sent to STDOUT.
# %M is the peak RSS of the largest process in the measured tree, not the sum over processes.
# Wall time comes from bash's microsecond clock, since GNU time's %e has 10 ms steps, too coarse
# for a fast inspect; the time wrapper adds about a millisecond.
measure() {
    local label="$1" stdout="$2"
    shift 2
    local status=0 started ended line
    echo "running: $label"
    started="$EPOCHREALTIME"
    /usr/bin/time -f '%e %M' -o measure.time "$@" >"$stdout" || status=$?
    ended="$EPOCHREALTIME"
    # On a failure GNU time writes a status line first; the figures are on the last line.
    line="$(tail -n1 measure.time)"
    labels+=("$label")
    seconds+=("$(awk -v a="$started" -v b="$ended" 'BEGIN { printf "%.3f", b - a }')")
    rss_kib+=("${line#* }")
    statuses+=("$status")
    if [[ $status -ne 0 ]]; then
        echo "note: $label exited with status $status" >&2
    fi
}

# xargs packs as many paths as fit in its 128 KiB buffer, so it starts only a few sha256sum
# processes (about one per 2,500 files here): process start-up is not what this row measures.
measure "sha256sum (find | xargs)" /dev/null \
    bash -c 'set -o pipefail; find queries -type f -name "*.jpg" -print0 | xargs -0 sha256sum'

if [[ $have_exiftool -eq 1 ]]; then
    # -q only silences the "N image files read" lines; it changes none of the work.
    measure "exiftool -json -n -r" /dev/null exiftool -q -json -n -r queries
fi

ingest_index=""
inspect_index=""
if [[ $curator_ok -eq 1 ]]; then
    rm -rf store
    "$curator" --store store init >/dev/null
    "$curator" --store store ingest products products.csv >/dev/null
    # The ingest report is kept (not sent to /dev/null) to show what the re-run added.
    measure "curator ingest queries" ingest-1.json "$curator" --store store ingest queries queries --json
    ingest_index=$((${#labels[@]} - 1))

    # All paths go to one process when they fit, so that start-up is paid once, as by exiftool.
    arg_bytes="$(printf '%s\0' "${files[@]}" | wc -c)"
    arg_max="$(getconf ARG_MAX)"
    if ((arg_bytes + 65536 < arg_max)); then
        measure "curator inspect --json" /dev/null "$curator" inspect --json "${files[@]}"
    else
        echo "note: $arg_bytes bytes of paths exceed ARG_MAX ($arg_max): inspect runs through xargs," \
            "in several processes" >&2
        measure "curator inspect --json (xargs)" /dev/null \
            bash -c 'set -o pipefail; find queries -type f -name "*.jpg" -print0 | xargs -0 "$0" inspect --json' \
            "$curator"
    fi
    inspect_index=$((${#labels[@]} - 1))

    measure "curator ingest queries (re-run)" ingest-2.json "$curator" --store store ingest queries queries --json
fi

echo
printf '%-34s %9s %10s %9s %14s\n' "command" "seconds" "files/s" "MB/s" "peak RSS MB"
for i in "${!labels[@]}"; do
    awk -v label="${labels[$i]}" -v s="${seconds[$i]}" -v kib="${rss_kib[$i]}" -v n="$file_count" \
        -v b="$bytes" -v status="${statuses[$i]}" 'BEGIN {
            if (s > 0) { fps = sprintf("%.0f", n / s); mbps = sprintf("%.1f", b / 1e6 / s) }
            else { fps = "-"; mbps = "-" }
            note = status == 0 ? "" : "  (failed, status " status ")"
            printf "%-34s %9.3f %10s %9s %14.1f%s\n", label, s, fps, mbps, kib * 1024 / 1e6, note
        }'
done
echo "(MB = 10^6 bytes; warm cache; peak RSS of the largest single process)"
echo

missed=0
# check NAME VALUE OPERATOR TARGET: prints the figure against its target and counts misses.
check() {
    local name="$1" value="$2" operator="$3" target="$4"
    local verdict
    verdict="$(awk -v v="$value" -v t="$target" -v op="$operator" 'BEGIN {
        ok = (op == "<=" && v <= t) || (op == ">=" && v >= t) || (op == "<" && v < t)
        print ok ? "met" : "MISSED"
    }')"
    printf '%-44s %10.2f   target %s %s   %s\n' "$name" "$value" "$operator" "$target" "$verdict"
    if [[ "$verdict" == MISSED ]]; then
        missed=$((missed + 1))
    fi
}

if [[ -n "$ingest_index" ]]; then
    sha_s="${seconds[0]}"
    ingest_s="${seconds[$ingest_index]}"
    check "ingest time / sha256sum time" "$(awk -v a="$ingest_s" -v b="$sha_s" 'BEGIN { print (b > 0 ? a / b : 1e9) }')" "<=" 1.0
    if [[ $have_exiftool -eq 1 ]]; then
        exif_s="${seconds[1]}"
        inspect_s="${seconds[$inspect_index]}"
        check "exiftool time / inspect time" "$(awk -v a="$exif_s" -v b="$inspect_s" 'BEGIN { print (b > 0 ? a / b : 1e9) }')" ">=" 20
    fi
    check "ingest peak RSS (MB)" "$(awk -v k="${rss_kib[$ingest_index]}" 'BEGIN { print k * 1024 / 1e6 }')" "<" 200

    # The re-run must add nothing; the report's shape belongs to the CLI, so show its top-level
    # numbers side by side rather than guess at field names.
    summarise() {
        if command -v jq >/dev/null; then
            jq -c 'if type == "object" then with_entries(select(.value | type == "number" or type == "boolean"))
                   elif type == "array" then {entries: length} else . end' "$1" 2>/dev/null ||
                echo "(not json: $(head -c 200 "$1"))"
        else
            echo "$(wc -c <"$1") bytes (install jq to see the figures)"
        fi
    }
    echo
    echo "ingest report, first run: $(summarise ingest-1.json)"
    echo "ingest report, re-run:    $(summarise ingest-2.json)"
else
    echo "no curator figures: the ratios need \`curator ingest queries\` and \`curator inspect\`"
fi

failed=0
for status in "${statuses[@]}"; do
    [[ $status -eq 0 ]] || failed=1
done
if [[ $strict -eq 1 ]] && ((missed > 0 || failed > 0 || curator_ok == 0)); then
    exit 1
fi
