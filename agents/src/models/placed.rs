//! A model placed in a common cooperative frame: its cooperative coordinates shifted by a fixed
//! offset (e.g. where a Panda's base stands relative to the lab's origin). Everything else is the
//! inner model's; the Jacobian and its derivative are unchanged.

use crate::model::{Matrix, MechanicalModel, ModelTerms, Vector};

/// `z = z_inner(q) + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Placed<Mo, const L: usize> {
    pub inner: Mo,
    /// Offset of the inner model's cooperative frame in the common frame (m).
    pub offset: Vector<L>,
}

impl<const N: usize, const M: usize, const L: usize, Mo: MechanicalModel<N, M, L>>
    MechanicalModel<N, M, L> for Placed<Mo, L>
{
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }
    fn mass_matrix(&self, q: &Vector<N>) -> Matrix<N, N> {
        self.inner.mass_matrix(q)
    }
    fn mass_matrix_dot(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Matrix<N, N> {
        self.inner.mass_matrix_dot(q, q_dot)
    }
    fn kinetic_gradient(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Vector<N> {
        self.inner.kinetic_gradient(q, q_dot)
    }
    fn potential(&self, q: &Vector<N>) -> f64 {
        self.inner.potential(q)
    }
    fn potential_gradient(&self, q: &Vector<N>) -> Vector<N> {
        self.inner.potential_gradient(q)
    }
    fn input_matrix(&self, q: &Vector<N>) -> Matrix<N, M> {
        self.inner.input_matrix(q)
    }
    fn end_effector(&self, q: &Vector<N>) -> Vector<L> {
        self.inner.end_effector(q) + self.offset
    }
    fn jacobian(&self, q: &Vector<N>) -> Matrix<L, N> {
        self.inner.jacobian(q)
    }
    fn jacobian_dot(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Matrix<L, N> {
        self.inner.jacobian_dot(q, q_dot)
    }
    fn hamiltonian_gradient(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Vector<N> {
        self.inner.hamiltonian_gradient(q, q_dot)
    }
    fn velocity(&self, q: &Vector<N>, p: &Vector<N>) -> Vector<N> {
        self.inner.velocity(q, p)
    }
    fn velocity_and_gradient(&self, q: &Vector<N>, p: &Vector<N>) -> (Vector<N>, Vector<N>) {
        self.inner.velocity_and_gradient(q, p)
    }
    fn velocity_and_gradient_near(
        &self,
        q0: &Vector<N>,
    ) -> impl Fn(&Vector<N>, &Vector<N>) -> (Vector<N>, Vector<N>) + '_ {
        self.inner.velocity_and_gradient_near(q0)
    }
    fn terms(&self, q: &Vector<N>, q_dot: &Vector<N>) -> ModelTerms<N, L> {
        let mut t = self.inner.terms(q, q_dot);
        t.z += self.offset;
        t
    }
    fn energy(&self, q: &Vector<N>, q_dot: &Vector<N>) -> f64 {
        self.inner.energy(q, q_dot)
    }
    fn outline(&self, q: &Vector<N>, out: &mut [[f64; 2]]) -> usize {
        let n = self.inner.outline(q, out);
        if L >= 2 {
            for p in out[..n].iter_mut() {
                p[0] += self.offset[0];
                p[1] += self.offset[1];
            }
        }
        n
    }
}
