#!/usr/bin/env bash
# Soak test of the service: 20 volunteers upload stills over tus and submit them in batches of
# 50 for 10 minutes against a release build of `curator serve` on loopback, while 200 sockets
# send headers a line at a time and never finish, oversize uploads are tried every 200 ms, and
# one upload in twenty has its PATCH connection dropped half-way and is resumed from the offset
# the server reports. Then the server stops and `curator check --blobs` checks the store.
# Prints requests, uploads, submissions, the attacks refused and the server's memory at start,
# once warm and at the end.
#
# usage: bench/soak.sh [SECONDS]   (default 600; CURATOR_SOAK_VOLUNTEERS, _SLOW_SOCKETS too)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
CURATOR_SOAK_SECONDS="${1:-600}" \
    cargo test --release --test it soak::soak -- --ignored --nocapture 2>&1 |
    grep -E '^soak:|test result|panicked|assert'
