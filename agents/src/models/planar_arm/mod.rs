//! Planar N-link arm in the vertical plane with a base position (paper Section 6; N = 3 there).
//!
//! Joint angles are relative, `gamma_k = q_1 + ... + q_k` is the absolute angle of link k measured
//! from +x, gravity acts along -y. Each link is a rod of length `l_k`, mass `m_k` and inertia `I_k`
//! about its centre of mass at mid-link. The end effector `z` is the tip of the last link.
//!
//! Every term is evaluated in closed form from the link parameters (`closed_form.rs`): one sine
//! and cosine per link and call, shared by all the terms a call returns, so that
//! [`MechanicalModel::terms`] and [`MechanicalModel::velocity_and_gradient`] (the plant's
//! right-hand side) cost one trigonometric pass each. [`generic::GenericPlanarArm`] computes the
//! same terms from the Jacobians of the chain points, the reference the tests hold the closed
//! form to.

mod closed_form;
pub mod generic;

use crate::model::{Matrix, MechanicalModel, ModelTerms, Vector};
use crate::trig;
use closed_form::{Chain, LinkSums};

/// Physical parameters of one link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    /// Length (m).
    pub length: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Moment of inertia about the centre of mass (kg m^2).
    pub inertia: f64,
}

/// Planar arm with `N` revolute joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarArm<const N: usize> {
    pub links: [Link; N],
    /// Position of the first joint in the plane (m).
    pub base: [f64; 2],
    /// Gravitational acceleration (m/s^2), acting along -y.
    pub gravity: f64,
}

impl<const N: usize> PlanarArm<N> {
    /// Arm with identical links (Section 6: l = 0.5 m, m = 2 kg, I = 0.05 kg m^2).
    pub fn uniform(link: Link, base: [f64; 2], gravity: f64) -> Self {
        Self {
            links: [link; N],
            base,
            gravity,
        }
    }

    /// [`MechanicalModel::velocity_and_gradient`] from the link constants and the chain's sines
    /// and cosines at `q`.
    #[inline(always)]
    fn velocity_and_gradient_at(
        &self,
        sums: &LinkSums<N>,
        chain: &Chain<N>,
        p: &Vector<N>,
    ) -> (Vector<N>, Vector<N>) {
        match closed_form::absolute_rates(sums, chain, p) {
            Some(omega) => (
                closed_form::joint_rates(&omega),
                closed_form::hamiltonian_gradient(self, sums, chain, &omega),
            ),
            // M not positive definite (a broken model): q_dot = p, as `velocity` says.
            None => (
                *p,
                closed_form::potential_gradient(self, sums, chain)
                    + closed_form::kinetic_gradient(sums, chain, &closed_form::rates(p)),
            ),
        }
    }
}

impl<const N: usize> MechanicalModel<N, N, 2> for PlanarArm<N> {
    fn kind(&self) -> &'static str {
        "planar-arm"
    }

    fn mass_matrix(&self, q: &Vector<N>) -> Matrix<N, N> {
        closed_form::mass(&LinkSums::new(self), &Chain::new(q))
    }

    fn mass_matrix_dot(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Matrix<N, N> {
        let omega = closed_form::rates(q_dot);
        closed_form::mass_dot(&LinkSums::new(self), &Chain::new(q), &omega)
    }

    fn kinetic_gradient(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Vector<N> {
        let omega = closed_form::rates(q_dot);
        closed_form::kinetic_gradient(&LinkSums::new(self), &Chain::new(q), &omega)
    }

    fn potential(&self, q: &Vector<N>) -> f64 {
        closed_form::potential(self, &LinkSums::new(self), &Chain::new(q))
    }

    fn potential_gradient(&self, q: &Vector<N>) -> Vector<N> {
        closed_form::potential_gradient(self, &LinkSums::new(self), &Chain::new(q))
    }

    fn input_matrix(&self, _q: &Vector<N>) -> Matrix<N, N> {
        Matrix::identity()
    }

    fn end_effector(&self, q: &Vector<N>) -> Vector<2> {
        closed_form::tip(self, &Chain::new(q))
    }

    fn jacobian(&self, q: &Vector<N>) -> Matrix<2, N> {
        closed_form::jacobian(self, &Chain::new(q))
    }

    fn jacobian_dot(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Matrix<2, N> {
        closed_form::jacobian_dot(self, &Chain::new(q), &closed_form::rates(q_dot))
    }

    fn terms(&self, q: &Vector<N>, q_dot: &Vector<N>) -> ModelTerms<N, 2> {
        let (sums, chain, omega) = (
            LinkSums::new(self),
            Chain::new(q),
            closed_form::rates(q_dot),
        );
        let dv_dq = closed_form::potential_gradient(self, &sums, &chain);
        ModelTerms {
            mass: closed_form::mass(&sums, &chain),
            mass_dot: closed_form::mass_dot(&sums, &chain, &omega),
            dh_dq: dv_dq + closed_form::kinetic_gradient(&sums, &chain, &omega),
            dv_dq,
            z: closed_form::tip(self, &chain),
            jac: closed_form::jacobian(self, &chain),
            jac_dot: closed_form::jacobian_dot(self, &chain, &omega),
        }
    }

    fn hamiltonian_gradient(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Vector<N> {
        let (sums, chain) = (LinkSums::new(self), Chain::new(q));
        closed_form::potential_gradient(self, &sums, &chain)
            + closed_form::kinetic_gradient(&sums, &chain, &closed_form::rates(q_dot))
    }

    fn velocity(&self, q: &Vector<N>, p: &Vector<N>) -> Vector<N> {
        let (sums, chain) = (LinkSums::new(self), Chain::new(q));
        closed_form::absolute_rates(&sums, &chain, p).map_or(*p, |w| closed_form::joint_rates(&w))
    }

    /// By the absolute angle rates ([`closed_form::absolute_rates`]): no `M`, one solve.
    fn velocity_and_gradient(&self, q: &Vector<N>, p: &Vector<N>) -> (Vector<N>, Vector<N>) {
        self.velocity_and_gradient_at(&LinkSums::new(self), &Chain::new(q), p)
    }

    /// The links' sines and cosines rotated from `q0`'s ([`Chain::near`]), the link constants
    /// computed once.
    fn velocity_and_gradient_near(
        &self,
        q0: &Vector<N>,
    ) -> impl Fn(&Vector<N>, &Vector<N>) -> (Vector<N>, Vector<N>) + '_ {
        let (sums, base) = (LinkSums::new(self), Chain::new(q0));
        let q0 = *q0;
        #[inline(always)]
        move |q, p| self.velocity_and_gradient_at(&sums, &Chain::near(&base, &q0, q), p)
    }

    fn energy(&self, q: &Vector<N>, q_dot: &Vector<N>) -> f64 {
        let (sums, chain) = (LinkSums::new(self), Chain::new(q));
        closed_form::kinetic_energy(&sums, &chain, &closed_form::rates(q_dot))
            + closed_form::potential(self, &sums, &chain)
    }

    fn outline(&self, q: &Vector<N>, out: &mut [[f64; 2]]) -> usize {
        // Base, then each joint after it, ending at the tip.
        let mut p = self.base;
        let mut gamma = 0.0;
        let mut written = 0;
        for k in 0..=N {
            if written == out.len() {
                break;
            }
            out[written] = p;
            written += 1;
            if k < N {
                gamma += q[k];
                let (sin, cos) = trig::sin_cos(gamma);
                p[0] += self.links[k].length * cos;
                p[1] += self.links[k].length * sin;
            }
        }
        written
    }
}
