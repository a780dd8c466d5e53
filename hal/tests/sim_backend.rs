//! The simulated backend: lifecycle, the same trajectory as the core plant integrator, the
//! documented limits, and refusal of a non-finite command.

use coop_agents::models::planar_arm::Link;
use coop_agents::models::PlanarArm;
use coop_agents::plant::{rk4, PlantState};
use coop_agents::{MechanicalModel, Vector};
use coop_hal::{
    BackendError, ClockSource, JointCommand, Lifecycle, RobotBackend, SimulatedBackend,
    TorqueLimits,
};

fn arm() -> PlanarArm<2> {
    PlanarArm {
        links: [
            Link {
                length: 0.5,
                mass: 1.0,
                inertia: 0.02,
            },
            Link {
                length: 0.4,
                mass: 0.8,
                inertia: 0.01,
            },
        ],
        base: [0.0, 0.0],
        gravity: 9.81,
    }
}

const TS: f64 = 1e-3;

fn backend() -> SimulatedBackend<2, 2, 2, PlanarArm<2>> {
    SimulatedBackend::new(
        arm(),
        Vector::<2>::new(0.3, -0.4),
        Vector::<2>::new(0.1, 0.0),
        TS,
        2,
    )
}

#[test]
fn lifecycle_states_mean_what_they_say() {
    let mut b = backend();
    assert_eq!(b.lifecycle(), Lifecycle::Unconfigured);
    assert_eq!(b.clock(), ClockSource::External);
    assert!(matches!(b.read(), Err(BackendError::WrongState { .. })));
    b.configure().unwrap();
    assert!(matches!(
        b.configure(),
        Err(BackendError::WrongState { .. })
    ));
    // Configured: state can be read, commands are refused.
    assert!(b.read().is_ok());
    let cmd = JointCommand {
        tau: Vector::<2>::zeros(),
    };
    assert!(matches!(
        b.write(&cmd),
        Err(BackendError::WrongState { .. })
    ));
    b.activate().unwrap();
    b.write(&cmd).unwrap();
    b.advance(TS);
    // Stopped: held by the brakes, no motion however long the clock runs.
    b.stop().unwrap();
    assert_eq!(b.lifecycle(), Lifecycle::Stopped);
    let q = b.read().unwrap().q;
    for _ in 0..100 {
        b.advance(TS);
    }
    let s = b.read().unwrap();
    assert_eq!(s.q, q);
    assert_eq!(s.q_dot, Vector::<2>::zeros());
    // Stopped -> Active again.
    b.activate().unwrap();
    assert_eq!(b.lifecycle(), Lifecycle::Active);
}

#[test]
fn trajectory_equals_the_core_integrator_bit_for_bit() {
    let model = arm();
    let mut b = backend();
    b.configure().unwrap();
    b.activate().unwrap();
    let mut x = PlantState::from_velocity(
        &model,
        Vector::<2>::new(0.3, -0.4),
        Vector::<2>::new(0.1, 0.0),
    );
    for k in 0..500 {
        let tau = Vector::<2>::new((k as f64 * 0.01).sin(), 0.3);
        b.write(&JointCommand { tau }).unwrap();
        b.advance(TS);
        x = rk4(&model, &x, &tau, TS, 2);
        assert_eq!(*b.plant(), x);
        // Read on two steps of three: the next step then starts from the read's evaluation,
        // on the third from its own; both are the integrator's to the bit.
        if k % 3 != 0 {
            let s = b.read().unwrap();
            assert_eq!(s.q, x.q);
            assert_eq!(s.q_dot, x.velocity(&model));
        }
        assert_eq!(b.applied().unwrap().tau, tau);
    }
    assert!((b.read().unwrap().t_s - 0.5).abs() < 1e-12);
    assert_eq!(b.limited_steps(), 0);
}

#[test]
fn with_no_input_energy_is_conserved_and_damping_only_removes_it() {
    let model = arm();
    let mut b = backend();
    b.configure().unwrap();
    b.activate().unwrap();
    let s0 = b.read().unwrap();
    let h0 = model.energy(&s0.q, &s0.q_dot);
    for _ in 0..2000 {
        b.write(&JointCommand {
            tau: Vector::<2>::zeros(),
        })
        .unwrap();
        b.advance(TS);
    }
    let s = b.read().unwrap();
    let h = model.energy(&s.q, &s.q_dot);
    assert!((h - h0).abs() < 1e-6 * h0.abs().max(1.0), "{h0} -> {h}");
    // Damping (tau = -d q_dot): the energy never rises beyond integration error.
    let mut prev = h;
    for _ in 0..2000 {
        let s = b.read().unwrap();
        b.write(&JointCommand {
            tau: -0.5 * s.q_dot,
        })
        .unwrap();
        b.advance(TS);
        let s = b.read().unwrap();
        let h = model.energy(&s.q, &s.q_dot);
        assert!(h <= prev + 1e-9, "energy rose: {prev} -> {h}");
        prev = h;
    }
}

