#!/usr/bin/env python3
"""Press the end effector on a surface with the real libfranka (pylibfranka 0.21.3) and read
what the robot estimates: for an FCI server with a contact below the end effector (for coop's
emulator: --contact plane:z=...).

Twice: with a 10 N contact and 100 N / 100 N m collision thresholds (the press holds; the
estimates are read),
then with a 20 N upper force threshold (the robot's cartesian_reflex). Prints one JSON object:

  press        final O_F_ext_hat_K, K_F_ext_hat_K, tau_ext_hat_filtered, cartesian_contact,
               cartesian_collision, the EE height moved, the final robot mode
  reflex       the exception text of the second press and the robot mode after it
"""
import argparse
import json
import sys

import pylibfranka as franka


def press(robot, depth, seconds=2.0, hold=1.0):
    control = robot.start_cartesian_pose_control(franka.ControllerMode.CartesianImpedance)
    t = 0.0
    p0 = None
    last = None
    try:
        while True:
            s, period = control.readOnce()
            t += period.to_sec()
            if p0 is None:
                p0 = list(s.O_T_EE_c)
            last = s
            x = min(t / seconds, 1.0)
            shape = 10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5
            p = list(p0)
            p[14] -= depth * shape
            cmd = franka.CartesianPose(p)
            cmd.motion_finished = t >= seconds + hold
            control.writeOnce(cmd)
            if cmd.motion_finished:
                break
    except Exception as exc:  # a reflex
        del control
        return {"error": str(exc), "mode": str(robot.read_once().robot_mode)}
    del control
    return {
        "O_F_ext_hat_K": list(last.O_F_ext_hat_K),
        "K_F_ext_hat_K": list(last.K_F_ext_hat_K),
        "tau_ext_hat_filtered": list(last.tau_ext_hat_filtered),
        "cartesian_contact": list(last.cartesian_contact),
        "cartesian_collision": list(last.cartesian_collision),
        "ee_z_moved": last.O_T_EE[14] - p0[14],
        "mode": str(robot.read_once().robot_mode),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ip", default="127.0.0.1")
    parser.add_argument("--depth", type=float, default=0.05)
    args = parser.parse_args()
    robot = franka.Robot(args.ip, franka.RealtimeConfig.kIgnore)
    # Contact above 10 N, collision above 100 N / 100 N m.
    robot.set_collision_behavior([100.0] * 7, [100.0] * 7, [10.0] * 6, [100.0] * 6)
    held = press(robot, args.depth)
    # Back up, then press again with a low force threshold.
    robot.automatic_error_recovery()
    back = press(robot, -args.depth)
    robot.set_collision_behavior([100.0] * 7, [100.0] * 7, [5.0] * 6, [20.0] * 6)
    reflex = press(robot, args.depth)
    robot.automatic_error_recovery()
    print(json.dumps({"press": held, "back": back, "reflex": reflex,
                      "recovered": str(robot.read_once().robot_mode)}))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as exc:
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
        sys.exit(1)
