//! The optional contact model: a plane the end effector presses on, a spring pulling it; the
//! robot's external-torque and wrench estimates, contact and collision flags, and the collision
//! reflexes by name.

#![allow(clippy::needless_range_loop)]

use coop_agents::models::panda::PandaModel;
use coop_hal::franka::emulator::contact::{ContactModel, ContactParseError};
use coop_hal::franka::emulator::robot::{EmulatedRobot, Reply};
use coop_hal::franka::emulator::{panda_arm, EndEffector, JointDrives, READY_POSE};
use coop_hal::franka::limits::PANDA_LIMITS;
use coop_hal::franka::wire::status::MoveStatus;
use coop_hal::franka::wire::tcp::{
    CollisionBehavior, Command, MoveControllerMode, MoveMotionGeneratorMode, MoveRequest, Request,
};
use coop_hal::franka::wire::RobotState;
use coop_hal::franka::{ProtocolVersion, RobotCommand};

const V: ProtocolVersion = ProtocolVersion::V10;

fn robot(contact: Option<ContactModel>) -> EmulatedRobot<PandaModel> {
    EmulatedRobot::with_drives(
        panda_arm().unwrap(),
        JointDrives::PANDA,
        READY_POSE,
        V,
        PANDA_LIMITS,
    )
    .with_end_effector(EndEffector::franka_hand())
    .with_contact(contact)
}

fn thresholds(torque: f64, force: f64) -> CollisionBehavior {
    CollisionBehavior {
        lower_torque_thresholds_acceleration: [torque / 2.0; 7],
        upper_torque_thresholds_acceleration: [torque; 7],
        lower_torque_thresholds_nominal: [torque / 2.0; 7],
        upper_torque_thresholds_nominal: [torque; 7],
        lower_force_thresholds_acceleration: [force / 2.0; 6],
        upper_force_thresholds_acceleration: [force; 6],
        lower_force_thresholds_nominal: [force / 2.0; 6],
        upper_force_thresholds_nominal: [force; 6],
    }
}

/// Move the end effector `dz` down in 2 s (Cartesian pose, Cartesian impedance), then hold it
/// for 1 s. Returns the final state and the Move's end (`None`: still running).
fn press(r: &mut EmulatedRobot<PandaModel>, dz: f64) -> (RobotState, Option<u8>) {
    let mut out: Vec<Reply> = Vec::new();
    r.handle_request(
        1,
        &Request::Move(MoveRequest {
            controller_mode: MoveControllerMode::CartesianImpedance,
            motion_generator_mode: MoveMotionGeneratorMode::CartesianPosition,
            ..MoveRequest::torque_control(V)
        }),
        &mut out,
    );
    assert_eq!(out[0].status, MoveStatus::MotionStarted.to_u8(V).unwrap());
    out.clear();
    r.cycle(&mut out);
    let p0 = r.state().O_T_EE;
    for k in 0..3000 {
        let t = (k as f64 * 1e-3 / 2.0).min(1.0);
        let shape = 10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5);
        let mut c = RobotCommand {
            message_id: r.state().message_id,
            ..Default::default()
        };
        c.motion.O_T_EE_c = p0;
        c.motion.O_T_EE_c[14] -= dz * shape;
        r.on_command(c);
        r.cycle(&mut out);
        if let Some(m) = out.iter().find(|o| o.command == Command::Move) {
            return (*r.state(), Some(m.status));
        }
    }
    (*r.state(), None)
}

#[test]
fn pressing_on_a_plane_is_estimated_as_the_robot_reports_it() {
    let z0 = robot(None).state().O_T_EE[14];
    let plane = ContactModel::Plane {
        z: z0 - 0.02,
        stiffness: 5000.0,
        damping: 100.0,
    };
    let mut r = robot(Some(plane));
    let mut out = Vec::new();
    r.handle_request(
        9,
        &Request::SetCollisionBehavior(thresholds(100.0, 100.0)),
        &mut out,
    );
    let (s, end) = press(&mut r, 0.05);
    assert_eq!(end, None, "no reflex with high thresholds");
    // Cartesian stiffness 3000 N/m, 3 cm short of its target; plane 5000 N/m:
    // 3000 (0.03 - d) = 5000 d, d = 1.1 cm, about 56 N.
    let depth = z0 - 0.02 - s.O_T_EE[14];
    assert!((depth - 0.01125).abs() < 1.5e-3, "depth {depth}");
    let f = 5000.0 * depth;
    // The robot reports the force it exerts: pressing down reads negative z.
    assert!(
        (s.O_F_ext_hat_K[2] + f).abs() < 0.05 * f,
        "O_F_ext_hat_K {:?}, plane force {f}",
        s.O_F_ext_hat_K
    );
    assert!(s.O_F_ext_hat_K[0].abs() < 1.0 && s.O_F_ext_hat_K[1].abs() < 1.0);
    // K is the EE frame here, pointing down: its z reads +f.
    assert!(
        (s.K_F_ext_hat_K[2] - f).abs() < 0.05 * f,
        "{:?}",
        s.K_F_ext_hat_K
    );
    assert_eq!(
        s.cartesian_contact[2], 1.0,
        "above the lower threshold of 50 N"
    );
    assert_eq!(s.cartesian_collision, [0.0; 6]);
    // tau_ext_hat_filtered = J^T O_F_ext_hat_K: the torque the arm exerts.
    assert!(s.tau_ext_hat_filtered.iter().any(|t| t.abs() > 5.0));
    // The measured torques carry it: at rest the estimate is what the model does not explain,
    // tau_J - g (the controller's torque holds the arm against the plane).
    let g = coop_agents::MechanicalModel::potential_gradient(
        &r.plant.model,
        &coop_agents::Vector::<7>::from(s.q),
    );
    for j in 0..7 {
        let sensed = s.tau_J[j] - g[j];
        assert!(
            (sensed - s.tau_ext_hat_filtered[j]).abs() < 0.5,
            "joint {j}: sensed {sensed}, estimate {}",
            s.tau_ext_hat_filtered[j]
        );
    }
}