#[test]
fn limits_clamp_and_rate_limit_the_commanded_part() {
    let model = arm();
    let limits = TorqueLimits {
        tau_max: Vector::<2>::new(5.0, 2.0),
        dtau_max: Some(Vector::<2>::new(1000.0, 1000.0)),
        robot_compensates_potential: true,
    };
    let mut b = backend().with_limits(limits);
    b.configure().unwrap();
    b.activate().unwrap();
    // A huge step: the commanded part (tau - dV/dq) moves by at most 1 N m per 1 ms period.
    let mut last = Vector::<2>::zeros();
    for k in 0..20 {
        let s = b.read().unwrap();
        let g = model.potential_gradient(&s.q);
        b.write(&JointCommand {
            tau: g + Vector::<2>::new(50.0, -50.0),
        })
        .unwrap();
        let commanded = b.applied().unwrap().tau - g;
        let step = commanded - last;
        assert!(step.amax() <= 1.0 + 1e-9, "step {k}: {step:?}");
        assert!(commanded[0] <= 5.0 + 1e-12 && commanded[1] >= -2.0 - 1e-12);
        last = commanded;
        b.advance(TS);
    }
    // After 20 ms the rate limit has reached the clamp on joint 2 (2 N m) but not on joint 1.
    assert!((last[1] + 2.0).abs() < 1e-9, "{last:?}");
    assert!((last[0] - 5.0).abs() < 1e-9, "{last:?}");
    assert_eq!(b.limited_steps(), 20);
}

#[test]
fn non_finite_command_is_refused_and_the_robot_stops() {
    let mut b = backend();
    b.configure().unwrap();
    b.activate().unwrap();
    let q = b.read().unwrap().q;
    let err = b
        .write(&JointCommand {
            tau: Vector::<2>::new(f64::NAN, 0.0),
        })
        .unwrap_err();
    assert!(err.to_string().contains("non-finite"), "{err}");
    assert_eq!(b.lifecycle(), Lifecycle::Error);
    b.advance(TS);
    let s = b.read().unwrap();
    assert_eq!(s.q, q);
    assert!(s.q_dot.iter().all(|v| v.is_finite()));
}

#[test]
fn a_stale_command_engages_the_brakes_until_the_next_one() {
    let model = arm();
    let mut b = backend();
    b.configure().unwrap();
    b.activate().unwrap();
    // 1 ms commands: the watchdog's limit is 50 ms (20 periods would be only 20 ms).
    assert!((b.watchdog_s() - 0.05).abs() < 1e-15);
    let tau = Vector::<2>::new(0.0, 0.0);
    b.write(&JointCommand { tau }).unwrap();
    // Held for up to the limit, the robot moves on as the core integrator says...
    let mut x = *b.plant();
    for _ in 0..50 {
        b.advance(TS);
        x = rk4(&model, &x, &tau, TS, 2);
    }
    assert_eq!(b.plant().q, x.q);
    assert_eq!(b.watchdog_brakes(), 0);
    assert_ne!(b.read().unwrap().q_dot, Vector::<2>::zeros());
    // ...one period more and the brakes hold it where it is, however long the silence lasts.
    b.advance(TS);
    let held = b.read().unwrap();
    assert_eq!(held.q, x.q);
    assert_eq!(held.q_dot, Vector::<2>::zeros());
    for _ in 0..800 {
        b.advance(TS);
    }
    assert_eq!(b.read().unwrap().q, x.q);
    assert_eq!(b.watchdog_brakes(), 1);
    assert_eq!(b.lifecycle(), Lifecycle::Active);
    // The next command releases them: the arm falls under gravity again.
    b.write(&JointCommand { tau }).unwrap();
    b.advance(TS);
    assert_ne!(b.read().unwrap().q, x.q);
    assert_eq!(b.watchdog_brakes(), 1);
}

#[test]
fn a_slow_robot_s_watchdog_waits_twenty_of_its_periods() {
    // A 100 Hz robot whose commands are each held over ten 1 ms advances, as an Elisa-3 at
    // 100 Hz is in a 1 kHz run: never braked on time; 20 periods (200 ms) of silence brake it.
    let mut b = SimulatedBackend::new(
        arm(),
        Vector::<2>::new(0.3, -0.4),
        Vector::<2>::zeros(),
        0.01,
        2,
    );
    assert!((b.watchdog_s() - 0.2).abs() < 1e-15);
    b.configure().unwrap();
    b.activate().unwrap();
    let tau = Vector::<2>::zeros();
    for _ in 0..100 {
        b.write(&JointCommand { tau }).unwrap();
        for _ in 0..10 {
            b.advance(TS);
        }
    }
    assert_eq!(b.watchdog_brakes(), 0);
    for _ in 0..201 {
        b.advance(TS);
    }
    assert_eq!(b.watchdog_brakes(), 1);
    assert_eq!(b.read().unwrap().q_dot, Vector::<2>::zeros());
}
