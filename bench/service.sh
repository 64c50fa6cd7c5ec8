#!/usr/bin/env bash
# Service load benchmark: the integration test of 20 concurrent volunteers uploading 1,000
# stills each over tus (creation-with-upload, one request per still) and submitting them,
# against a release build of `curator serve` on loopback. Prints uploads/s, the p50/p99 latency
# of an upload and the server's peak memory.
#
# A second run has each volunteer submit in batches of CURATOR_LOAD_BATCH stills (default 10:
# 2,000 submissions), so that the store grows while submissions are answered; it prints the
# median and p95 latency of the first and of the last 100 submissions, which stay alike when
# a submission's checks cost what it adds rather than what the store holds.
#
# usage: bench/service.sh
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
run() {
    CURATOR_LOAD_VOLUNTEERS=20 CURATOR_LOAD_STILLS=1000 "$@" \
        cargo test --release --test it service::concurrent_volunteers -- --nocapture 2>&1 |
        grep -E '^load:|test result'
}
run env
run env CURATOR_LOAD_BATCH="${CURATOR_LOAD_BATCH:-10}"
