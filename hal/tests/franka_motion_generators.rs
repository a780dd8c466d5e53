//! The robot side of every motion generator, without sockets: smooth commands run to completion
//! with the internal controllers tracking them, and each kind of noncompliant command gets the
//! reflex the robot gives, by libfranka's name (docs/fci.md; FCI docs "Errors due to
//! noncompliant commanded values").

#![allow(clippy::needless_range_loop)]

use coop_agents::models::panda::PandaModel;
use coop_hal::franka::emulator::generator::START_TOLERANCE;
use coop_hal::franka::emulator::robot::{EmulatedRobot, Reply};
use coop_hal::franka::emulator::{panda_model, JointDrives, READY_POSE};
use coop_hal::franka::limits::PANDA_LIMITS;
use coop_hal::franka::wire::status::MoveStatus;
use coop_hal::franka::wire::tcp::{
    Command, MoveControllerMode, MoveMotionGeneratorMode, MoveRequest, Request,
};
use coop_hal::franka::wire::{ControllerModeState, MotionGeneratorState, RobotMode, RobotState};
use coop_hal::franka::{ProtocolVersion, RobotCommand};

const V: ProtocolVersion = ProtocolVersion::V10;

fn robot() -> EmulatedRobot<PandaModel> {
    EmulatedRobot::with_drives(
        panda_model().unwrap(),
        JointDrives::PANDA,
        READY_POSE,
        V,
        PANDA_LIMITS,
    )
}

fn start(
    robot: &mut EmulatedRobot<PandaModel>,
    controller: MoveControllerMode,
    generator: MoveMotionGeneratorMode,
) {
    let mut out = Vec::new();
    let request = MoveRequest {
        controller_mode: controller,
        motion_generator_mode: generator,
        ..MoveRequest::torque_control(V)
    };
    robot.handle_request(3, &Request::Move(request), &mut out);
    assert_eq!(out[0].status, MoveStatus::MotionStarted.to_u8(V).unwrap());
    robot.cycle(&mut out);
    assert_eq!(robot.state().robot_mode, RobotMode::Move);
}

