#!/usr/bin/env python3
"""Drive every control mode of an FCI server with the real libfranka (pylibfranka 0.21.3).

coop's own client, not a copy of libfranka's examples: it makes the calls those examples make
(connect with RealtimeConfig.kIgnore, read_once, set_collision_behavior, set_joint_impedance,
set_cartesian_impedance, set_EE, set_K, set_load, load_model, every start_*_control with both
internal controllers, torque control with the model's Coriolis vector, the asynchronous position
handler, stop, automatic_error_recovery) and checks what comes back against the server's model:

  initial_q                   the state read at connect (the emulator's distinctive start pose)
  modes[name]                 per motion: cycles, robot time, what moved (desired and measured),
                              the largest tracking error, the final robot mode
  model                       libfranka's Pinocchio model against the state: gravity error
                              |g - (tau_J - tau_J_d)|; per motion, |J_EE dq - dO_T_EE/dt|
  jump_error                  the exception a 1 mrad joint jump raised (its reflex name)
  async                       the asynchronous handler's final feedback and q_d
  payload                     set_load / set_EE / set_K: what the state reports, libfranka's
                              gravity with the load against the server's, O_T_EE's offset, and
                              a Cartesian motion with them

Prints one JSON object on stdout; a libfranka exception outside the expected one is printed as
{"error": ...} with exit status 1.
"""
import argparse
import json
import math
import sys
import time

import pylibfranka as franka

SECONDS = 1.0


def bump(t):
    """0 -> 1 -> 0 over SECONDS with zero slope at both ends."""
    return 0.5 * (1.0 - math.cos(2.0 * math.pi * t / SECONDS))


def ee_velocity(model, s):
    """Translational EE velocity from libfranka's model: J(q) dq (J column-major 6x7)."""
    j = model.zero_jacobian(s)
    return [sum(j[6 * c + r] * s.dq[c] for c in range(7)) for r in range(3)]


def run_generator(robot, model, generator, controller):
    start = {
        "joint_position": robot.start_joint_position_control,
        "joint_velocity": robot.start_joint_velocity_control,
        "cartesian_pose": robot.start_cartesian_pose_control,
        "cartesian_velocity": robot.start_cartesian_velocity_control,
    }[generator]
    control = start(controller)
    t = 0.0
    first = None
    cycles = 0
    worst = 0.0
    jacobian_error = 0.0
    prev = None
    while True:
        s, period = control.readOnce()
        t += period.to_sec()
        if first is None:
            first = s
        if prev is not None and round(period.to_sec() * 1000.0) == 1:
            # libfranka's Jacobian of the EE frame against how the emulator's O_T_EE moved.
            v = ee_velocity(model, s)
            fd = [(a - b) / 1e-3 for a, b in zip(s.O_T_EE[12:15], prev.O_T_EE[12:15])]
            jacobian_error = max(jacobian_error, max(abs(a - b) for a, b in zip(v, fd)))
        prev = s
        cycles += 1
        if cycles > 1:
            worst = max(worst, max(abs(a - b) for a, b in zip(s.O_T_EE[12:15], s.O_T_EE_d[12:15])))
        done = t >= SECONDS
        if generator == "joint_position":
            q = list(first.q_d)
            for j in (3, 4, 6):
                q[j] += 0.2 * bump(t)
            cmd = franka.JointPositions(q)
        elif generator == "joint_velocity":
            w = 0.3 * bump(t)
            cmd = franka.JointVelocities([0.0, 0.0, 0.0, w, w, w, w])
        elif generator == "cartesian_pose":
            p = list(first.O_T_EE_c)
            p[12] += 0.05 * bump(t)
            p[14] -= 0.03 * bump(t)
            cmd = franka.CartesianPose(p)
        else:
            cmd = franka.CartesianVelocities([0.0, 0.0, 0.1 * bump(t), 0.0, 0.0, 0.0])
        cmd.motion_finished = done
        control.writeOnce(cmd)
        if done:
            last = s
            break
    del control
    after = robot.read_once()
    return {
        "cycles": cycles,
        "robot_ms": (last.time.to_sec() - first.time.to_sec()) * 1000.0,
        "q_d_moved": [b - a for a, b in zip(first.q_d, last.q_d)],
        "ee_d_moved": [b - a for a, b in zip(first.O_T_EE_d[12:15], last.O_T_EE_d[12:15])],
        "ee_moved": [b - a for a, b in zip(first.O_T_EE[12:15], after.O_T_EE[12:15])],
        "max_ee_tracking_error": worst,
        "max_jacobian_velocity_error": jacobian_error,
        "final_robot_mode": str(after.robot_mode),
    }


