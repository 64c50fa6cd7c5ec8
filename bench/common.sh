# Shared by the benchmark scripts: parses --work DIR and --no-build, builds the release
# binaries, and prepares the work folder. Source it after `set -euo pipefail`; it sets
# `root`, `curator`, `testdata` and `work`, and defines `now`, `elapsed`, `ensure_short_tree`
# `ensure_journeys` and `ingest_and_accept`.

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

# 100 products × 36 model views at the 986×653 rendition with masks, 10,000 phone-sized query
# stills, and the catalogue, generated once into $work.
ensure_short_tree() {
    if [[ ! -d "$work/models/prd100" ]]; then
        echo "generating 100 products × 36 views at 986×653 with masks"
        "$testdata" models --products 1-100 --width 986 --height 653 --out "$work/models" >/dev/null
    fi
    if [[ ! -f "$work/products.csv" || ! -d "$work/queries" ]]; then
        echo "generating 10,000 query stills"
        "$testdata" phone-jpegs --count 10000 --out "$work/queries" --products "$work/products-30.csv" >/dev/null
        python3 - "$work/products.csv" <<'PY'
import sys
with open(sys.argv[1], "w") as out:
    out.write("product_id,name,first_release\n")
    for n in range(1, 101):
        out.write(f"prd{n:03},Product {n:03},{'SHORT-30' if n <= 30 else 'SHORT-100'}\n")
PY
    fi
}

# 60 journeys of about 1,500 frames (ten passes over six corridors of the published lengths),
# generated once into $work/journeys.
ensure_journeys() {
    if [[ ! -f "$work/journeys/truth.csv" ]]; then
        echo "generating 60 journeys into $work/journeys"
        "$testdata" journeys --count 60 --jpeg --out "$work/journeys" >/dev/null
    fi
}

# ingest_and_accept STORE: a fresh store holding $work's journeys (aligned), catalogue, model
# views and queries, every contribution accepted.
ingest_and_accept() {
    local store="$1" ids
    rm -rf "$store"
    "$curator" --store "$store" init >/dev/null
    "$curator" --store "$store" ingest journey "$work"/journeys/C*-P* >/dev/null
    "$curator" --store "$store" align all --json >/dev/null 2>&1
    "$curator" --store "$store" ingest products "$work/products.csv" >/dev/null
    "$curator" --store "$store" ingest models "$work/models" >/dev/null
    "$curator" --store "$store" ingest queries "$work/queries" >/dev/null || true
    ids=$("$curator" --store "$store" review list --state pending --json |
        python3 -c 'import json, sys; print(" ".join(str(json.loads(l)["id"]) for l in sys.stdin))')
    # shellcheck disable=SC2086
    "$curator" --store "$store" review accept $ids --by bench >/dev/null 2>&1
}
