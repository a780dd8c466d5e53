#!/usr/bin/env python3
"""Drive a Franka Hand server with the real libfranka (pylibfranka 0.21.3 Gripper): homing,
read_once, grasp, move, stop, and a grasp that misses. Prints one JSON object:

  homing, grasp, grasp_miss, move, stop   what each call returned
  after_homing, after_grasp, after_move, after_stop   width, max_width, is_grasped, temperature
  time_increases    the state's time advanced between reads
"""
import argparse
import json
import sys
import time

import pylibfranka as franka


def snapshot(gripper):
    s = gripper.read_once()
    return {"width": s.width, "max_width": s.max_width, "is_grasped": s.is_grasped,
            "temperature": s.temperature, "time": s.time.to_sec()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ip", default="127.0.0.1")
    parser.add_argument("--object-width", type=float, required=True)
    args = parser.parse_args()
    g = franka.Gripper(args.ip)
    out = {"server_version": g.server_version()}
    out["homing"] = g.homing()
    out["after_homing"] = snapshot(g)
    out["grasp"] = g.grasp(args.object_width, 0.1, 60.0)
    time.sleep(0.2)
    out["after_grasp"] = snapshot(g)
    out["move"] = g.move(0.07, 0.1)
    out["after_move"] = snapshot(g)
    out["grasp_miss"] = g.grasp(args.object_width / 3.0, 0.1, 60.0)
    out["after_miss"] = snapshot(g)
    out["grasp_again"] = g.grasp(args.object_width, 0.1, 60.0)
    out["stop"] = g.stop()
    out["after_stop"] = snapshot(g)
    try:
        g.grasp(args.object_width, 0.1, 1000.0)
        out["invalid_force"] = "accepted"
    except Exception as exc:
        out["invalid_force"] = f"{type(exc).__name__}: {exc}"
    out["time_increases"] = out["after_stop"]["time"] > out["after_homing"]["time"]
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as exc:
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
        sys.exit(1)
