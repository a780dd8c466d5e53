//! End effector and load: the Franka Hand configured for the robot and the load of `set_load`
//! are part of the plant and of the state; `set_EE` / `set_K` move `O_T_EE` and the stiffness
//! frame as the robot does.

#![allow(clippy::needless_range_loop)]

use coop_agents::{MechanicalModel, Vector};
use coop_hal::franka::emulator::kinematics::{compose, shift_jacobian, FlangePose, IDENTITY};
use coop_hal::franka::emulator::payload::HAND_TCP_Z;
use coop_hal::franka::emulator::robot::EmulatedRobot;
use coop_hal::franka::emulator::{
    panda_arm, panda_model, EndEffector, FlangeBody, JointDrives, READY_POSE,
};
use coop_hal::franka::limits::PANDA_LIMITS;
use coop_hal::franka::wire::tcp::{Load, MoveRequest, Request};
use coop_hal::franka::{ProtocolVersion, RobotCommand};
use nalgebra::{Matrix3, Vector3};

const G: f64 = 9.81;

fn rotation(t: &[f64; 16]) -> Matrix3<f64> {
    Matrix3::new(t[0], t[4], t[8], t[1], t[5], t[9], t[2], t[6], t[10])
}

/// The payload enters the dynamics as a rigid body on the flange: its gravity is `J_c^T m g`
/// and its inertia `J_c^T m J_c + J_w^T I J_w`, with `J_c` the Jacobian of its centre of mass.
#[test]
fn a_flange_payload_adds_its_gravity_and_inertia() {
    let arm = panda_arm().unwrap();
    let hand = EndEffector::franka_hand().body;
    let with_hand = panda_model().unwrap();
    for q in [
        READY_POSE,
        [0.3, -0.2, 0.4, -1.9, 0.5, 1.2, -0.7],
        [-1.0, 0.5, -0.6, -2.5, 1.3, 2.0, 1.4],
    ] {
        let qv = Vector::<7>::from(q);
        let flange = FlangePose::flange_pose(&arm, &q).unwrap();
        let r = rotation(&flange);
        let c = r * Vector3::from(hand.com);
        let jc = shift_jacobian(&FlangePose::flange_jacobian(&arm, &q).unwrap(), &c);
        let dg = with_hand.potential_gradient(&qv) - arm.potential_gradient(&qv);
        for j in 0..7 {
            let want = hand.mass * G * jc[(2, j)];
            assert!(
                (dg[j] - want).abs() < 1e-9,
                "q {q:?} joint {j}: {} vs {want}",
                dg[j]
            );
        }
        let i_world = r * Matrix3::from_column_slice(&hand.inertia) * r.transpose();
        let jv = jc.fixed_rows::<3>(0).into_owned();
        let jw = jc.fixed_rows::<3>(3).into_owned();
        let dm_want = jv.transpose() * jv * hand.mass + jw.transpose() * i_world * jw;
        let dm = with_hand.mass_matrix(&qv) - arm.mass_matrix(&qv);
        assert!(
            (dm - dm_want).abs().max() < 1e-9,
            "q {q:?}: {dm} vs {dm_want}"
        );
    }
}

fn robot(ee: EndEffector) -> EmulatedRobot<coop_agents::models::panda::PandaModel> {
    EmulatedRobot::with_drives(
        panda_arm().unwrap(),
        JointDrives::PANDA,
        READY_POSE,
        ProtocolVersion::V10,
        PANDA_LIMITS,
    )
    .with_end_effector(ee)
}

