//! coop's FCI client drives every control mode of the emulated Panda over real sockets: each
//! motion generator (joint position / velocity, Cartesian pose / velocity) with the robot's joint
//! and Cartesian impedance controllers and with the client's own torques, torque-only control,
//! and a jump gets the robot's reflex by name.

#![allow(clippy::needless_range_loop)]

mod franka_support;

use std::f64::consts::PI;
use std::time::Duration;

use coop_hal::franka::emulator::{panda_arm, spawn, EmulatorConfig, EmulatorHandle};
use coop_hal::franka::{
    ControllerChoice, FrankaError, GeneratorMode, MotionStep, MotionTarget, ProtocolVersion, Robot,
    RobotState,
};
use franka_support::{options, MIN_SUCCESS_RATE};

const SECONDS: f64 = 1.0;

fn emulator() -> EmulatorHandle {
    spawn(EmulatorConfig::panda(0), panda_arm().unwrap()).unwrap()
}

/// Smooth profile 0 -> 1 -> 0 over the motion, `((1 - cos)/2)^2`: zero slope, curvature and
/// third derivative at both ends. The robot starts a motion's derivatives from rest, so a profile
/// starting with an acceleration (plain `(1 - cos)/2`) turns one late first command into a jerk
/// above the 7500 rad/s^3 limit, on the real robot as on the emulator.
fn bump(t: f64) -> f64 {
    let half = 0.5 * (1.0 - (2.0 * PI * t / SECONDS).cos());
    half * half
}

/// The client's joint impedance for the external controller (libfranka's example gains).
fn external_torque(s: &RobotState) -> [f64; 7] {
    const K: [f64; 7] = [600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0];
    const D: [f64; 7] = [50.0, 50.0, 50.0, 50.0, 30.0, 25.0, 15.0];
    std::array::from_fn(|j| K[j] * (s.q_d[j] - s.q[j]) - D[j] * s.dq[j])
}

fn drive(
    robot: &mut Robot,
    generator: GeneratorMode,
    controller: ControllerChoice,
) -> Result<(coop_hal::franka::ControlSummary, RobotState, RobotState), FrankaError> {
    let mut t = 0.0;
    let mut first: Option<RobotState> = None;
    let mut last = None;
    let summary = robot.control_motion(generator, controller, |s, period| {
        t += period.as_secs_f64();
        let s0 = *first.get_or_insert(*s);
        last = Some(*s);
        let target = match generator {
            GeneratorMode::JointPosition => {
                let mut q = s0.q_d;
                for j in [3, 4, 6] {
                    q[j] += 0.2 * bump(t);
                }
                MotionTarget::JointPositions(q)
            }
            GeneratorMode::JointVelocity => {
                let w = 0.3 * bump(t);
                MotionTarget::JointVelocities([0.0, 0.0, 0.0, w, w, w, w])
            }
            GeneratorMode::CartesianPose => {
                let mut p = s0.O_T_EE_c;
                p[12] += 0.05 * bump(t);
                p[14] -= 0.03 * bump(t);
                MotionTarget::CartesianPose {
                    o_t_ee: p,
                    elbow: None,
                }
            }
            GeneratorMode::CartesianVelocity => MotionTarget::CartesianVelocities {
                o_dp_ee: [0.0, 0.0, 0.1 * bump(t), 0.0, 0.0, 0.0],
                elbow: Some(s0.elbow_c),
            },
        };
        MotionStep {
            target,
            tau: (controller == ControllerChoice::External).then(|| external_torque(s)),
            finished: t >= SECONDS,
        }
    })?;
    Ok((summary, first.unwrap(), last.unwrap()))
}