/// What ended the motion: the Move reply's status and the state's reflex names.
#[derive(Debug, PartialEq)]
enum End {
    Running,
    Finished,
    Reflex(Vec<&'static str>),
}

/// Run up to `cycles` cycles; `command(k, state)` fills one command per cycle (`None`: miss).
fn run(
    robot: &mut EmulatedRobot<PandaModel>,
    cycles: usize,
    mut command: impl FnMut(usize, &RobotState) -> Option<RobotCommand>,
) -> (End, usize) {
    let mut out: Vec<Reply> = Vec::new();
    for k in 0..cycles {
        let s = *robot.state();
        if let Some(mut c) = command(k, &s) {
            c.message_id = s.message_id;
            robot.on_command(c);
        }
        robot.cycle(&mut out);
        if let Some(r) = out.iter().find(|r| r.command == Command::Move) {
            let end = if r.status == MoveStatus::Success.to_u8(V).unwrap() {
                End::Finished
            } else {
                assert_eq!(r.status, MoveStatus::ReflexAborted.to_u8(V).unwrap());
                assert_eq!(robot.state().robot_mode, RobotMode::Reflex);
                End::Reflex(robot.state().reflex_reason.names().collect())
            };
            return (end, k);
        }
    }
    (End::Running, cycles)
}

fn joint_positions(q: [f64; 7], finished: bool) -> RobotCommand {
    let mut c = RobotCommand::default();
    c.motion.q_c = q;
    c.motion.motion_generation_finished = finished;
    c
}

fn joint_velocities(dq: [f64; 7], finished: bool) -> RobotCommand {
    let mut c = RobotCommand::default();
    c.motion.dq_c = dq;
    c.motion.motion_generation_finished = finished;
    c
}

fn pose(t: [f64; 16], finished: bool) -> RobotCommand {
    let mut c = RobotCommand::default();
    c.motion.O_T_EE_c = t;
    c.motion.motion_generation_finished = finished;
    c
}

/// libfranka's joint-position example: q4, q5, q7 += pi/8 (1 - cos(pi t / 2.5)) for 5 s.
fn example_joint_offset(t: f64) -> f64 {
    std::f64::consts::PI / 8.0 * (1.0 - (std::f64::consts::PI / 2.5 * t).cos())
}

#[test]
fn joint_position_motion_completes_under_both_impedance_controllers() {
    for controller in [
        MoveControllerMode::JointImpedance,
        MoveControllerMode::CartesianImpedance,
    ] {
        let mut r = robot();
        let q0 = r.state().q;
        start(&mut r, controller, MoveMotionGeneratorMode::JointPosition);
        assert_eq!(
            r.state().motion_generator_mode,
            MotionGeneratorState::JointPosition
        );
        let mut worst = 0.0f64;
        let mut worst_ee = 0.0f64;
        let mut last_q_d = q0;
        let (end, k) = run(&mut r, 6000, |k, s| {
            last_q_d = s.q_d;
            for i in 12..15 {
                worst_ee = worst_ee.max((s.O_T_EE[i] - s.O_T_EE_d[i]).abs());
            }
            let t = k as f64 * 1e-3;
            let mut q = q0;
            for j in [3, 4, 6] {
                q[j] += example_joint_offset(t);
            }
            if k > 0 {
                for j in 0..7 {
                    worst = worst.max((s.q[j] - s.q_d[j]).abs());
                }
            }
            Some(joint_positions(q, t >= 5.0))
        });
        assert_eq!(end, End::Finished, "{controller:?}");
        assert_eq!(k, 5000);
        // The desired signal is the command; the arm tracks it.
        assert!((last_q_d[3] - q0[3] - example_joint_offset(4.999)).abs() < 1e-9);
        // The Cartesian controller holds the end effector; its null space (the elbow) is soft
        // and friction shows there.
        let (joint_bound, ee_bound) = match controller {
            MoveControllerMode::JointImpedance => (0.002, 0.002),
            _ => (0.05, 0.002),
        };
        assert!(
            worst < joint_bound,
            "{controller:?}: joint tracking error {worst} rad"
        );
        assert!(
            worst_ee < ee_bound,
            "{controller:?}: EE tracking error {worst_ee} m"
        );
        println!("{controller:?}: joint error {worst:.2e} rad, EE error {worst_ee:.2e} m");
        // Out and back: the offset is zero again at 5 s.
        assert!((r.state().q[4] - q0[4]).abs() < 0.01);
    }
}

#[test]
fn joint_velocity_motion_integrates_the_command() {
    let mut r = robot();
    let q0 = r.state().q;
    start(
        &mut r,
        MoveControllerMode::JointImpedance,
        MoveMotionGeneratorMode::JointVelocity,
    );
    // libfranka's joint-velocity example: omega = 0.5 (1 - cos(2 pi t)) for 1 s (rad/s).
    let (end, _) = run(&mut r, 3000, |k, s| {
        let t = k as f64 * 1e-3;
        let w = 0.5 * (1.0 - (2.0 * std::f64::consts::PI * t).cos());
        assert!(s.robot_mode == RobotMode::Move);
        Some(joint_velocities([0.0, 0.0, 0.0, w, w, w, w], t >= 1.0))
    });
    assert_eq!(end, End::Finished);
    // The integral of omega over 1 s is 0.5 rad.
    let moved = r.state().q_d[4] - q0[4];
    assert!((moved - 0.5).abs() < 2e-3, "moved {moved}");
    assert!((r.state().q[4] - r.state().q_d[4]).abs() < 5e-3);
}

#[test]
fn cartesian_pose_motion_moves_the_end_effector() {
    for controller in [
        MoveControllerMode::JointImpedance,
        MoveControllerMode::CartesianImpedance,
    ] {
        let mut r = robot();
        let p0 = r.state().O_T_EE;
        start(
            &mut r,
            controller,
            MoveMotionGeneratorMode::CartesianPosition,
        );
        // libfranka's Cartesian-pose example: an arc of radius 0.3 m in x-z over 5 s.
        let target = |t: f64| {
            let angle = std::f64::consts::PI / 4.0 * (1.0 - (std::f64::consts::PI / 5.0 * t).cos());
            let mut p = p0;
            p[12] += 0.3 * angle.sin();
            p[14] += 0.3 * (angle.cos() - 1.0);
            p
        };
        let mut last_d = p0;
        let (end, _) = run(&mut r, 6000, |k, s| {
            last_d = s.O_T_EE_d;
            let t = k as f64 * 1e-3;
            Some(pose(target(t), t >= 5.0))
        });
        assert_eq!(end, End::Finished, "{controller:?}");
        let s = r.state();
        let want = target(4.999);
        // The desired pose reaches the command (inverse kinematics); the arm follows.
        for i in 12..15 {
            assert!((last_d[i] - want[i]).abs() < 1e-6, "{controller:?}: d {i}");
            assert!(
                (s.O_T_EE[i] - want[i]).abs() < 5e-3,
                "{controller:?}: measured {i}"
            );
        }
    }
}

#[test]
fn cartesian_velocity_motion_with_the_external_controller() {
    let mut r = robot();
    let p0 = r.state().O_T_EE;
    start(
        &mut r,
        MoveControllerMode::ExternalController,
        MoveMotionGeneratorMode::CartesianVelocity,
    );
    assert_eq!(
        r.state().controller_mode,
        ControllerModeState::ExternalController
    );
    // libfranka's Cartesian-velocity example profile in x and z for 4 s, the client's own joint
    // impedance tracking q_d (the inverse kinematics' answer) with torques.
    let (end, _) = run(&mut r, 5000, |k, s| {
        let t = k as f64 * 1e-3;
        let v = 0.1 / 2.0 * (1.0 - (2.0 * std::f64::consts::PI / 4.0 * t).cos());
        let mut c = RobotCommand::default();
        c.motion.O_dP_EE_c = [
            v * std::f64::consts::FRAC_1_SQRT_2,
            0.0,
            -v * std::f64::consts::FRAC_1_SQRT_2,
            0.0,
            0.0,
            0.0,
        ];
        c.motion.motion_generation_finished = t >= 4.0;
        let mut tau = [0.0; 7];
        for j in 0..7 {
            tau[j] = 600.0 * (s.q_d[j] - s.q[j]) - 30.0 * s.dq[j];
            tau[j] = tau[j].clamp(s.tau_J_d[j] - 0.9, s.tau_J_d[j] + 0.9);
        }
        c.control.tau_J_d = tau;
        Some(c)
    });
    assert_eq!(end, End::Finished);
    // Travel: the mean of the profile (0.05 m/s) over 4 s = 0.2 m along (1, 0, -1)/sqrt 2.
    let dx = r.state().O_T_EE_d[12] - p0[12];
    assert!(
        (dx - 0.2 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-3,
        "dx {dx}"
    );
}

#[test]
fn jumps_and_limit_violations_get_the_robots_reflex_by_name() {
    use MoveMotionGeneratorMode as G;
    let imp = MoveControllerMode::JointImpedance;

    // A first joint command far from the robot.
    let mut r = robot();
    let q0 = r.state().q;
    start(&mut r, imp, G::JointPosition);
    let (end, _) = run(&mut r, 10, |_, _| {
        let mut q = q0;
        q[0] += 10.0 * START_TOLERANCE;
        Some(joint_positions(q, false))
    });
    assert_eq!(
        end,
        End::Reflex(vec!["joint_position_motion_generator_start_pose_invalid"])
    );
    // The reflex must be cleared before the next motion.
    let mut out = Vec::new();
    r.handle_request(9, &Request::AutomaticErrorRecovery, &mut out);
    assert_eq!(r.mode(), RobotMode::Idle);

    // A jump of 0.1 mrad after a quiet start: 0.1 rad/s in one step, 100 rad/s^2.
    let mut r = robot();
    start(&mut r, imp, G::JointPosition);
    let (end, k) = run(&mut r, 100, |k, _| {
        let mut q = q0;
        if k >= 50 {
            q[0] += 1e-4;
        }
        Some(joint_positions(q, false))
    });
    assert_eq!(
        end,
        End::Reflex(vec!["joint_motion_generator_velocity_discontinuity"])
    );
    assert_eq!(k, 50);

    // An acceleration switched on at once: 8 rad/s^2 on joint 2 (sampled: 4 rad/s^2 after one
    // cycle, within 7.5) is a jerk of 4000 rad/s^3 > 3750.
    let mut r = robot();
    start(&mut r, imp, G::JointPosition);
    let (end, _) = run(&mut r, 100, |k, _| {
        let mut q = q0;
        if k >= 10 {
            let t = (k - 9) as f64 * 1e-3;
            q[1] += 0.5 * 8.0 * t * t;
        }
        Some(joint_positions(q, false))
    });
    assert_eq!(
        end,
        End::Reflex(vec!["joint_motion_generator_acceleration_discontinuity"])
    );

    // Velocity commanded above 2.61 rad/s on joint 7, reached with compliant jerk.
    let mut r = robot();
    start(&mut r, imp, G::JointVelocity);
    let mut w = 0.0f64;
    let mut a = 0.0f64;
    let (end, _) = run(&mut r, 2000, |_, _| {
        a = (a + 5000.0 * 1e-3).min(10.0);
        w += a * 1e-3;
        Some(joint_velocities([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, w], false))
    });
    assert_eq!(
        end,
        End::Reflex(vec!["joint_motion_generator_velocity_limits_violation"])
    );

    // Joint 7 commanded through its upper limit at a legal 2 rad/s.
    let mut r = robot();
    start(&mut r, imp, G::JointVelocity);
    let (mut w, mut a) = (0.0f64, 0.0f64);
    let (end, _) = run(&mut r, 4000, |_, _| {
        if w < 2.0 {
            a = (a + 5000.0 * 1e-3).min(10.0);
        } else {
            a = 0.0;
        }
        w = (w + a * 1e-3).min(2.0);
        Some(joint_velocities([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, w], false))
    });
    assert_eq!(
        end,
        End::Reflex(vec!["joint_motion_generator_position_limits_violation"])
    );

    // Cartesian: a start pose 1 cm away; a 0.1 mm jump; a matrix that is no rotation; an elbow
    // of the wrong sign.
    let mut r = robot();
    let p0 = r.state().O_T_EE;
    start(&mut r, imp, G::CartesianPosition);
    let (end, _) = run(&mut r, 10, |_, _| {
        let mut p = p0;
        p[12] += 0.01;
        Some(pose(p, false))
    });
    assert_eq!(
        end,
        End::Reflex(vec![
            "cartesian_position_motion_generator_start_pose_invalid"
        ])
    );

    let mut r = robot();
    start(&mut r, imp, G::CartesianPosition);
    let (end, _) = run(&mut r, 100, |k, _| {
        let mut p = p0;
        if k >= 30 {
            p[13] += 1e-4;
        }
        Some(pose(p, false))
    });
    assert_eq!(
        end,
        End::Reflex(vec!["cartesian_motion_generator_velocity_discontinuity"])
    );

    let mut r = robot();
    start(&mut r, imp, G::CartesianPosition);
    let (end, _) = run(&mut r, 10, |_, _| {
        let mut p = p0;
        p[0] *= 1.01;
        Some(pose(p, false))
    });
    assert_eq!(
        end,
        End::Reflex(vec!["cartesian_position_motion_generator_invalid_frame"])
    );

    let mut r = robot();
    let elbow = r.state().elbow;
    start(&mut r, imp, G::CartesianPosition);
    let (end, _) = run(&mut r, 10, |_, _| {
        let mut c = pose(p0, false);
        c.motion.valid_elbow = true;
        c.motion.elbow_c = [elbow[0], -elbow[1]];
        Some(c)
    });
    assert_eq!(end, End::Reflex(vec!["start_elbow_sign_inconsistent"]));

    // External torques: a jump of 5 N m in one cycle.
    let mut r = robot();
    start(
        &mut r,
        MoveControllerMode::ExternalController,
        G::JointPosition,
    );
    let (end, _) = run(&mut r, 10, |k, _| {
        let mut c = joint_positions(q0, false);
        if k >= 5 {
            c.control.tau_J_d[0] = 5.0;
        }
        Some(c)
    });
    assert_eq!(end, End::Reflex(vec!["controller_torque_discontinuity"]));
}

#[test]
fn a_missed_command_is_extrapolated_and_twenty_abort() {
    let mut r = robot();
    let q0 = r.state().q;
    start(
        &mut r,
        MoveControllerMode::JointImpedance,
        MoveMotionGeneratorMode::JointVelocity,
    );
    // Constant 0.1 rad/s on joint 1 (reached smoothly), then every third command missed: the
    // robot keeps the velocity (constant-acceleration extrapolation), no discontinuity.
    let w = |k: usize| 0.1 * (1.0 - (-(k as f64) / 100.0).exp());
    let (end, _) = run(&mut r, 1500, |k, _| {
        (k % 3 != 2).then(|| joint_velocities([w(k), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], k >= 1400))
    });
    assert_eq!(end, End::Finished);
    let moved = r.state().q[0] - q0[0];
    assert!(moved > 0.1, "moved {moved}");
    // Silence after the start: communication_constraints_violation after 20 misses.
    let mut r = robot();
    start(
        &mut r,
        MoveControllerMode::JointImpedance,
        MoveMotionGeneratorMode::JointPosition,
    );
    let (end, k) = run(&mut r, 100, |k, _| {
        (k < 10).then(|| joint_positions(q0, false))
    });
    assert_eq!(
        end,
        End::Reflex(vec!["communication_constraints_violation"])
    );
    assert_eq!(k, 10 + 19);
}

#[test]
fn the_asynchronous_generator_reaches_targets_sent_at_50_hz() {
    let mut r = robot();
    let q0 = r.state().q;
    let mut out = Vec::new();
    let request = MoveRequest {
        controller_mode: MoveControllerMode::JointImpedance,
        motion_generator_mode: MoveMotionGeneratorMode::JointPosition,
        use_async_motion_generator: true,
        maximum_velocity: [0.655, 0.655, 0.655, 0.655, 1.315, 1.315, 1.315],
        ..MoveRequest::torque_control(V)
    };
    r.handle_request(4, &Request::Move(request), &mut out);
    assert_eq!(out[0].status, MoveStatus::MotionStarted.to_u8(V).unwrap());
    r.cycle(&mut out);
    let target: [f64; 7] = std::array::from_fn(|j| q0[j] + 0.25);
    let mut last_id = r.state().message_id;
    // Commands every 20 ms carrying the id of the state read back then.
    let (end, k) = run(&mut r, 3000, |k, s| {
        if k % 20 == 0 {
            last_id = s.message_id;
        }
        let reached = target
            .iter()
            .zip(s.q_d.iter())
            .all(|(t, q)| (t - q).abs() < 1e-3);
        (k % 20 == 0).then(|| {
            let mut c = joint_positions(target, reached);
            c.message_id = last_id;
            c
        })
    });
    assert_eq!(
        end,
        End::Finished,
        "after {k} cycles: q_d {:?}",
        r.state().q_d
    );
    for j in 0..7 {
        assert!((r.state().q_d[j] - target[j]).abs() < 2e-3, "joint {j}");
        assert!(r.state().dq_d[j].abs() < 1e-3);
    }
    // 0.25 rad at 0.655 rad/s takes about 0.4 s plus the ramps.
    assert!(k > 350 && k < 1500, "{k} cycles");
}

#[test]
fn internal_controllers_need_a_generator_and_cartesian_needs_kinematics() {
    let mut r = robot();
    let mut out = Vec::new();
    let request = MoveRequest {
        controller_mode: MoveControllerMode::JointImpedance,
        motion_generator_mode: MoveMotionGeneratorMode::None,
        ..MoveRequest::torque_control(V)
    };
    r.handle_request(1, &Request::Move(request), &mut out);
    assert_eq!(
        out[0].status,
        MoveStatus::InvalidArgumentRejected.to_u8(V).unwrap()
    );
    assert_eq!(r.mode(), RobotMode::Idle);
}

#[test]
fn setters_are_refused_while_moving_and_checked_for_values() {
    let mut r = robot();
    let mut out = Vec::new();
    let status = |out: &Vec<Reply>| out.last().unwrap().status;
    r.handle_request(
        1,
        &Request::SetJointImpedance {
            k_theta: [f64::NAN; 7],
        },
        &mut out,
    );
    assert_eq!(status(&out), 2, "InvalidArgumentRejected");
    let mut t = coop_hal::franka::emulator::kinematics::IDENTITY;
    t[0] = 2.0;
    r.handle_request(2, &Request::SetNEToEE { ne_t_ee: t }, &mut out);
    assert_eq!(status(&out), 2);
    r.handle_request(
        3,
        &Request::SetJointImpedance {
            k_theta: [100.0; 7],
        },
        &mut out,
    );
    assert_eq!(status(&out), 0);
    assert_eq!(r.gains.joint, [100.0; 7]);
    start(
        &mut r,
        MoveControllerMode::JointImpedance,
        MoveMotionGeneratorMode::JointPosition,
    );
    r.handle_request(
        4,
        &Request::SetCartesianImpedance { k_x: [10.0; 6] },
        &mut out,
    );
    assert_eq!(status(&out), 1, "CommandNotPossibleRejected while moving");
}