#[test]
fn a_collision_above_the_upper_threshold_is_a_reflex_by_name() {
    let z0 = robot(None).state().O_T_EE[14];
    let plane = ContactModel::Plane {
        z: z0 - 0.02,
        stiffness: 5000.0,
        damping: 100.0,
    };
    // Forces over 20 N: cartesian_reflex (joint thresholds high).
    let mut r = robot(Some(plane));
    let mut out = Vec::new();
    let mut c = thresholds(1000.0, 20.0);
    c.lower_force_thresholds_nominal = [5.0; 6];
    c.lower_force_thresholds_acceleration = [5.0; 6];
    r.handle_request(9, &Request::SetCollisionBehavior(c), &mut out);
    let (s, end) = press(&mut r, 0.05);
    assert_eq!(end, Some(MoveStatus::ReflexAborted.to_u8(V).unwrap()));
    assert_eq!(
        s.reflex_reason.names().collect::<Vec<_>>(),
        vec!["cartesian_reflex"]
    );
    assert_eq!(s.cartesian_collision[2], 1.0);
    // Latched until the recovery.
    r.cycle(&mut out);
    assert_eq!(r.state().cartesian_collision[2], 1.0);
    r.handle_request(10, &Request::AutomaticErrorRecovery, &mut out);
    r.cycle(&mut out);
    assert_eq!(r.state().cartesian_collision, [0.0; 6]);

    // Joint torques over 5 N m: joint_reflex.
    let mut r = robot(Some(plane));
    r.handle_request(
        9,
        &Request::SetCollisionBehavior(thresholds(5.0, 1000.0)),
        &mut out,
    );
    let (s, end) = press(&mut r, 0.05);
    assert_eq!(end, Some(MoveStatus::ReflexAborted.to_u8(V).unwrap()));
    assert_eq!(
        s.reflex_reason.names().collect::<Vec<_>>(),
        vec!["joint_reflex"]
    );
    assert!(s.joint_collision.contains(&1.0));
}

#[test]
fn a_spring_pulls_a_floating_arm_towards_its_point() {
    let p0 = robot(None).state().O_T_EE;
    let target = [p0[12] + 0.05, p0[13], p0[14]];
    let spring = ContactModel::Spring {
        point: target,
        stiffness: 200.0,
        damping: 20.0,
    };
    let mut r = robot(Some(spring));
    let mut out = Vec::new();
    r.handle_request(
        9,
        &Request::SetCollisionBehavior(thresholds(100.0, 100.0)),
        &mut out,
    );
    r.handle_request(1, &Request::Move(MoveRequest::torque_control(V)), &mut out);
    r.cycle(&mut out);
    // Zero torque: gravity compensated, only the spring (and friction) acts.
    for _ in 0..3000 {
        let c = RobotCommand {
            message_id: r.state().message_id,
            ..Default::default()
        };
        r.on_command(c);
        r.cycle(&mut out);
    }
    let s = r.state();
    let before = (target[0] - p0[12]).abs();
    let after = (target[0] - s.O_T_EE[12]).abs();
    assert!(after < 0.5 * before, "pulled from {before} to {after}");
    assert!(r.reflexes.is_empty(), "{:?}", r.reflexes);
}

#[test]
fn contact_texts_parse_or_name_the_problem() {
    assert_eq!(
        ContactModel::parse("plane:z=0.3,k=1000,d=10").unwrap(),
        ContactModel::Plane {
            z: 0.3,
            stiffness: 1000.0,
            damping: 10.0
        }
    );
    assert!(matches!(
        ContactModel::parse("spring:x=0.4,y=0,z=0.5").unwrap(),
        ContactModel::Spring { point, .. } if point == [0.4, 0.0, 0.5]
    ));
    assert!(matches!(
        ContactModel::parse("plane"),
        Err(ContactParseError::Form(_))
    ));
    assert!(matches!(
        ContactModel::parse("plane:z=high"),
        Err(ContactParseError::Number { .. })
    ));
    assert!(matches!(
        ContactModel::parse("plane:z=0.3,q=1"),
        Err(ContactParseError::Key { .. })
    ));
    assert!(matches!(
        ContactModel::parse("spring:x=0,y=0,z=0,k=-5"),
        Err(ContactParseError::Range { .. })
    ));
    assert!(ContactModel::parse("wall:z=1")
        .unwrap_err()
        .to_string()
        .contains("plane:z=Z"));
}
