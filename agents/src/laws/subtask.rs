//! Local subtask potentials `V_p(q) >= 0` for the null space of r-PBC (Thm 4, eqs 40-42), and the
//! local potential `V_s` of IDA-PBC (eq. 12) for fully actuated agents.

use crate::model::{Matrix, Vector};

/// A local potential on the configuration: value, gradient and Hessian (the Hessian enters
/// Theorem 4's `K_v`, eq. 42). Called in the control step: no allocation.
pub trait SubtaskPotential<const N: usize> {
    fn value(&self, q: &Vector<N>) -> f64;
    fn gradient(&self, q: &Vector<N>) -> Vector<N>;
    fn hessian(&self, q: &Vector<N>) -> Matrix<N, N>;
}

/// `V_p = 0`: pure null-space damping (`w = q_dot`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoSubtask;

impl<const N: usize> SubtaskPotential<N> for NoSubtask {
    fn value(&self, _q: &Vector<N>) -> f64 {
        0.0
    }
    fn gradient(&self, _q: &Vector<N>) -> Vector<N> {
        Vector::zeros()
    }
    fn hessian(&self, _q: &Vector<N>) -> Matrix<N, N> {
        Matrix::zeros()
    }
}

/// `V_p = 1/2 k (q_joint - q_ref)^2` (Section 6: joint 1 of arm A, k = 30).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointQuadratic {
    /// Joint index (0-based).
    pub joint: usize,
    /// Stiffness k (N m / rad, or 1/s for a velocity-level subtask).
    pub stiffness: f64,
    /// Reference angle (rad).
    pub reference: f64,
}

impl<const N: usize> SubtaskPotential<N> for JointQuadratic {
    fn value(&self, q: &Vector<N>) -> f64 {
        let e = q[self.joint] - self.reference;
        0.5 * self.stiffness * e * e
    }
    fn gradient(&self, q: &Vector<N>) -> Vector<N> {
        let mut g = Vector::zeros();
        g[self.joint] = self.stiffness * (q[self.joint] - self.reference);
        g
    }
    fn hessian(&self, _q: &Vector<N>) -> Matrix<N, N> {
        let mut h = Matrix::zeros();
        h[(self.joint, self.joint)] = self.stiffness;
        h
    }
}

/// An optional subtask: `None` is `V_p = 0`.
impl<const N: usize, P: SubtaskPotential<N>> SubtaskPotential<N> for Option<P> {
    fn value(&self, q: &Vector<N>) -> f64 {
        self.as_ref().map_or(0.0, |p| p.value(q))
    }
    fn gradient(&self, q: &Vector<N>) -> Vector<N> {
        self.as_ref().map_or_else(Vector::zeros, |p| p.gradient(q))
    }
    fn hessian(&self, q: &Vector<N>) -> Matrix<N, N> {
        self.as_ref().map_or_else(Matrix::zeros, |p| p.hessian(q))
    }
}
