//! The emulator's plant (RK4, gravity compensated) and the client's torque guard.

#![allow(clippy::needless_range_loop)]

mod franka_support;

use coop_agents::{MechanicalModel, Vector};
use coop_hal::franka::emulator::plant::Plant;
use coop_hal::franka::emulator::{panda_model, READY_POSE};
use coop_hal::franka::limits::{ControlDefaults, PANDA_LIMITS};
use coop_hal::franka::torque_guard::{limit_rate, lowpass, GuardError, TorqueGuard};
use coop_hal::franka::{ProtocolVersion, RobotState};
use franka_support::TestArm;

/// Zero commanded torque at rest: the robot's gravity compensation holds the arm (the plant
/// sees only `tau_d`), for the real Panda model.
#[test]
fn zero_torque_floats_in_place() {
    let mut plant = Plant::new(panda_model().unwrap(), READY_POSE);
    for _ in 0..1000 {
        assert!(plant.step(&[0.0; 7], 1e-3));
    }
    for j in 0..7 {
        assert!(
            (plant.q[j] - READY_POSE[j]).abs() < 1e-12,
            "q[{j}] drifted to {}",
            plant.q[j]
        );
    }
}

/// Passivity from `tau_d` to `q_dot`: `T(t) - T(0) = int tau_d . q_dot dt` (kinetic energy
/// only, gravity is compensated), checked along an RK4 trajectory with a torque that does work.
fn energy_balance<M: MechanicalModel<7, 7, 2> + Clone>(model: M, q0: [f64; 7]) {
    let mut plant = Plant::new(model, q0);
    let dt = 1e-3;
    let t0 = plant.kinetic_energy();
    let mut work = 0.0;
    for k in 0..500 {
        let t = k as f64 * dt;
        let tau: [f64; 7] = std::array::from_fn(|j| 0.5 * ((j + 1) as f64 * t * 7.0).sin());
        let tau_v = Vector::<7>::from(tau);
        // Simpson on the step: power at start, mid (approximate via half-step state), end.
        let p0 = tau_v.dot(&plant.dq);
        let mut mid = plant.clone();
        mid.step(&tau, dt / 2.0);
        let p1 = tau_v.dot(&mid.dq);
        assert!(plant.step(&tau, dt));
        let p2 = tau_v.dot(&plant.dq);
        work += dt / 6.0 * (p0 + 4.0 * p1 + p2);
    }
    let dt_energy = plant.kinetic_energy() - t0;
    assert!(
        work.abs() > 1e-3,
        "the test torque must do work, did {work}"
    );
    assert!(
        (dt_energy - work).abs() < 1e-6 * (1.0 + work.abs()),
        "dT = {dt_energy}, work = {work}"
    );
}

#[test]
fn plant_is_passive_test_arm() {
    energy_balance(TestArm::default(), [0.3, -0.2, 0.1, -1.0, 0.2, 1.0, 0.4]);
}

#[test]
fn plant_is_passive_panda() {
    energy_balance(panda_model().unwrap(), READY_POSE);
}

#[test]
fn lowpass_matches_libfranka_formula() {
    // g = dt / (dt + 1/(2 pi fc)); fc = 100 Hz -> g ~ 0.3859.
    let g = 1e-3 / (1e-3 + 1.0 / (2.0 * std::f64::consts::PI * 100.0));
    assert!((lowpass(1.0, 0.0, 100.0) - g).abs() < 1e-15);
    assert!((g - 0.3859).abs() < 1e-4);
    assert_eq!(
        lowpass(1.0, 0.0, 1000.0),
        1.0,
        "1000 Hz disables the filter"
    );
}

#[test]
fn rate_limiter_allows_one_newton_metre_per_millisecond() {
    assert!((limit_rate(5.0, 0.0, 999.999) - 0.999999).abs() < 1e-12);
    assert!((limit_rate(-5.0, 1.0, 999.999) - 0.000001).abs() < 1e-12);
    assert_eq!(limit_rate(0.5, 0.0, 999.999), 0.5);
}

#[test]
fn guard_defaults_follow_the_version() {
    assert!(ControlDefaults::for_version(ProtocolVersion::V5).limit_rate);
    assert!(!ControlDefaults::for_version(ProtocolVersion::V10).limit_rate);
    let state = RobotState {
        q: READY_POSE,
        ..RobotState::default()
    };
    // Even with libfranka's limiter off (v10), coop never sends a step the robot would refuse.
    let mut guard = TorqueGuard::new(
        PANDA_LIMITS,
        ControlDefaults {
            limit_rate: false,
            cutoff_hz: 1000.0,
        },
    );
    let out = guard
        .apply(&[50.0, -50.0, 0.5, 0.0, 20.0, 0.0, 0.0], &state)
        .unwrap();
    for j in 0..7 {
        assert!(
            ((out[j] - state.tau_J_d[j]) / 1e-3).abs() < 1000.0,
            "joint {j}: {}",
            out[j]
        );
        assert!(out[j].abs() <= PANDA_LIMITS.tau_max[j]);
    }
    assert_eq!(out[2], 0.5, "a small command passes unchanged");
    assert!(guard.stats.rate_clamps >= 3);
    // Magnitude: joint 5 (12 N m) clamped even when the rate would allow it.
    let near = RobotState {
        tau_J_d: [0.0, 0.0, 0.0, 0.0, 11.9, 0.0, 0.0],
        ..state
    };
    let out = guard
        .apply(&[0.0, 0.0, 0.0, 0.0, 12.5, 0.0, 0.0], &near)
        .unwrap();
    assert_eq!(out[4], 12.0);
    // NaN and infinity never pass.
    assert!(matches!(
        guard.apply(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0], &state),
        Err(GuardError::NonFinite { joint: 1, .. })
    ));
    assert!(matches!(
        guard.apply(&[f64::INFINITY; 7], &state),
        Err(GuardError::NonFinite { joint: 0, .. })
    ));
}

