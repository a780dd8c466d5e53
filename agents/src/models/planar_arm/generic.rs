//! The planar arm's terms by the generic path: every point of interest (a centre of mass or the
//! tip) is `P = base + sum_j c_j e(gamma_j)` with `e(a) = (cos a, sin a)` and fixed weights `c_j`,
//! and every term is assembled from the Jacobians of those points, `M = sum_k m_k Jv_k^T Jv_k +
//! I_k Jw_k^T Jw_k` (Section 6, erratum 8: the right factor is not transposed).
//!
//! [`PlanarArm`] evaluates the same terms in closed form (`closed_form.rs`); this path is kept
//! as the independent reference the closed form is tested against.

use super::PlanarArm;
use crate::model::{Matrix, MechanicalModel, Vector};

/// A [`PlanarArm`] whose terms come from the generic chain-point path (slower; for tests).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GenericPlanarArm<const N: usize>(pub PlanarArm<N>);

/// A point fixed on the chain: `P(q) = base + sum_j c_j e(gamma_j)`.
struct ChainPoint<const N: usize> {
    c: [f64; N],
}

/// Sines, cosines and absolute angle rates of the links at one state.
struct Angles<const N: usize> {
    cos: [f64; N],
    sin: [f64; N],
    rate: [f64; N],
}

impl<const N: usize> Angles<N> {
    fn new(q: &Vector<N>, q_dot: &Vector<N>) -> Self {
        let (mut cos, mut sin, mut rate) = ([0.0; N], [0.0; N], [0.0; N]);
        let (mut gamma, mut gamma_dot) = (0.0, 0.0);
        for k in 0..N {
            gamma += q[k];
            gamma_dot += q_dot[k];
            cos[k] = gamma.cos();
            sin[k] = gamma.sin();
            rate[k] = gamma_dot;
        }
        Self { cos, sin, rate }
    }
}

impl<const N: usize> ChainPoint<N> {
    /// Offset of the point from the base.
    fn position(&self, a: &Angles<N>) -> [f64; 2] {
        let mut p = [0.0; 2];
        for j in 0..N {
            p[0] += self.c[j] * a.cos[j];
            p[1] += self.c[j] * a.sin[j];
        }
        p
    }

    /// Jacobian `dP/dq` (2 x N): column i is `sum_{j >= i} c_j e_perp(gamma_j)`.
    fn jacobian(&self, a: &Angles<N>) -> Matrix<2, N> {
        let mut jac = Matrix::<2, N>::zeros();
        let (mut sx, mut sy) = (0.0, 0.0);
        for i in (0..N).rev() {
            sx -= self.c[i] * a.sin[i];
            sy += self.c[i] * a.cos[i];
            jac[(0, i)] = sx;
            jac[(1, i)] = sy;
        }
        jac
    }

    /// `dJ/dt` along the rates: column i is `-sum_{j >= i} c_j e(gamma_j) gamma_dot_j`.
    fn jacobian_dot(&self, a: &Angles<N>) -> Matrix<2, N> {
        let mut jd = Matrix::<2, N>::zeros();
        let (mut sx, mut sy) = (0.0, 0.0);
        for i in (0..N).rev() {
            sx -= self.c[i] * a.cos[i] * a.rate[i];
            sy -= self.c[i] * a.sin[i] * a.rate[i];
            jd[(0, i)] = sx;
            jd[(1, i)] = sy;
        }
        jd
    }

    /// `dv/dq_p` at fixed `q_dot`, for all p (column p): `-sum_{j >= p} c_j e(gamma_j) gamma_dot_j`.
    /// It equals `dJ/dt` column by column, because `gamma_j` depends on `q_p` exactly when `p <= j`.
    fn velocity_partials(&self, a: &Angles<N>) -> Matrix<2, N> {
        self.jacobian_dot(a)
    }
}

impl<const N: usize> GenericPlanarArm<N> {
    /// Centre of mass of link k.
    fn centre_of_mass(&self, k: usize) -> ChainPoint<N> {
        let mut c = [0.0; N];
        for (j, cj) in c.iter_mut().enumerate().take(k) {
            *cj = self.0.links[j].length;
        }
        c[k] = 0.5 * self.0.links[k].length;
        ChainPoint { c }
    }

