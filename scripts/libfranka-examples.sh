#!/usr/bin/env bash
# Run libfranka's own example programs against `coop emulate panda`, unmodified except for the
# real-time configuration (RealtimeConfig kIgnore: this machine need not be a real-time host).
#
#   scripts/libfranka-examples.sh LIBFRANKA_CHECKOUT [python|cpp|all]
#
# LIBFRANKA_CHECKOUT is a clone of https://github.com/frankarobotics/libfranka at the release
# matching the installed pylibfranka (0.21.x). The repository ships no copy of libfranka's code:
# the examples are copied from the checkout into $WORK, patched there, and run from there.
#
# python: every program in pylibfranka/examples/ (pylibfranka from the project's venv,
#         scripts/python-env.sh). cpp: the C++ examples below, built with cmake against a
#         libfranka build: $LIBFRANKA_BUILD (a build directory holding FrankaConfig.cmake) or one
#         made here from the checkout (Debian's cmake, libpoco-dev, libeigen3-dev, libfmt-dev
#         and pip's Pinocchio in $PYTHON's environment, `pip install pin cmeel-urdfdom-headers`,
#         are enough: Pinocchio 4.1's CMake files need urdfdom_headers, which `pin` does not
#         pull in).
#
# Each example gets a fresh emulator (the hand on the next port, an object of 20 mm between its
# fingers); an example that waits for Enter is fed one. A row passes when the program exits 0,
# prints no error, and the emulator's report names no reflex. One line per example goes to
# stdout and to $WORK/results.tsv: example, verdict, exit code, seconds, the emulator's success
# rate, its reflexes, and the program's last line. cartesian_impedance_control, which runs until
# stopped, is stopped after $ENDLESS_S seconds (default 10) and passes if it was still running.
#
# Environment: COOP (default target/debug/coop; build it first), WORK (default
# target/libfranka-examples), PYTHON (default: the venv's), TIMEOUT_S per example (default 120).
set -euo pipefail

usage() {
    sed -n '2,4p' "$0" >&2
    exit 2
}
[ $# -ge 1 ] || usage
checkout=$(cd "$1" && pwd)
which=${2:-all}
case "$which" in python | cpp | all) ;; *) usage ;; esac
root=$(cd "$(dirname "$0")/.." && pwd)
coop=${COOP:-$root/target/debug/coop}
work=${WORK:-$root/target/libfranka-examples}
timeout_s=${TIMEOUT_S:-120}
object_width=0.02
[ -x "$coop" ] || { echo "no coop binary at $coop (cargo build --bin coop)" >&2; exit 2; }
[ -d "$checkout/examples" ] && [ -d "$checkout/pylibfranka/examples" ] ||
    { echo "$checkout is not a libfranka checkout (no examples/, pylibfranka/examples/)" >&2; exit 2; }
mkdir -p "$work"
enter=$work/enter
printf '\n%.0s' $(seq 100) >"$enter"
results=$work/results.tsv
: >"$results"
failed=0

# run_example NAME COMMAND...: one emulator, one example, one result line.
run_example() {
    local name=$1 endless=0 limit=$timeout_s
    shift
    # cartesian_impedance_control holds its pose until stopped: it gets ENDLESS_S seconds.
    case "$name" in cpp/cartesian_impedance_control) endless=1 limit=${ENDLESS_S:-10} ;; esac
    local log=$work/$name.log report=$work/$name.emulator.json errlog=$work/$name.emulator.log
    mkdir -p "$(dirname "$log")"
    "$coop" emulate panda --bind 127.0.0.1 --port 1337 --gripper-object "$object_width" \
        >"$report" 2>"$errlog" &
    local emulator=$!
    local waited=0
    until grep -q "listening on" "$errlog" 2>/dev/null; do
        sleep 0.1
        waited=$((waited + 1))
        if [ $waited -gt 100 ] || ! kill -0 $emulator 2>/dev/null; then
            echo "emulator did not start for $name:" >&2
            cat "$errlog" >&2
            kill $emulator 2>/dev/null || true
            exit 1
        fi
    done
    local start=$SECONDS rc=0
    # Enter for every prompt; the examples' stdout and stderr together.
    timeout "$limit" "$@" <"$enter" >"$log" 2>&1 || rc=$?
    local took=$((SECONDS - start))
    kill -TERM $emulator
    wait $emulator || true
    local verdict
    verdict=$(PYTHONDONTWRITEBYTECODE=1 "$python_for_report" - "$report" "$log" "$rc" "$endless" <<'EOF'
import json, re, sys
report_path, log_path, rc = sys.argv[1], sys.argv[2], int(sys.argv[3])
endless = sys.argv[4] == "1"
try:
    report = json.loads(open(report_path).read().strip().splitlines()[-1])
except Exception as exc:
    print(f"FAIL\t{rc}\t-\tno emulator report ({exc})"); sys.exit()
reflexes = sorted({r for s in report["sessions"] for r in s["reflexes"]})
log = open(log_path, errors="replace").read()
lines = [l for l in log.splitlines() if l.strip()]
last = lines[-1][:100] if lines else ""
# The Python examples print their exceptions and return without an exit status.
# libfranka's exceptions read "libfranka: ..."; the examples print them and the Python ones
# return without an exit status.
error = re.search(r"Traceback|Error occurred|libfranka: |Exception|Failed|Object lost", log)
# An example that runs until stopped passes when it was still running, error-free, at the end.
ok = (rc == 0 or (rc == 124 and endless)) and not error and not reflexes
print(f"{'PASS' if ok else 'FAIL'}\t{rc}\t{report['success_rate']:.5f}\t"
      f"{','.join(reflexes) or '-'}\t{last}")
EOF
)
    local line="$name	${verdict%%	*}	$took	${verdict#*	}"
    echo "$line" | tee -a "$results"
    case "$verdict" in PASS*) ;; *) failed=$((failed + 1)) ;; esac
}

