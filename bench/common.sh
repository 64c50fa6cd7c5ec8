# Shared by the benchmark scripts: parses --work DIR and --no-build, builds the release
# binaries, and prepares the work folder. Source it after `set -euo pipefail`; it sets
# `root`, `curator`, `testdata` and `work`, and defines `now` and `elapsed`.

bench_name="$(basename "$0")"
work=""
build=1
while [[ $# -gt 0 ]]; do
    case "$1" in
        --work) work="${2:?--work needs a folder}"; shift 2 ;;
        --no-build) build=0; shift ;;
        -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "bench/$bench_name: unknown argument $1 (try --help)" >&2; exit 2 ;;
    esac
done
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
curator="$target_dir/release/curator"
testdata="$target_dir/release/curator-testdata"
if [[ $build -eq 1 ]]; then
    (cd "$root" && cargo build --release -q -p curator -p curator-testdata)
fi
if [[ -z "$work" ]]; then
    work="$(mktemp -d "/tmp/curator-${bench_name%.sh}.XXXXXX")"
    trap 'rm -rf "$work"' EXIT
fi
mkdir -p "$work"
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }
