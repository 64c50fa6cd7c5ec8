#!/usr/bin/env bash
# Service load benchmark: the integration test of 20 concurrent volunteers uploading 1,000
# stills each over tus (creation-with-upload, one request per still) and submitting them,
# against a release build of `curator serve` on loopback. Prints uploads/s, the p50/p99 latency
# of an upload and the server's peak memory.
#
# usage: bench/service.sh
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
CURATOR_LOAD_VOLUNTEERS=20 CURATOR_LOAD_STILLS=1000 \
    cargo test --release --test it service::concurrent_volunteers -- --nocapture 2>&1 |
    grep -E '^load:|test result'