python=${PYTHON:-$(bash "$root/scripts/python-env.sh")}
python_for_report=$python

if [ "$which" != cpp ]; then
    "$python" -c 'import pylibfranka' ||
        { echo "pylibfranka is not installed in $python (tests/python/requirements.txt)" >&2; exit 2; }
    pydir=$work/pylibfranka-examples
    rm -rf "$pydir"
    cp -r "$checkout/pylibfranka/examples" "$pydir"
    for f in "$pydir"/*.py; do
        # The one change: no real-time scheduling demanded of this host.
        sed -i -E 's/\bRobot\(args\.ip\)/Robot(args.ip, __import__("pylibfranka").RealtimeConfig.kIgnore)/' "$f"
    done
    for f in "$pydir"/*.py; do
        name=$(basename "$f" .py)
        [ "$name" = example_common ] && continue
        args=(--ip 127.0.0.1)
        [ "$name" = move_gripper ] && args+=(--width "$object_width")
        run_example "py/$name" "$python" "$f" "${args[@]}"
    done
fi

if [ "$which" != python ]; then
    cpp_examples=(echo_robot_state communication_test generate_joint_position_motion
        generate_cartesian_pose_motion generate_cartesian_velocity_motion joint_impedance_control
        cartesian_impedance_control grasp_object)
    build=${LIBFRANKA_BUILD:-}
    if [ -z "$build" ]; then
        build=$work/libfranka-build
        # pip's Pinocchio installs its CMake files below the environment's cmeel prefix.
        prefix=$("$python" -m cmeel cmake 2>/dev/null | tail -1) ||
            { echo "no cmeel prefix in $python: pip install pin cmeel-urdfdom-headers" >&2; exit 2; }
        cmake -S "$checkout" -B "$build" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTS=OFF \
            -DBUILD_EXAMPLES=OFF -DCMAKE_PREFIX_PATH="$prefix" >"$work/libfranka-cmake.log"
        cmake --build "$build" -j 2 >"$work/libfranka-build.log"
    fi
    [ -f "$build/FrankaConfig.cmake" ] || { echo "no FrankaConfig.cmake in $build" >&2; exit 2; }
    src=$work/cpp-src
    rm -rf "$src"
    mkdir -p "$src"
    cp -r "$checkout/examples" "$checkout/cmake" "$src/"
    for f in "$src"/examples/*.cpp; do
        # The one change: no real-time scheduling demanded of this host.
        sed -i -E 's/franka::Robot robot\(argv\[1\]\);/franka::Robot robot(argv[1], franka::RealtimeConfig::kIgnore);/' "$f"
    done
    cmake -S "$src/examples" -B "$work/cpp-build" -DCMAKE_BUILD_TYPE=Release \
        -DFranka_DIR="$build" >"$work/examples-cmake.log"
    cmake --build "$work/cpp-build" -j 2 --target "${cpp_examples[@]}" >"$work/examples-build.log"
    for name in "${cpp_examples[@]}"; do
        args=(127.0.0.1)
        [ "$name" = grasp_object ] && args+=(1 "$object_width")
        run_example "cpp/$name" "$work/cpp-build/$name" "${args[@]}"
    done
fi

echo "$failed example(s) failed; results in $results" >&2
[ $failed -eq 0 ]
