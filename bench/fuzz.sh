#!/usr/bin/env bash
# Fuzzes the parsers of hostile input with cargo-fuzz (libFuzzer): the targets in fuzz/, one
# after another, each for a set time, in one process each (the machine's other core stays free).
# Installs cargo-fuzz when it is missing and builds the targets with nightly when rustup has it,
# else with the stable toolchain and RUSTC_BOOTSTRAP=1 (cargo-fuzz needs unstable flags). On a
# target's first run its corpus fuzz/corpus/TARGET is seeded from the repository's own files
# (fuzz/seeds, sample/, tests/fixtures) and from /work/shared/fixtures/third-party when present;
# later runs start from what earlier runs found.
#
# usage: bench/fuzz.sh [--sanitizer address|none] [--no-build] [--max-len BYTES]
#                      [SECONDS_PER_TARGET] [TARGET…]
#   SECONDS_PER_TARGET   how long each target runs (default 60)
#   TARGET…              the targets to run (default: all of them)
#   --sanitizer S        address (the default) or none, which builds faster and runs faster
#                        but finds only panics, hangs and exhaustion, not memory errors
#   --no-build           use the targets already built (in FUZZ_BIN_DIR when it is set)
#   --max-len BYTES      libFuzzer's -max_len: longer corpus files are cut to it and no longer
#                        input is made (default: the longest corpus file); phone-sized seeds
#                        run a few times a second, their first 64 KiB tens to hundreds of times
#
# Prints each target's executions, executions per second, corpus size and result; exits 1 when a
# target found a crash, a hang or an out-of-memory input, naming the file that reproduces it
# (`cargo fuzz run TARGET FILE`, or the target's binary with the file as argument, replays it).
set -euo pipefail

