#!/usr/bin/env bash
# Fuzz the wave-packet decoder for a bounded time (default 60 s): ./run.sh [SECONDS]
# Needs a nightly toolchain and cargo-fuzz (installed on first use).
set -euo pipefail
cd "$(dirname "$0")"
secs="${1:-60}"
command -v cargo-fuzz >/dev/null 2>&1 || cargo install cargo-fuzz --locked
corpus="$(mktemp -d)"
trap 'rm -rf "$corpus"' EXIT
cp seeds/decode_packet/* "$corpus"/
CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-1}" cargo +nightly fuzz run decode_packet "$corpus" -- \
    -max_total_time="$secs" -max_len=256
