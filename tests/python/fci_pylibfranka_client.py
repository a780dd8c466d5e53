#!/usr/bin/env python3
"""Drive an FCI server with the real libfranka (pylibfranka 0.21.3, protocol v10).

Connects with the realtime check disabled (RealtimeConfig.kIgnore: no PREEMPT_RT kernel here),
reads the robot state, configures collision behaviour and impedances the way applications do,
then runs joint-impedance torque control holding the start pose for --seconds of robot time at
the robot's 1 kHz, and prints one JSON object on stdout:

  initial_q, initial_time_ms   the state read before control (the emulator's, if it is one)
  libfranka_gravity            g(q) from libfranka's load_model() (Pinocchio on the served URDF)
  gravity_error                max |g - (tau_J - tau_J_d)|: libfranka's model vs the server's
                               gravity compensation (N m)
  count                        control cycles run (readOnce/writeOnce pairs)
  robot_ms                     robot time covered by the loop (message_id difference)
  success_rate_mean/min/last   the robot's control_command_success_rate seen in the loop
  max_abs_q_error              largest |q - q_start| during the loop (rad)
  final_robot_mode             robot mode after the motion finished

Exit status 0 on success; a libfranka exception is printed as JSON {"error": ...}, exit 1.
"""
import argparse
import json
import sys

import pylibfranka as franka

# Joint impedance gains (N m/rad, N m s/rad): soft enough for the 1 kHz discrete loop.
K = [60.0, 60.0, 60.0, 60.0, 25.0, 15.0, 5.0]
D = [5.0, 5.0, 5.0, 5.0, 3.0, 2.5, 1.5]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ip", default="127.0.0.1")
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()

    robot = franka.Robot(args.ip, franka.RealtimeConfig.kIgnore)
    state = robot.read_once()
    q_start = list(state.q)
    initial_time_ms = round(state.time.to_sec() * 1000.0)
    # libfranka's own model (Pinocchio on the URDF the server sends in GetRobotModel) against the
    # gravity the server compensates: tau_J - tau_J_d = g(q) at rest.
    model = robot.load_model()
    gravity = model.gravity(state)
    gravity_error = max(abs(g - (tj - tjd)) for g, tj, tjd in zip(gravity, state.tau_J, state.tau_J_d))
    robot.set_collision_behavior([20.0] * 7, [20.0] * 7, [20.0] * 6, [20.0] * 6)
    robot.set_joint_impedance([3000.0, 3000.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0])
    robot.set_cartesian_impedance([3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0])

    control = robot.start_torque_control()
    count = 0
    rates = []
    max_err = 0.0
    t0_ms = None
    last_ms = None
    while True:
        s, _period = control.readOnce()
        now_ms = s.time.to_sec() * 1000.0
        if t0_ms is None:
            t0_ms = now_ms
        last_ms = now_ms
        q, dq = s.q, s.dq
        tau = [K[i] * (q_start[i] - q[i]) - D[i] * dq[i] for i in range(7)]
        max_err = max(max_err, max(abs(q[i] - q_start[i]) for i in range(7)))
        if count > 0:
            rates.append(s.control_command_success_rate)
        count += 1
        command = franka.Torques(tau)
        finished = (now_ms - t0_ms) >= args.seconds * 1000.0
        if finished:
            command.motion_finished = True
        control.writeOnce(command)
        if finished:
            break
    del control
    after = robot.read_once()
    print(json.dumps({
        "initial_q": q_start,
        "initial_time_ms": initial_time_ms,
        "initial_O_ddP_O": list(state.O_ddP_O),
        "libfranka_gravity": list(gravity),
        "gravity_error": gravity_error,
        "count": count,
        "robot_ms": last_ms - t0_ms,
        "success_rate_mean": sum(rates) / len(rates) if rates else 0.0,
        "success_rate_min": min(rates) if rates else 0.0,
        "success_rate_last": rates[-1] if rates else 0.0,
        "max_abs_q_error": max_err,
        "final_robot_mode": str(after.robot_mode),
    }))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as exc:  # libfranka exceptions: report them as data
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
        sys.exit(1)
