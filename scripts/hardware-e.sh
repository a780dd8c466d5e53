#!/usr/bin/env bash
# Section 7's experiments E1-E3 through `coop run` on the robots' wire protocols: the Panda
# agent drives `coop emulate panda` (FCI v5 over TCP/UDP, 1 kHz) and the Elisa-3 agent drives
# `coop emulate elisa3` (the base station's 64-byte USB packets over a socket), both methods.
# The Panda agent's model includes the reflected motor inertia of the emulator's default plant
# (`drives = "panda"`).
# Usage: [WATCHDOG_MS=50] scripts/hardware-e.sh [COOP_BINARY] [OUT_DIR]
# (the Elisa-3 station's watchdog; this VM's occasional 40-60 ms stalls of every process trip
# the default 50 ms at 100 Hz now and then, which stops the robot and fails that run)
set -euo pipefail
cd "$(dirname "$0")/.."
coop=${1:-target/release/coop}
out=${2:-/tmp/coop-hardware-e}
mkdir -p "$out"
watchdog=${WATCHDOG_MS:-50}.0
sock="$out/elisa3.sock"
"$coop" emulate panda --port 0 --version 5 2>"$out/panda.log" &
panda=$!
"$coop" emulate elisa3 --socket "$sock" --robots 3533 --start=-0.273,-0.3,0 2>"$out/elisa3.log" &
elisa=$!
trap 'kill $panda $elisa 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  grep -q "listening on" "$out/panda.log" && grep -q "base station" "$out/elisa3.log" && break
  sleep 0.1
done
addr=$(sed -n 's/.*listening on \([0-9.:]*\),.*/\1/p' "$out/panda.log")
for e in paper-e1-leader paper-e2-leaderless paper-e3-delay-loss; do
  sed -e "0,/^name = \"panda\"$/s||name = \"panda\"\nbackend = { kind = \"panda-fci\", robot = \"$addr\", protocol = \"v5\" }\ndrives = \"panda\"|" \
      -e "0,/^name = \"elisa3\"$/s||name = \"elisa3\"\nbackend = { kind = \"elisa3\", station = \"$sock\", address = 3533, origin = [-0.273, -0.3, 0.0], watchdog_ms = $watchdog }|" \
      "scenarios/$e.toml" > "$out/$e.toml"
  for m in r-pbc ida-pbc; do
    "$coop" run "$out/$e.toml" --method "$m" -q --summary "$out/$e-$m.json" || echo "$e $m: coop run failed"
    "$coop" sim "scenarios/$e.toml" --method "$m" -q --summary "$out/$e-$m-sim.json"
    python3 - "$out/$e-$m.json" "$out/$e-$m-sim.json" "$e" "$m" <<'PY'
import json, sys
run, sim = (json.load(open(p)) for p in sys.argv[1:3])
r = run["run"]["agents"]
print(f"{sys.argv[3]:22s} {sys.argv[4]:8s} error at {run['duration_s']:.0f} s: run {run['edges'][0]['error_final_m']:.4f} m, sim {sim['edges'][0]['error_final_m']:.4f} m; "
      + "; ".join(f"{a['name']} {a['cycles']} cycles, {a['deadline_misses']} misses" for a in r))
PY
  done
done
