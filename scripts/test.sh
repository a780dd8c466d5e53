#!/usr/bin/env bash
# The test command of the README: every test of the workspace, on real processes and real shared
# memory where a test needs them. Benchmarks are not tests and do not run here.
#
# Two passes: first everything that does not keep real time, in parallel; then the tests that
# keep real time (1 kHz FCI exchange with the real libfranka, real-time agent processes, fault
# injection, the radio watchdog) one at a time, so that on a 2-core machine they do not compete
# with each other for the CPU.
set -euo pipefail
cd "$(dirname "$0")/.."
# The tests start target/debug/coop as real processes: build it (and everything) first.
cargo build --workspace --all-targets
realtime='binary(fci_pylibfranka) | binary(run_realtime) | binary(run_hardware) | binary(run_faults) | binary(elisa3_station) | binary(rt_periodic)'
cargo nextest run --workspace --no-fail-fast -E "not ($realtime)"
cargo nextest run --workspace --no-fail-fast -E "$realtime" --test-threads 1
