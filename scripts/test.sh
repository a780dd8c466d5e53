#!/usr/bin/env bash
# The test command of the README: every test of the workspace, on real processes and real shared
# memory where a test needs them. Benchmarks are not tests and do not run here.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p coop-runtime --bin coop
cargo nextest run --workspace --no-fail-fast
