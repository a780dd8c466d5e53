#![allow(clippy::needless_range_loop)]

//! Why the plant carries the joints' drives: pylibfranka's `joint_impedance_example.py` (joint
//! stiffness 50 N m/rad, damping 2 sqrt(50) N m s/rad on every joint, torques sent unfiltered)
//! holds the arm on the emulated Panda with its drives, as on the real robot; on the bare
//! rigid-body model joint 7 (link inertia 0.0067 kg m^2) oscillates at two cycles per period and
//! the robot aborts with `controller_torque_discontinuity`.

use coop_agents::models::panda::PandaModel;
use coop_hal::franka::emulator::robot::EmulatedRobot;
use coop_hal::franka::emulator::{panda_model, JointDrives, READY_POSE};
use coop_hal::franka::limits::PANDA_LIMITS;
use coop_hal::franka::wire::tcp::{MoveRequest, Request};
use coop_hal::franka::{ProtocolVersion, RobotCommand};

/// Run the example's controller for `cycles`; the reflexes raised.
fn example_gains(drives: JointDrives, cycles: usize) -> (Vec<String>, f64) {
    let v = ProtocolVersion::V10;
    let mut r: EmulatedRobot<PandaModel> =
        EmulatedRobot::with_drives(panda_model().unwrap(), drives, READY_POSE, v, PANDA_LIMITS);
    let mut out = Vec::new();
    r.handle_request(1, &Request::Move(MoveRequest::torque_control(v)), &mut out);
    r.cycle(&mut out);
    let k: f64 = 50.0;
    let d = 2.0 * k.sqrt();
    // As the example: a minimum-jerk trajectory from where the arm is, here 0.3 rad on every
    // joint in 1 s.
    let mut worst = f64::NAN;
    for n in 0..cycles {
        let x = (n as f64 * 1e-3).min(1.0);
        let shape = 10.0 * x.powi(3) - 15.0 * x.powi(4) + 6.0 * x.powi(5);
        let goal: [f64; 7] = std::array::from_fn(|j| READY_POSE[j] + 0.3 * shape);
        let s = *r.state();
        let mut c = RobotCommand {
            message_id: s.message_id,
            ..Default::default()
        };
        for j in 0..7 {
            c.control.tau_J_d[j] = -k * (s.q[j] - goal[j]) - d * s.dq[j];
        }
        // The error at the end, 2 s after the trajectory stopped.
        worst = (s.q[6] - goal[6]).abs();
        r.on_command(c);
        r.cycle(&mut out);
        if !r.reflexes.is_empty() {
            break;
        }
    }
    (r.reflexes.clone(), worst)
}

#[test]
fn the_examples_joint_impedance_gains_need_the_drives() {
    let (rigid, _) = example_gains(JointDrives::RIGID, 500);
    assert_eq!(rigid, vec!["controller_torque_discontinuity"]);
    let (panda, worst) = example_gains(JointDrives::PANDA, 3000);
    assert!(panda.is_empty(), "{panda:?}");
    // Settled near the goal (the soft gains leave the friction's offset).
    assert!(worst < 0.01, "joint 7 off its goal by {worst} rad");
    println!("joint 7 within {worst:.4} rad of its goal after the trajectory");
}
