//! The emulated arm: a 7-dof [`MechanicalModel`] plus each joint's drive (reflected motor inertia
//! and joint friction, [`JointDrives`]), integrated with RK4 at the robot's 1 kHz, with the
//! robot's gravity compensation built in (docs/hardware.md A.4, B.4).
//!
//! Euler-Lagrange form of paper eq. (1) with the drives: `(M + B) q_ddot + dM/dt q_dot +
//! kinetic_gradient + tau_f(q_dot) + dV/dq = tau_applied + tau_ext`, where `kinetic_gradient =
//! -dT/dq` at fixed `q_dot`, `B = diag(reflected inertia)` and `tau_f` the link-side joint
//! friction. The robot applies `tau_applied = tau_d + g(q)` with `g = dV/dq` (perfect gravity
//! compensation for the configured end effector and load), so the commanded `tau_d` acts on the
//! kinetic part only: `(M + B) q_ddot = tau_d + tau_ext - dM/dt q_dot - kinetic_gradient -
//! tau_f`. Hence `d/dt (1/2 q_dot^T (M + B) q_dot) = (tau_d + tau_ext - tau_f) . q_dot`: the plant
//! is passive from `tau_d + tau_ext` to `q_dot`, and friction only dissipates (`tau_f . q_dot >=
//! 0`).

use coop_agents::{Matrix, MechanicalModel, Vector};

use super::drives::JointDrives;

/// Integrated state, the model and the drives.
#[derive(Clone, Debug)]
pub struct Plant<M> {
    pub model: M,
    pub drives: JointDrives,
    /// rad
    pub q: Vector<7>,
    /// rad/s
    pub dq: Vector<7>,
    /// Joint acceleration of the last step (rad/s^2), for the torque sensor model.
    pub ddq: Vector<7>,
}

impl<M: MechanicalModel<7, 7, 2>> Plant<M> {
    /// A rigid plant (no drive model) at rest at `q`.
    pub fn new(model: M, q: [f64; 7]) -> Self {
        Self::with_drives(model, JointDrives::RIGID, q)
    }

    /// A plant with the given drives at rest at `q`.
    pub fn with_drives(model: M, drives: JointDrives, q: [f64; 7]) -> Self {
        Plant {
            model,
            drives,
            q: Vector::<7>::from(q),
            dq: Vector::<7>::zeros(),
            ddq: Vector::<7>::zeros(),
        }
    }

    /// `M(q) + B` (kg m^2): the inertia the joint torques see.
    pub fn inertia(&self, q: &Vector<7>) -> Matrix<7, 7> {
        let mut m = self.model.mass_matrix(q);
        for j in 0..7 {
            m[(j, j)] += self.drives.reflected_inertia[j];
        }
        m
    }

    /// Velocity-dependent torques `dM/dt q_dot + kinetic_gradient` (N m), i.e. `C(q, q_dot)
    /// q_dot` of the rigid-body model.
    pub fn bias(&self, q: &Vector<7>, dq: &Vector<7>) -> Vector<7> {
        self.model.mass_matrix_dot(q, dq) * dq + self.model.kinetic_gradient(q, dq)
    }

    /// Joint acceleration under the gravity-compensated input `tau_d` and the external torque
    /// `tau_ext` (N m). `None` if `M + B` is not positive definite at `q` (then the model is
    /// broken; the robot would fault).
    pub fn acceleration(
        &self,
        q: &Vector<7>,
        dq: &Vector<7>,
        tau_d: &Vector<7>,
        tau_ext: &Vector<7>,
    ) -> Option<Vector<7>> {
        let rhs = tau_d + tau_ext - self.bias(q, dq) - self.drives.friction_torque(dq);
        self.inertia(q).cholesky().map(|c| c.solve(&rhs))
    }

    /// Gravity torque `g(q) = dV/dq` the robot compensates (N m).
    pub fn gravity(&self) -> Vector<7> {
        self.model.potential_gradient(&self.q)
    }

    /// Kinetic energy `1/2 q_dot^T (M + B) q_dot` (J), drives included.
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.dq.dot(&(self.inertia(&self.q) * self.dq))
    }

    /// One RK4 step of `dt` seconds with `tau_d` held (zero-order hold, like the robot between
    /// commands) and no external torque. Returns false (and leaves the state unchanged) if the
    /// step is not finite.
    pub fn step(&mut self, tau_d: &[f64; 7], dt: f64) -> bool {
        self.step_with(tau_d, dt, |_, _, _| Vector::<7>::zeros())
    }

    /// One RK4 step with an external torque `tau_ext(model, q, q_dot)` (N m, e.g. a contact)
    /// evaluated at every stage.
    pub fn step_with(
        &mut self,
        tau_d: &[f64; 7],
        dt: f64,
        tau_ext: impl Fn(&M, &Vector<7>, &Vector<7>) -> Vector<7>,
    ) -> bool {
        let tau = Vector::<7>::from(*tau_d);
        let (q0, v0) = (self.q, self.dq);
        let f = |q: &Vector<7>, v: &Vector<7>| {
            self.acceleration(q, v, &tau, &tau_ext(&self.model, q, v))
        };
        let Some(a1) = f(&q0, &v0) else { return false };
        let (q2, v2) = (q0 + v0 * (dt / 2.0), v0 + a1 * (dt / 2.0));
        let Some(a2) = f(&q2, &v2) else { return false };
        let (q3, v3) = (q0 + v2 * (dt / 2.0), v0 + a2 * (dt / 2.0));
        let Some(a3) = f(&q3, &v3) else { return false };
        let (q4, v4) = (q0 + v3 * dt, v0 + a3 * dt);
        let Some(a4) = f(&q4, &v4) else { return false };
        let q = q0 + (v0 + v2 * 2.0 + v3 * 2.0 + v4) * (dt / 6.0);
        let v = v0 + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (dt / 6.0);
        if q.iter().chain(v.iter()).all(|x| x.is_finite()) {
            self.ddq = (v - v0) / dt;
            self.q = q;
            self.dq = v;
            true
        } else {
            false
        }
    }

    /// Hold still (brakes / the robot's internal controller while idle or after a reflex).
    pub fn hold(&mut self) {
        self.dq = Vector::<7>::zeros();
        self.ddq = Vector::<7>::zeros();
    }
}
