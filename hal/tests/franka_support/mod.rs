//! A 7-dof test arm for the FCI tests (test code only; the real Panda model lives in
//! coop-agents). Configuration-dependent inertia `M(q) = D + a u u^T`, `u_i = cos q_i`, and a
//! gravity-like potential `V = sum w_i (1 - cos q_i)`, so every term of the plant is exercised.
#![allow(dead_code)]

use coop_agents::{Matrix, MechanicalModel, Vector};
use coop_hal::franka::emulator::FlangePose;
use coop_hal::franka::realtime::RealtimeConfig;
use coop_hal::franka::ConnectOptions;

/// The least share of commands a test session must get to the robot on time. A success rate
/// measures the machine, not the code: on this shared 2-core VM a thread sleeping to 1 ms
/// absolute deadlines wakes a median 163 us late and ~5 % of wake-ups more than 1 ms late, so a
/// test asks only that most commands arrive and nothing aborts. `coop bench` and libfranka's
/// `communication_test` report the rate itself.
pub const MIN_SUCCESS_RATE: f64 = 0.75;

#[derive(Clone, Debug)]
pub struct TestArm {
    pub d: [f64; 7],
    pub a: f64,
    pub w: [f64; 7],
}

impl Default for TestArm {
    fn default() -> Self {
        TestArm {
            d: [0.6, 0.6, 0.4, 0.4, 0.08, 0.08, 0.04],
            a: 0.05,
            w: [0.0, 20.0, 1.0, 10.0, 0.5, 1.0, 0.1],
        }
    }
}

fn u(q: &Vector<7>) -> Vector<7> {
    q.map(|x| x.cos())
}

impl MechanicalModel<7, 7, 2> for TestArm {
    fn kind(&self) -> &'static str {
        "test-arm-7"
    }
    fn mass_matrix(&self, q: &Vector<7>) -> Matrix<7, 7> {
        let u = u(q);
        Matrix::<7, 7>::from_diagonal(&Vector::<7>::from(self.d)) + u * u.transpose() * self.a
    }
    fn mass_matrix_dot(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Matrix<7, 7> {
        let u = u(q);
        let du = Vector::<7>::from_fn(|i, _| -q[i].sin() * q_dot[i]);
        (du * u.transpose() + u * du.transpose()) * self.a
    }
    fn kinetic_gradient(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Vector<7> {
        let uq = u(q).dot(q_dot);
        Vector::<7>::from_fn(|k, _| self.a * q[k].sin() * q_dot[k] * uq)
    }
    fn potential(&self, q: &Vector<7>) -> f64 {
        (0..7).map(|i| self.w[i] * (1.0 - q[i].cos())).sum()
    }
    fn potential_gradient(&self, q: &Vector<7>) -> Vector<7> {
        Vector::<7>::from_fn(|i, _| self.w[i] * q[i].sin())
    }
    fn input_matrix(&self, _q: &Vector<7>) -> Matrix<7, 7> {
        Matrix::<7, 7>::identity()
    }
    fn end_effector(&self, q: &Vector<7>) -> Vector<2> {
        Vector::<2>::new(
            (0..7).map(|i| 0.1 * q[i].cos()).sum(),
            (0..7).map(|i| 0.1 * q[i].sin()).sum(),
        )
    }
    fn jacobian(&self, q: &Vector<7>) -> Matrix<2, 7> {
        Matrix::<2, 7>::from_fn(|r, c| {
            if r == 0 {
                -0.1 * q[c].sin()
            } else {
                0.1 * q[c].cos()
            }
        })
    }
    fn jacobian_dot(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Matrix<2, 7> {
        Matrix::<2, 7>::from_fn(|r, c| {
            if r == 0 {
                -0.1 * q[c].cos() * q_dot[c]
            } else {
                -0.1 * q[c].sin() * q_dot[c]
            }
        })
    }
}

impl FlangePose for TestArm {}

/// Joint impedance holding `q0` (N m): `K (q0 - q) - D dq`.
pub fn hold_torque(q0: &[f64; 7], q: &[f64; 7], dq: &[f64; 7]) -> [f64; 7] {
    const K: [f64; 7] = [60.0, 60.0, 60.0, 60.0, 25.0, 15.0, 5.0];
    const D: [f64; 7] = [5.0, 5.0, 5.0, 5.0, 3.0, 2.5, 1.5];
    let mut t = [0.0; 7];
    for j in 0..7 {
        t[j] = K[j] * (q0[j] - q[j]) - D[j] * dq[j];
    }
    t
}

/// Client options for tests: real-time priority tried, not required (CI may lack privileges).
pub fn options() -> ConnectOptions {
    ConnectOptions {
        realtime: RealtimeConfig::Ignore,
        ..ConnectOptions::default()
    }
}