def run_torque(robot, model):
    """Joint impedance with the model's Coriolis vector, holding the pose for SECONDS."""
    control = robot.start_torque_control()
    k = [600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0]
    d = [50.0, 50.0, 50.0, 50.0, 30.0, 25.0, 15.0]
    q0 = None
    t = 0.0
    cycles = 0
    worst = 0.0
    while True:
        s, period = control.readOnce()
        t += period.to_sec()
        if q0 is None:
            q0 = list(s.q)
        c = model.coriolis(s)
        tau = [k[j] * (q0[j] - s.q[j]) - d[j] * s.dq[j] + c[j] for j in range(7)]
        worst = max(worst, max(abs(q0[j] - s.q[j]) for j in range(7)))
        cycles += 1
        cmd = franka.Torques(tau)
        cmd.motion_finished = t >= SECONDS
        control.writeOnce(cmd)
        if cmd.motion_finished:
            break
    del control
    return {"cycles": cycles, "max_q_error": worst}


def run_jump(robot):
    """A 1 mrad step on joint 3 after 100 cycles: the robot's reflex, by name."""
    control = robot.start_joint_position_control(franka.ControllerMode.JointImpedance)
    base = None
    n = 0
    try:
        while n < 400:
            s, _ = control.readOnce()
            if base is None:
                base = list(s.q_d)
            q = list(base)
            n += 1
            if n >= 100:
                q[2] += 1e-3
            control.writeOnce(franka.JointPositions(q))
    except Exception as exc:  # the expected ControlException
        del control
        return {"text": str(exc), "cycles": n, "mode": str(robot.read_once().robot_mode)}
    return {"text": None, "cycles": n}


def run_async(robot):
    """The asynchronous position handler: one target 0.1 rad away, sent at 50 Hz."""
    h = franka.AsyncPositionControlHandler
    result = h.configure(robot, h.Configuration(
        maximum_joint_velocities=[0.655, 0.655, 0.655, 0.655, 1.315, 1.315, 1.315],
        goal_tolerance=1e-3))
    if result.error_message is not None:
        return {"error": result.error_message}
    handler = result.handler
    reached_after = None
    t0 = time.monotonic()
    target = None
    while time.monotonic() - t0 < 5.0:
        fb = handler.get_target_feedback()
        if fb.error_message is not None:
            return {"error": fb.error_message}
        if target is None:
            # The first feedback read a state; the target is relative to the start pose.
            target = [q + 0.1 for q in INITIAL_Q]
        r = handler.set_joint_position_target(h.JointPositionTarget(joint_positions=target))
        if r.error_message is not None:
            return {"error": r.error_message}
        if str(fb.status).endswith("kTargetReached"):
            reached_after = time.monotonic() - t0
            break
        time.sleep(0.02)
    handler.stop_control()
    after = robot.read_once()
    return {
        "reached_after_s": reached_after,
        "final_status": str(fb.status),
        "q_moved": [a - b for a, b in zip(after.q, INITIAL_Q)],
        "final_robot_mode": str(after.robot_mode),
    }


