//! Integration of the open-loop plant (paper eq. 1a) under a held input.
//!
//! State `(q, p)`, `q' = M^-1 p`, `p' = -dH/dq + F tau` with `dH/dq` at fixed `p`. Integrated with
//! classical fourth-order Runge-Kutta over equal substeps while `tau` is held (zero-order hold of
//! the controller output over one control period).

use crate::model::{MechanicalModel, Vector};

/// Phase-space state of one agent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState<const N: usize> {
    pub q: Vector<N>,
    /// Momenta p = M(q) q' (eq. 1).
    pub p: Vector<N>,
}

impl<const N: usize> PlantState<N> {
    /// State from configuration and velocity.
    pub fn from_velocity<const M: usize, const L: usize>(
        model: &impl MechanicalModel<N, M, L>,
        q: Vector<N>,
        q_dot: Vector<N>,
    ) -> Self {
        Self {
            q,
            p: model.mass_matrix(&q) * q_dot,
        }
    }

    /// `q' = M^-1 p`.
    pub fn velocity<const M: usize, const L: usize>(
        &self,
        model: &impl MechanicalModel<N, M, L>,
    ) -> Vector<N> {
        model.velocity(&self.q, &self.p)
    }
}

/// Right-hand side of eq. 1a: `(q', p')`.
pub fn derivative<const N: usize, const M: usize, const L: usize>(
    model: &impl MechanicalModel<N, M, L>,
    x: &PlantState<N>,
    tau: &Vector<M>,
) -> PlantState<N> {
    derivative_from(model, x, model.velocity_and_gradient(&x.q, &x.p), tau)
}

/// [`derivative`] from `(q_dot, dH/dq)` at `x` ([`MechanicalModel::velocity_and_gradient`]).
#[inline(always)]
fn derivative_from<const N: usize, const M: usize, const L: usize>(
    model: &impl MechanicalModel<N, M, L>,
    x: &PlantState<N>,
    (q_dot, dh_dq): (Vector<N>, Vector<N>),
    tau: &Vector<M>,
) -> PlantState<N> {
    let p_dot = model.input_matrix(&x.q) * tau - dh_dq;
    PlantState { q: q_dot, p: p_dot }
}

/// Advances `x` by `dt` seconds with `tau` held, in `substeps` RK4 steps.
pub fn rk4<const N: usize, const M: usize, const L: usize>(
    model: &impl MechanicalModel<N, M, L>,
    x: &PlantState<N>,
    tau: &Vector<M>,
    dt: f64,
    substeps: u32,
) -> PlantState<N> {
    rk4_from(
        model,
        x,
        model.velocity_and_gradient(&x.q, &x.p),
        tau,
        dt,
        substeps,
    )
}

/// [`rk4`] given `at_x = (q_dot, dH/dq)` at `x` ([`MechanicalModel::velocity_and_gradient`]),
/// e.g. from the measurement that read `q_dot` at the same state: the first stage then costs no
/// model evaluation, and the result is [`rk4`]'s to the bit.
pub fn rk4_from<const N: usize, const M: usize, const L: usize>(
    model: &impl MechanicalModel<N, M, L>,
    x: &PlantState<N>,
    at_x: (Vector<N>, Vector<N>),
    tau: &Vector<M>,
    dt: f64,
    substeps: u32,
) -> PlantState<N> {
    let h = dt / f64::from(substeps.max(1));
    // Every stage of the step is within the step's motion of its start.
    let near = model.velocity_and_gradient_near(&x.q);
    // A function, not a closure, so that it is inlined for sure: out of line, each stage's
    // result came back through memory.
    #[inline(always)]
    fn stage<const N: usize, const M: usize, const L: usize>(
        model: &impl MechanicalModel<N, M, L>,
        near: &impl Fn(&Vector<N>, &Vector<N>) -> (Vector<N>, Vector<N>),
        x: &PlantState<N>,
        tau: &Vector<M>,
    ) -> PlantState<N> {
        derivative_from(model, x, near(&x.q, &x.p), tau)
    }
    let add = |a: &PlantState<N>, b: &PlantState<N>, s: f64| PlantState {
        q: a.q + b.q * s,
        p: a.p + b.p * s,
    };
    let mut x = *x;
    let mut first = Some(at_x);
    for _ in 0..substeps.max(1) {
        let k1 = match first.take() {
            Some(at_x) => derivative_from(model, &x, at_x, tau),
            None => stage(model, &near, &x, tau),
        };
        let k2 = stage(model, &near, &add(&x, &k1, 0.5 * h), tau);
        let k3 = stage(model, &near, &add(&x, &k2, 0.5 * h), tau);
        let k4 = stage(model, &near, &add(&x, &k3, h), tau);
        x.q += (k1.q + (k2.q + k3.q) * 2.0 + k4.q) * (h / 6.0);
        x.p += (k1.p + (k2.p + k3.p) * 2.0 + k4.p) * (h / 6.0);
    }
    x
}