seconds=60
targets=()
sanitizer=address
build=1
max_len=()
while [[ $# -gt 0 ]]; do
    case "$1" in
        --sanitizer) sanitizer="${2:?--sanitizer needs address or none}"; shift 2 ;;
        --no-build) build=0; shift ;;
        --max-len) max_len=("-max_len=${2:?--max-len needs a number of bytes}"); shift 2 ;;
        -h|--help) sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        -*) echo "bench/fuzz.sh: unknown option $1 (try --help)" >&2; exit 2 ;;
        *)
            if [[ ${#targets[@]} -eq 0 && "$1" =~ ^[0-9]+$ ]]; then
                seconds="$1"
            else
                targets+=("$1")
            fi
            shift
            ;;
    esac
done
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
fuzz="$root/fuzz"
shared=/work/shared/fixtures/third-party
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
t_start=$(now)

all_targets=()
for file in "$fuzz"/fuzz_targets/*.rs; do
    all_targets+=("$(basename "$file" .rs)")
done
if [[ ${#targets[@]} -eq 0 ]]; then
    targets=("${all_targets[@]}")
fi
for target in "${targets[@]}"; do
    if [[ ! -f "$fuzz/fuzz_targets/$target.rs" ]]; then
        echo "bench/fuzz.sh: no fuzz target $target (targets: ${all_targets[*]})" >&2
        exit 2
    fi
done

if ! command -v cargo-fuzz >/dev/null 2>&1; then
    echo "installing cargo-fuzz"
    cargo install cargo-fuzz --locked --quiet
fi
if rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
    cargo_fuzz=(cargo +nightly fuzz)
else
    cargo_fuzz=(env RUSTC_BOOTSTRAP=1 cargo fuzz)
fi
# The fuzz build has flags of its own: it keeps its own target folder, whatever
# CARGO_TARGET_DIR says, so that it never rebuilds the workspace's. 16 codegen units instead of
# cargo-fuzz's 1 build the optimised dependencies about twice as fast on two cores.
flags=(--sanitizer "$sanitizer" --codegen-units 16 --target-dir "$fuzz/target")
bin_dir="${FUZZ_BIN_DIR:-$fuzz/target/$(rustc -vV | sed -n 's/^host: //p')/release}"
if [[ $build -eq 1 ]]; then
    t0=$(now)
    (cd "$fuzz" && "${cargo_fuzz[@]}" build "${flags[@]}")
    echo "built the fuzz targets in $(elapsed "$t0" "$(now)") s (sanitizer: $sanitizer)"
fi

# seed TARGET FILE…: copies each file of at most 1 MiB into the target's corpus, named by its
# SHA-1 as libFuzzer names what it adds.
seed() {
    local target="$1" file
    shift
    for file in "$@"; do
        [[ -f "$file" && $(stat -c %s "$file") -le 1048576 ]] || continue
        cp "$file" "$fuzz/corpus/$target/$(sha1sum "$file" | cut -c1-40)"
    done
}
# files DIR PATTERN…: regular files under DIR (when it exists) whose names match a pattern.
files() {
    local dir="$1" expr=() pattern
    shift
    [[ -d "$dir" ]] || return 0
    for pattern in "$@"; do
        expr+=(${expr[@]:+-o} -iname "$pattern")
    done
    find "$dir" -type f \( "${expr[@]}" \) | sort
}
# A few of the generated sample's thousand pictures are enough to start from.
sample_pictures() {
    files "$root/sample" '*.jpg' | head -4
    files "$root/sample" '*.png' | head -4
}
media() {
    files "$root/tests/fixtures" '*.jpg' '*.jpeg' '*.png' '*.webp' '*.tif' '*.tiff' '*.heic' '*.heif'
    files "$shared" '*.heic' '*.heif' '*.webp' '*.tif' '*.tiff' '*.png'
    files "$fuzz/seeds/images" '*'
    sample_pictures
}
videos() {
    files "$root/tests/fixtures" '*.mp4' '*.mov' '*.3gp'
    files "$root/sample" '*.mp4' '*.mov'
    files "$shared" '*.mp4' '*.mov' '*.3gp'
}
seed_corpus() {
    local target="$1"
    mkdir -p "$fuzz/corpus/$target"
    local -a found=()
    mapfile -t found < <(
        files "$fuzz/seeds/$target" '*'
        case "$target" in
            wheel_log) files "$root/sample" 'wheel*.csv' ;;
            video_boxes) videos ;;
            image_metadata) media; videos ;;
            privacy_strip) media; videos ;;
            manifests) files "$root/sample" 'journey.toml' 'volunteer.toml' 'products.csv' 'frames.csv' ;;
        esac
    )
    seed "$target" "${found[@]}"
}

declare -A runs rate size result
status=0
for target in "${targets[@]}"; do
    corpus="$fuzz/corpus/$target"
    if [[ -z "$(ls -A "$corpus" 2>/dev/null)" ]]; then
        seed_corpus "$target"
        echo "$target: seeded $(find "$corpus" -type f | wc -l) files"
    fi
    mkdir -p "$fuzz/artifacts/$target"
    log="$fuzz/artifacts/$target/last-run.log"
    echo "$target: fuzzing for $seconds s"
    set +e
    "$bin_dir/$target" -artifact_prefix="$fuzz/artifacts/$target/" -max_total_time="$seconds" \
        -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 ${max_len[@]+"${max_len[@]}"} \
        "$corpus" >"$log" 2>&1
    code=$?
    set -e
    runs[$target]=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    rate[$target]=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    size[$target]=$(find "$corpus" -type f | wc -l)
    artifact=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -1)
    if [[ $code -eq 0 ]]; then
        result[$target]=ok
    else
        status=1
        result[$target]="FAILED (exit $code): ${artifact:-no artifact, see $log}"
        # The reason libFuzzer gave, and the panic message when there was one.
        grep -E -m 3 "panicked at|^==[0-9]+== ?ERROR|^SUMMARY|deadly signal|timeout after|out-of-memory" "$log" || true
    fi
done

printf '\n%-16s %9s %14s %10s %8s  %s\n' target seconds executions exec/s corpus result
for target in "${targets[@]}"; do
    printf '%-16s %9s %14s %10s %8s  %s\n' "$target" "$seconds" "${runs[$target]:-?}" \
        "${rate[$target]:-?}" "${size[$target]}" "${result[$target]}"
done
echo "total $(elapsed "$t_start" "$(now)") s"
exit $status