#[test]
fn coop_client_drives_every_generator_with_every_controller() {
    let e = emulator();
    let mut robot = Robot::connect_with(e.local_addr(), ProtocolVersion::V10, options()).unwrap();
    robot
        .set_joint_impedance([3000.0, 3000.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0])
        .unwrap();
    robot
        .set_cartesian_impedance([3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0])
        .unwrap();
    let mut runs = 0;
    for generator in [
        GeneratorMode::JointPosition,
        GeneratorMode::JointVelocity,
        GeneratorMode::CartesianPose,
        GeneratorMode::CartesianVelocity,
    ] {
        for controller in [
            ControllerChoice::JointImpedance,
            ControllerChoice::CartesianImpedance,
            ControllerChoice::External,
        ] {
            let (summary, first, last) = drive(&mut robot, generator, controller)
                .unwrap_or_else(|err| panic!("{generator:?} + {controller:?}: {err}"));
            runs += 1;
            assert!(
                summary.cycles >= 900,
                "{generator:?}/{controller:?}: {summary:?}"
            );
            assert!(!robot.motion_active());
            // The motion happened where the emulator says: the desired signal moved.
            let moved = match generator {
                GeneratorMode::JointPosition => last.q_d[4] - first.q_d[4],
                GeneratorMode::JointVelocity => last.q_d[4] - first.q_d[4],
                GeneratorMode::CartesianPose => last.O_T_EE_d[12] - first.O_T_EE_d[12],
                GeneratorMode::CartesianVelocity => last.O_T_EE_d[14] - first.O_T_EE_d[14],
            };
            // Joint position and Cartesian pose return to their start; the velocity ones
            // integrate the bump's mean 3/8 over 1 s: 0.3 * 3/8 rad and 0.1 * 3/8 m.
            let want = match generator {
                GeneratorMode::JointVelocity => 0.3 * 0.375,
                GeneratorMode::CartesianVelocity => 0.1 * 0.375,
                _ => 0.0,
            };
            assert!(
                (moved - want).abs() < 0.01,
                "{generator:?}/{controller:?}: moved {moved}, expected {want}"
            );
            // The arm followed within a few millimetres.
            let s = robot.read_once().unwrap();
            for i in 12..15 {
                assert!(
                    (s.O_T_EE[i] - last.O_T_EE_d[i]).abs() < 0.01,
                    "{generator:?}/{controller:?}: EE {i} off by {}",
                    s.O_T_EE[i] - last.O_T_EE_d[i]
                );
            }
        }
    }
    assert_eq!(runs, 12);
    // Torque-only control in the same session.
    let q0 = robot.read_once().unwrap().q;
    let mut n = 0;
    robot
        .control_torques(|s, _| {
            n += 1;
            coop_hal::franka::Torques {
                tau_j: std::array::from_fn(|j| 200.0 * (q0[j] - s.q[j]) - 20.0 * s.dq[j]),
                finished: n >= 500,
            }
        })
        .unwrap();
    drop(robot);
    let report = e.stop().unwrap();
    println!("{}", report.summary_json());
    let s = &report.sessions[0];
    assert!(s.reflexes.is_empty(), "{:?}", s.reflexes);
    assert_eq!(s.motions_finished, 13);
    assert!(s.success_rate >= MIN_SUCCESS_RATE, "{}", s.to_json());
}

#[test]
fn coop_client_gets_the_reflex_of_a_jump_by_name() {
    let e = emulator();
    let mut robot = Robot::connect_with(e.local_addr(), ProtocolVersion::V10, options()).unwrap();
    let mut k = 0;
    let mut q_hold = None;
    let err = robot
        .control_motion(
            GeneratorMode::JointPosition,
            ControllerChoice::JointImpedance,
            |s, _| {
                k += 1;
                let mut q = *q_hold.get_or_insert(s.q_d);
                // The jump persists from command 100 on: a single jumped command that arrives
                // late is extrapolated over by the robot and would never reach it.
                if k >= 100 {
                    q[2] += 1e-3;
                }
                MotionStep {
                    target: MotionTarget::JointPositions(q),
                    tau: None,
                    finished: k > 300,
                }
            },
        )
        .expect_err("a 1 mrad jump (1 rad/s in one cycle) is a velocity discontinuity");
    match &err {
        FrankaError::Reflex { reasons, .. } => assert_eq!(
            reasons, "[\"joint_motion_generator_velocity_discontinuity\"]",
            "{err}"
        ),
        other => panic!("{other}"),
    }
    // Recovered, the robot moves again.
    robot.automatic_error_recovery().unwrap();
    let state = robot.read_once().unwrap();
    assert!(!state.errors.any());
    let summary = robot
        .control_motion(
            GeneratorMode::JointVelocity,
            ControllerChoice::JointImpedance,
            |_, _| {
                k += 1;
                MotionStep {
                    target: MotionTarget::JointVelocities([0.0; 7]),
                    tau: None,
                    finished: k > 500,
                }
            },
        )
        .unwrap();
    assert!(summary.cycles > 100);
    // A target that does not fit the generator never reaches the wire.
    assert!(matches!(
        robot.control_motion(
            GeneratorMode::JointVelocity,
            ControllerChoice::JointImpedance,
            |_, _| MotionStep {
                target: MotionTarget::JointPositions([0.0; 7]),
                tau: None,
                finished: false,
            },
        ),
        Err(FrankaError::Motion(_))
    ));
    drop(robot);
    std::thread::sleep(Duration::from_millis(10));
    let report = e.stop().unwrap();
    assert_eq!(
        report.sessions[0].reflexes,
        vec!["joint_motion_generator_velocity_discontinuity"]
    );
}