    fn tip(&self) -> ChainPoint<N> {
        let mut c = [0.0; N];
        for (j, cj) in c.iter_mut().enumerate() {
            *cj = self.0.links[j].length;
        }
        ChainPoint { c }
    }

    /// `M(q) = sum_k m_k Jv_k^T Jv_k + I_k Jw_k^T Jw_k`, with `Jw_k = [1 .. 1 (k+1 times) 0 ..]`.
    fn inertia_at(&self, a: &Angles<N>) -> Matrix<N, N> {
        let mut m = Matrix::<N, N>::zeros();
        for k in 0..N {
            let jv = self.centre_of_mass(k).jacobian(a);
            m += jv.transpose() * jv * self.0.links[k].mass;
            for i in 0..=k {
                for j in 0..=k {
                    m[(i, j)] += self.0.links[k].inertia;
                }
            }
        }
        m
    }
}

impl<const N: usize> MechanicalModel<N, N, 2> for GenericPlanarArm<N> {
    fn kind(&self) -> &'static str {
        "planar-arm-generic"
    }

    fn mass_matrix(&self, q: &Vector<N>) -> Matrix<N, N> {
        self.inertia_at(&Angles::new(q, &Vector::zeros()))
    }

    fn mass_matrix_dot(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Matrix<N, N> {
        // d/dt (Jv^T Jv) = Jv_dot^T Jv + Jv^T Jv_dot; the angular part is constant.
        let a = Angles::new(q, q_dot);
        let mut md = Matrix::<N, N>::zeros();
        for k in 0..N {
            let point = self.centre_of_mass(k);
            let (jv, jvd) = (point.jacobian(&a), point.jacobian_dot(&a));
            let sym = jvd.transpose() * jv;
            md += (sym + sym.transpose()) * self.0.links[k].mass;
        }
        md
    }

    fn kinetic_gradient(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Vector<N> {
        // -1/2 q_dot^T dM/dq_p q_dot = -sum_k m_k v_k^T dv_k/dq_p  (kinetic energy 1/2 sum m v^2 + ...).
        let a = Angles::new(q, q_dot);
        let mut g = Vector::<N>::zeros();
        for k in 0..N {
            let point = self.centre_of_mass(k);
            let v = point.jacobian(&a) * q_dot;
            let dv = point.velocity_partials(&a);
            g -= dv.transpose() * v * self.0.links[k].mass;
        }
        g
    }

    fn potential(&self, q: &Vector<N>) -> f64 {
        let a = Angles::new(q, &Vector::zeros());
        (0..N)
            .map(|k| {
                let y = self.0.base[1] + self.centre_of_mass(k).position(&a)[1];
                self.0.gravity * self.0.links[k].mass * y
            })
            .sum()
    }

    fn potential_gradient(&self, q: &Vector<N>) -> Vector<N> {
        let a = Angles::new(q, &Vector::zeros());
        let mut g = Vector::<N>::zeros();
        for k in 0..N {
            let jv = self.centre_of_mass(k).jacobian(&a);
            g += jv.row(1).transpose() * (self.0.gravity * self.0.links[k].mass);
        }
        g
    }

    fn input_matrix(&self, _q: &Vector<N>) -> Matrix<N, N> {
        Matrix::identity()
    }

    fn end_effector(&self, q: &Vector<N>) -> Vector<2> {
        let p = self.tip().position(&Angles::new(q, &Vector::zeros()));
        Vector::<2>::new(self.0.base[0] + p[0], self.0.base[1] + p[1])
    }

    fn jacobian(&self, q: &Vector<N>) -> Matrix<2, N> {
        self.tip().jacobian(&Angles::new(q, &Vector::zeros()))
    }

    fn jacobian_dot(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Matrix<2, N> {
        self.tip().jacobian_dot(&Angles::new(q, q_dot))
    }
}