#[test]
fn guard_checks_joint_limits_of_the_state() {
    let guard = TorqueGuard::new(
        PANDA_LIMITS,
        ControlDefaults::for_version(ProtocolVersion::V5),
    );
    let mut s = RobotState {
        q: READY_POSE,
        ..RobotState::default()
    };
    assert!(guard.check_state(&s).is_ok());
    s.q[3] = -0.05; // above q4_max = -0.0698
    assert!(matches!(
        guard.check_state(&s),
        Err(GuardError::JointPosition { joint: 3, .. })
    ));
    s.q = READY_POSE;
    s.dq[5] = 2.7; // above 2.61
    assert!(matches!(
        guard.check_state(&s),
        Err(GuardError::JointVelocity { joint: 5, .. })
    ));
    s.dq[5] = f64::NAN;
    assert!(guard.check_state(&s).is_err(), "a NaN state is refused too");
}

/// With the Panda's drives (reflected inertia, Gaz et al. friction) the energy balance holds
/// with the friction's dissipation: `T(t) - T(0) = int tau_d . q_dot - int tau_f . q_dot`, and
/// the dissipation is never negative.
#[test]
fn plant_with_drives_balances_work_and_dissipation() {
    use coop_hal::franka::emulator::JointDrives;
    let mut plant = Plant::with_drives(panda_model().unwrap(), JointDrives::PANDA, READY_POSE);
    let dt = 1e-3;
    let t0 = plant.kinetic_energy();
    let (mut work, mut dissipated) = (0.0, 0.0);
    let power = |p: &Plant<_>, tau: &Vector<7>| {
        let f = p.drives.friction_torque(&p.dq);
        (tau.dot(&p.dq), f.dot(&p.dq))
    };
    for k in 0..800 {
        let t = k as f64 * dt;
        let tau: [f64; 7] = std::array::from_fn(|j| 2.0 * ((j + 1) as f64 * t * 5.0).sin());
        let tau_v = Vector::<7>::from(tau);
        let (w0, d0) = power(&plant, &tau_v);
        let mut mid = plant.clone();
        mid.step(&tau, dt / 2.0);
        let (w1, d1) = power(&mid, &tau_v);
        assert!(plant.step(&tau, dt));
        let (w2, d2) = power(&plant, &tau_v);
        assert!(
            d0 >= 0.0 && d1 >= 0.0 && d2 >= 0.0,
            "friction must dissipate"
        );
        work += dt / 6.0 * (w0 + 4.0 * w1 + w2);
        dissipated += dt / 6.0 * (d0 + 4.0 * d1 + d2);
    }
    let dt_energy = plant.kinetic_energy() - t0;
    assert!(
        dissipated > 1e-4,
        "the motion must meet friction: {dissipated}"
    );
    assert!(
        (dt_energy - (work - dissipated)).abs() < 1e-6 * (1.0 + work.abs()),
        "dT = {dt_energy}, work = {work}, dissipated = {dissipated}"
    );
}

/// The reflected inertia enters the mass matrix' diagonal only; `load_model`'s rigid-body model
/// is the plant without it.
#[test]
fn drives_add_reflected_inertia_to_the_diagonal() {
    use coop_hal::franka::emulator::drives::FRANKA_REFLECTED_INERTIA;
    use coop_hal::franka::emulator::JointDrives;
    let model = panda_model().unwrap();
    let q = Vector::<7>::from(READY_POSE);
    let rigid = Plant::new(model.clone(), READY_POSE).inertia(&q);
    let driven = Plant::with_drives(model.clone(), JointDrives::PANDA, READY_POSE).inertia(&q);
    assert_eq!(rigid, model.mass_matrix(&q));
    for r in 0..7 {
        for c in 0..7 {
            let want = rigid[(r, c)]
                + if r == c {
                    FRANKA_REFLECTED_INERTIA[r]
                } else {
                    0.0
                };
            assert_eq!(driven[(r, c)], want);
        }
    }
    // Joint 7's link inertia alone is the 0.0067 kg m^2 that made the examples unstable.
    assert!(rigid[(6, 6)] < 0.01, "M77 = {}", rigid[(6, 6)]);
}
