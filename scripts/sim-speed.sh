#!/usr/bin/env bash
# Simulator speed in alternating rounds (BENCHMARKS.md, "Simulator speed" parts 2 and 3): each
# round runs every scenario with every binary in turn, under `perf stat -e task-clock`, so that
# binaries are compared within a round on a shared, noisy machine.
#
#   scripts/sim-speed.sh ROUNDS OUT.csv NAME=COOP_BINARY [NAME=COOP_BINARY ...]
#
# Scenarios are generated into $WORK (default target/sim-speed) on first use: ring10, ring100,
# ring1000, ring10000 (`coop generate ring --agents N --leaders 1 --formation circle`),
# rgg10000 (`coop generate random-geometric --agents 10000 ...`, about 100 000 edges), and s1, s2
# (the shipped two-arm scenarios). SPECS lists scenario:duration_s pairs (default below); THREADS
# the --threads values (default "1 2"; a binary without --threads is named `*before*`: it runs once,
# without the flag). Each row: round, binary, scenario, duration, threads, CPU ms (task-clock),
# the loop's wall time from the summary (`wall_time_s`), and the load average when it started.
# Subtract a run at --duration 0.001 to take the setup out of a per-step figure.
set -euo pipefail
[ $# -ge 3 ] || { sed -n '6p' "$0" >&2; exit 2; }
rounds=$1 out=$2
shift 2
root=$(cd "$(dirname "$0")/.." && pwd)
work=${WORK:-$root/target/sim-speed}
specs=${SPECS:-"s1:10 s2:10 ring10:10 ring100:10 ring1000:2 ring10000:0.3 ring10000:0.001 rgg10000:0.02 rgg10000:0.001"}
threads=${THREADS:-"1 2"}
command -v perf >/dev/null || { echo "perf is needed (linux-perf)" >&2; exit 2; }
mkdir -p "$work"
first=${1#*=}
scenario() { # NAME -> path, generated with the first binary if missing
    local f=$work/$1.toml
    case $1 in
    s1) f=$root/scenarios/paper-s1-ida-two-arms.toml ;;
    s2) f=$root/scenarios/paper-s2-rpbc-two-arms.toml ;;
    ring*) [ -f "$f" ] || "$first" generate ring --agents "${1#ring}" --leaders 1 --formation circle --out "$f" >/dev/null ;;
    rgg*) [ -f "$f" ] || "$first" generate random-geometric --agents "${1#rgg}" --leaders 1 --formation circle --out "$f" >/dev/null ;;
    *) echo "unknown scenario $1" >&2; exit 2 ;;
    esac
    echo "$f"
}
cpu_ms() { perf stat -x, -e task-clock "$@" 2>&1 >/dev/null | grep task-clock | cut -d, -f1; }
echo "round,binary,scenario,duration_s,threads,cpu_ms,loop_wall_s,load1" >"$out"
for r in $(seq 1 "$rounds"); do
    for spec in $specs; do
        name=${spec%%:*} d=${spec##*:}
        file=$(scenario "$name")
        for pair in "$@"; do
            label=${pair%%=*} bin=${pair#*=}
            for th in $threads; do
                extra=(--threads "$th")
                case $label in *before*) [ "$th" = "${threads%% *}" ] || continue; extra=() ;; esac
                load=$(cut -d' ' -f1 /proc/loadavg)
                c=$(cpu_ms "$bin" sim "$file" --duration "$d" --quiet --summary "$work/s.json" "${extra[@]}")
                w=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['wall_time_s'])" "$work/s.json")
                echo "$r,$label,$name,$d,${extra[1]:-1},$c,$w,$load" >>"$out"
            done
        done
    done
done
echo "$out: $(($(wc -l <"$out") - 1)) rows" >&2