#[test]
fn the_hand_is_in_the_state_and_in_the_plant() {
    let bare = robot(EndEffector::none());
    let r = robot(EndEffector::franka_hand());
    let s = r.state();
    assert_eq!(s.m_ee, 0.73);
    assert!((s.F_T_NE[14] - HAND_TCP_Z).abs() < 1e-12);
    assert_eq!(s.F_T_EE, s.F_T_NE, "NE_T_EE starts as the identity");
    // O_T_EE is the TCP: the flange pose times F_T_EE.
    let flange = FlangePose::flange_pose(&r.plant.model, &READY_POSE).unwrap();
    let want = compose(&flange, &s.F_T_EE);
    for i in 0..16 {
        assert!((s.O_T_EE[i] - want[i]).abs() < 1e-12);
    }
    // The hand's gravity is compensated: tau_J - tau_J_d = g of arm and hand.
    let g_hand = panda_model()
        .unwrap()
        .potential_gradient(&Vector::<7>::from(READY_POSE));
    for j in 0..7 {
        assert!((s.tau_J[j] - s.tau_J_d[j] - g_hand[j]).abs() < 1e-9);
    }
    assert!(
        (bare.state().tau_J[3] - s.tau_J[3]).abs() > 0.5,
        "the hand weighs on joint 4"
    );
    assert_eq!(bare.state().m_ee, 0.0);
    assert_eq!(bare.state().F_T_EE, IDENTITY);
}

#[test]
fn set_load_changes_the_plant_and_the_report_set_ee_and_set_k_the_frames() {
    let mut r = robot(EndEffector::franka_hand());
    let before = *r.state();
    let mut out = Vec::new();
    let load = Load {
        m_load: 1.5,
        F_x_Cload: [0.0, 0.0, 0.05],
        I_load: [0.002, 0.0, 0.0, 0.0, 0.002, 0.0, 0.0, 0.0, 0.002],
    };
    r.handle_request(1, &Request::SetLoad(load), &mut out);
    assert_eq!(out[0].status, 0);
    let mut ne_t_ee = IDENTITY;
    ne_t_ee[14] = 0.05;
    r.handle_request(2, &Request::SetNEToEE { ne_t_ee }, &mut out);
    let mut ee_t_k = IDENTITY;
    ee_t_k[12] = 0.01;
    r.handle_request(3, &Request::SetEEToK { ee_t_k }, &mut out);
    assert!(out.iter().all(|o| o.status == 0));
    r.cycle(&mut out);
    let s = *r.state();
    assert_eq!(
        (s.m_load, s.F_x_Cload, s.I_load),
        (1.5, load.F_x_Cload, load.I_load)
    );
    assert_eq!(s.NE_T_EE, ne_t_ee);
    assert_eq!(s.EE_T_K, ee_t_k);
    // F_T_EE = F_T_NE NE_T_EE: the EE moved 5 cm along the TCP's z.
    let dz = rotation(&before.O_T_EE) * Vector3::new(0.0, 0.0, 0.05);
    for i in 0..3 {
        assert!((s.O_T_EE[12 + i] - before.O_T_EE[12 + i] - dz[i]).abs() < 1e-12);
    }
    // The plant carries the load: the gravity compensated grows by J_c^T m g.
    let hand = EndEffector::franka_hand().body;
    let total = hand.merged(&FlangeBody {
        mass: 1.5,
        com: [0.0, 0.0, 0.05],
        inertia: load.I_load,
    });
    let want = panda_arm()
        .unwrap()
        .carrying(&total)
        .unwrap()
        .potential_gradient(&Vector::<7>::from(READY_POSE));
    for j in 0..7 {
        assert!(
            (s.tau_J[j] - s.tau_J_d[j] - want[j]).abs() < 1e-9,
            "joint {j}"
        );
    }
    assert!((s.tau_J[1] - before.tau_J[1]).abs() > 0.5);
    // Torque control at zero torque: the compensated load does not move the arm.
    r.handle_request(
        4,
        &Request::Move(MoveRequest::torque_control(ProtocolVersion::V10)),
        &mut out,
    );
    r.cycle(&mut out);
    for _ in 0..500 {
        let c = RobotCommand {
            message_id: r.state().message_id,
            ..Default::default()
        };
        r.on_command(c);
        r.cycle(&mut out);
    }
    for j in 0..7 {
        assert!((r.state().q[j] - READY_POSE[j]).abs() < 1e-9);
    }
    assert!(r.reflexes.is_empty());
    // A negative mass or an asymmetric inertia is refused while idle.
    let mut r = robot(EndEffector::franka_hand());
    let mut out = Vec::new();
    r.handle_request(
        5,
        &Request::SetLoad(Load {
            m_load: -1.0,
            ..load
        }),
        &mut out,
    );
    assert_eq!(out[0].status, 2, "InvalidArgumentRejected");
    assert_eq!(r.state().m_load, 0.0);
}
