//! A point mass in the cooperative space: the feedback-linearised Elisa-3 (Section 7: M = I_2,
//! J = F = I_2), or any agent whose input is a commanded acceleration times a mass.

use crate::model::{Matrix, MechanicalModel, Vector};

/// Point mass with `L` coordinates, no potential, fully actuated: `m q_ddot = tau`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMass<const L: usize> {
    /// Mass (kg); 1 for the normalised feedback-linearised robot.
    pub mass: f64,
}

impl<const L: usize> MechanicalModel<L, L, L> for PointMass<L> {
    fn kind(&self) -> &'static str {
        "point-mass"
    }
    fn mass_matrix(&self, _q: &Vector<L>) -> Matrix<L, L> {
        Matrix::identity() * self.mass
    }
    fn mass_matrix_dot(&self, _q: &Vector<L>, _q_dot: &Vector<L>) -> Matrix<L, L> {
        Matrix::zeros()
    }
    fn kinetic_gradient(&self, _q: &Vector<L>, _q_dot: &Vector<L>) -> Vector<L> {
        Vector::zeros()
    }
    fn potential(&self, _q: &Vector<L>) -> f64 {
        0.0
    }
    fn potential_gradient(&self, _q: &Vector<L>) -> Vector<L> {
        Vector::zeros()
    }
    fn input_matrix(&self, _q: &Vector<L>) -> Matrix<L, L> {
        Matrix::identity()
    }
    fn end_effector(&self, q: &Vector<L>) -> Vector<L> {
        *q
    }
    fn jacobian(&self, _q: &Vector<L>) -> Matrix<L, L> {
        Matrix::identity()
    }
    fn jacobian_dot(&self, _q: &Vector<L>, _q_dot: &Vector<L>) -> Matrix<L, L> {
        Matrix::zeros()
    }
}