def run_payload(robot, model):
    """set_load, set_EE and set_K take effect: the state reports them, libfranka's model of the
    state (arm URDF + end effector + load) matches the gravity the server compensates, O_T_EE
    moves to the new end effector, and a Cartesian motion runs with them."""
    s0 = robot.read_once()
    robot.set_load(1.5, [0.0, 0.0, 0.05], [0.002, 0.0, 0.0, 0.0, 0.002, 0.0, 0.0, 0.0, 0.002])
    robot.set_EE([1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0.05, 1.0])
    robot.set_K([1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0.01, 0, 0, 1.0])
    # A state already on its way when the last reply arrived may predate it: read a newer one.
    s1 = robot.read_once()
    t = s1.time.to_sec()
    while robot.read_once().time.to_sec() < t + 0.002:
        pass
    s1 = robot.read_once()
    gravity = model.gravity(s1)
    gravity_error = max(abs(g - (tj - tjd)) for g, tj, tjd in zip(gravity, s1.tau_J, s1.tau_J_d))
    ee_z = s0.O_T_EE[8:11]
    moved = [s1.O_T_EE[12 + i] - s0.O_T_EE[12 + i] - 0.05 * ee_z[i] for i in range(3)]
    motion = guarded(robot, run_generator, robot, model, "cartesian_pose",
                     franka.ControllerMode.CartesianImpedance)
    robot.set_load(0.0, [0.0, 0.0, 0.0], [0.0] * 9)
    identity = [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0]
    robot.set_EE(identity)
    robot.set_K(identity)
    return {
        "m_ee": s0.m_ee,
        "F_T_NE": list(s0.F_T_NE),
        "m_load": s1.m_load,
        "m_total": s1.m_total,
        "NE_T_EE": list(s1.NE_T_EE),
        "EE_T_K": list(s1.EE_T_K),
        "tau_J_change": [b - a for a, b in zip(s0.tau_J, s1.tau_J)],
        "gravity_error": gravity_error,
        "ee_offset_error": max(abs(m) for m in moved),
        "motion": motion,
    }


INITIAL_Q = None


def guarded(robot, run, *args):
    """Run one motion; a libfranka exception is recorded (and the robot recovered) so that the
    other modes still run and the test can name what failed."""
    try:
        return run(*args)
    except Exception as exc:
        try:
            robot.automatic_error_recovery()
        except Exception:
            pass
        return {"error": f"{type(exc).__name__}: {exc}"}


def main():
    global INITIAL_Q
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ip", default="127.0.0.1")
    args = parser.parse_args()

    robot = franka.Robot(args.ip, franka.RealtimeConfig.kIgnore)
    state = robot.read_once()
    INITIAL_Q = list(state.q)
    robot.set_collision_behavior([20.0] * 7, [40.0] * 7, [10.0] * 6, [20.0] * 6)
    robot.set_joint_impedance([3000.0, 3000.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0])
    robot.set_cartesian_impedance([3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0])
    identity = [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0]
    robot.set_EE(identity)
    robot.set_K(identity)
    robot.set_load(0.0, [0.0, 0.0, 0.0], [0.0] * 9)
    model = robot.load_model()
    s = robot.read_once()
    gravity = model.gravity(s)
    gravity_error = max(abs(g - (tj - tjd)) for g, tj, tjd in zip(gravity, s.tau_J, s.tau_J_d))

    modes = {}
    for generator in ("joint_position", "joint_velocity", "cartesian_pose", "cartesian_velocity"):
        for name, controller in (("joint_impedance", franka.ControllerMode.JointImpedance),
                                 ("cartesian_impedance", franka.ControllerMode.CartesianImpedance)):
            modes[f"{generator}/{name}"] = guarded(robot, run_generator, robot, model, generator,
                                                    controller)
    modes["torque"] = guarded(robot, run_torque, robot, model)
    robot.stop()  # no motion runs: answered Success
    jump = run_jump(robot)
    robot.automatic_error_recovery()
    recovered = str(robot.read_once().robot_mode)
    asynchronous = run_async(robot)
    payload = run_payload(robot, model)

    print(json.dumps({
        "initial_q": INITIAL_Q,
        "model": {"gravity_error": gravity_error},
        "modes": modes,
        "jump": jump,
        "recovered_mode": recovered,
        "async": asynchronous,
        "payload": payload,
    }))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as exc:  # libfranka exceptions: report them as data
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
        sys.exit(1)
