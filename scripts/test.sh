#!/usr/bin/env bash
# The test command of the README: installs what the tests need on a fresh machine, then runs every
# test of the workspace, on real processes and real shared memory where a test needs them.
# Benchmarks are not tests and do not run here.
#
# Set-up (each step skipped when already done):
# - the project's Python environment `.venv/` with the reference software the tests compare
#   against (Pinocchio, the real libfranka's Python binding): scripts/python-env.sh;
# - cargo-nextest, the test runner;
# - cyclictest (Debian rt-tests), for `coop bench jitter`'s side-by-side comparison, when this
#   user may install Debian packages.
#
# Four passes: first everything that does not keep real time, in parallel; then the tests that
# keep real time (1 kHz FCI exchange with the real libfranka, real-time agent processes, fault
# injection, the radio watchdog) one at a time, so that on a 2-core machine they do not compete
# with each other for the CPU; then the doctests of the public entry points; last the Python
# package's suite.
set -euo pipefail
cd "$(dirname "$0")/.."

COOP_PYTHON=$(bash scripts/python-env.sh)
export COOP_PYTHON
# The Python package's native module builds against this interpreter.
export PYO3_PYTHON="$COOP_PYTHON"

if ! cargo nextest --version >/dev/null 2>&1; then
  cargo install --locked cargo-nextest
fi
if ! command -v cyclictest >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  (apt-get update -qq && apt-get install -y -qq rt-tests >/dev/null) \
    || echo "test.sh: rt-tests not installed; coop bench jitter runs without cyclictest" >&2
fi

# The tests across hosts make network namespaces; as root they must run (not skip).
if [ "$(id -u)" = 0 ]; then export CI="${CI:-1}"; fi

# The tests start target/debug/coop as real processes: build it (and everything) first.
cargo build --workspace --all-targets
# The FCI exchange tests (coop's client against the emulator, 1 kHz UDP in one process) are
# real-time tests too: in the parallel pass they compete for the two cores and miss deadlines.
realtime='binary(panda_example) | binary(deploy_guide) | binary(doctor_cli) | binary(doctor_emulators) | binary(fci_pylibfranka) | binary(franka_gripper) | binary(run_realtime) | binary(run_hardware) | binary(run_faults) | binary(run_signals) | binary(run_hosts) | binary(live_view) | binary(elisa3_station) | binary(rt_periodic)'
realtime="$realtime | binary(/^franka_(backend|client_emulator|client_modes|contact|emulator_hardening|motion_generators|no_alloc)$/)"
# Every pass runs even when an earlier one failed, so one run shows every failure.
failed=0
cargo nextest run --workspace --no-fail-fast -E "not ($realtime)" || failed=1
cargo nextest run --workspace --no-fail-fast -E "$realtime" --test-threads 1 || failed=1
# The examples in the API docs (nextest does not run doctests).
cargo test --workspace --doc || failed=1
# The Python package (python/): installed from this build into .venv/, then its suite, which
# compares runs from Python with `coop sim` to the bit.
bash scripts/python-package.sh || failed=1
"$COOP_PYTHON" -m pytest -q python/tests || failed=1
exit "$failed"
