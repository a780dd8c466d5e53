//! Cooperative IDA-PBC (paper Section 4, Theorem 1, eqs 19-20).
//!
//! ```text
//! tau_i = F^+ ( dH/dq - Md M^-1 dHd_i/dq + J2 Md^-1 p ) - Kv y_d,        (19)
//! Hd_i  = 1/2 p^T Md^-1 p + Vs + Vc,   dHd_i/dq = d/dq(1/2 p^T Md^-1 p) + dVs/dq + J^T dVc/dz_i   (20, 13)
//! y_d   = F^T Md^-1 p                                                    (9b with erratum 2)
//! ```
//!
//! A single-agent solution (`Md`, `J2`, `Vs`, `Kv`) satisfying the matching conditions (10), (14)
//! and Assumption 1 is an [`IdaPbcSolution`]. The cooperative input is `dVc/dz_i`, the gradient
//! of the network potential (eq. 24) with respect to this agent's coordinates.

use super::subtask::{NoSubtask, SubtaskPotential};
use crate::model::{Matrix, MechanicalModel, ModelTerms, Vector};

/// A single-agent IDA-PBC solution for model `Mo`.
pub trait IdaPbcSolution<
    const N: usize,
    const M: usize,
    const L: usize,
    Mo: MechanicalModel<N, M, L>,
>
{
    /// Desired inertia `Md(q) = Md^T > 0`.
    fn desired_inertia(&self, model: &Mo, q: &Vector<N>) -> Matrix<N, N>;
    /// `d/dq (1/2 p^T Md^-1 p)` at fixed `p`.
    fn desired_kinetic_gradient(&self, model: &Mo, q: &Vector<N>, p: &Vector<N>) -> Vector<N>;
    /// Gyroscopic term `J2(q, p) = -J2^T`.
    fn gyroscopic(&self, q: &Vector<N>, p: &Vector<N>) -> Matrix<N, N>;
    /// Local potential `Vs(q)` (J).
    fn local_potential(&self, q: &Vector<N>) -> f64;
    fn local_potential_gradient(&self, q: &Vector<N>) -> Vector<N>;
    /// Damping injection `Kv > 0` (m x m).
    fn damping(&self) -> Matrix<M, M>;
    /// Left pseudo-inverse `F^+ = (F^T F)^-1 F^T` (notation section; correct for a tall F).
    fn input_pseudo_inverse(&self, model: &Mo, q: &Vector<N>) -> Matrix<M, N>;
    /// `true` when `Md = M` and `J2 = 0`: the kinetic terms of (19) cancel exactly.
    fn is_gravity_compensation(&self) -> bool {
        false
    }
}

/// Quantities of one step computed before the cooperative input is known.
#[derive(Clone, Copy, Debug)]
pub struct IdaPrepared<const N: usize, const M: usize, const L: usize> {
    pub q: Vector<N>,
    pub q_dot: Vector<N>,
    /// Momenta `p = M q_dot`.
    pub p: Vector<N>,
    pub z: Vector<L>,
    pub z_dot: Vector<L>,
    /// The model's terms at `(q, q_dot)`, reused by [`IdaPbc::torque`].
    terms: ModelTerms<N, L>,
}

impl<const N: usize, const M: usize, const L: usize> IdaPrepared<N, M, L> {
    /// The transmitted output: `z_i` (Section 4.2, "communicating these variables").
    pub fn output(&self) -> Vector<L> {
        self.z
    }
}

/// Result of one IDA-PBC step.
#[derive(Clone, Copy, Debug)]
pub struct IdaStep<const M: usize> {
    pub tau: Vector<M>,
    /// Local part of the closed-loop energy, `1/2 p^T Md^-1 p + Vs` (J); the network adds Vc.
    pub hd_local: f64,
    /// Passive output `y_d = F^T Md^-1 p`.
    pub y_d: Vector<M>,
}

/// The cooperative IDA-PBC law with solution `S`.
#[derive(Clone, Copy, Debug)]
pub struct IdaPbc<S> {
    pub solution: S,
}

impl<S> IdaPbc<S> {
    pub fn new(solution: S) -> Self {
        Self { solution }
    }

    /// Step 1: measure. Computes `z`, `z_dot` and `p`, and every model term the torque needs in
    /// one [`MechanicalModel::terms`] call (one pass of a model's kinematics).
    pub fn prepare<const N: usize, const M: usize, const L: usize, Mo>(
        &self,
        model: &Mo,
        q: &Vector<N>,
        q_dot: &Vector<N>,
    ) -> IdaPrepared<N, M, L>
    where
        Mo: MechanicalModel<N, M, L>,
    {
        let terms = model.terms(q, q_dot);
        IdaPrepared {
            q: *q,
            q_dot: *q_dot,
            p: terms.mass * q_dot,
            z: terms.z,
            z_dot: terms.jac * q_dot,
            terms,
        }
    }

    /// Step 2: eq. (19) with the cooperative gradient `dvc_dz = dVc/dz_i`.
    pub fn torque<const N: usize, const M: usize, const L: usize, Mo>(
        &self,
        model: &Mo,
        prepared: &IdaPrepared<N, M, L>,
        dvc_dz: &Vector<L>,
    ) -> IdaStep<M>
    where
        Mo: MechanicalModel<N, M, L>,
        S: IdaPbcSolution<N, M, L, Mo>,
    {
        let (q, q_dot, p) = (&prepared.q, &prepared.q_dot, &prepared.p);
        let sol = &self.solution;
        let f_pinv = sol.input_pseudo_inverse(model, q);
        let f = model.input_matrix(q);
        let terms = &prepared.terms;
        let coop = terms.jac.transpose() * dvc_dz;
        let dvs = sol.local_potential_gradient(q);
        if sol.is_gravity_compensation() {
            // Md = M, J2 = 0: tau = F^+ (dV/dq - dVs/dq - J^T dVc/dz) - Kv F^T q_dot.
            let y_d = f.transpose() * q_dot;
            let tau = f_pinv * (terms.dv_dq - dvs - coop) - sol.damping() * y_d;
            let hd_local = 0.5 * q_dot.dot(p) + sol.local_potential(q);
            return IdaStep { tau, hd_local, y_d };
        }
        let md = sol.desired_inertia(model, q);
        // Md > 0 near the equilibrium is part of the solution's contract; outside it the safe
        // answer is no shaped term at all, only the damping on the plain output.
        let Some(md_chol) = md.cholesky() else {
            let y_d = f.transpose() * q_dot;
            return IdaStep {
                tau: -(sol.damping() * y_d),
                hd_local: f64::NAN,
                y_d,
            };
        };
        let u = md_chol.solve(p); // Md^-1 p
        let dhd = sol.desired_kinetic_gradient(model, q, p) + dvs + coop;
        let m_inv_dhd = terms.mass.cholesky().map(|c| c.solve(&dhd)).unwrap_or(dhd);
        let x = terms.dh_dq - md * m_inv_dhd + sol.gyroscopic(q, p) * u;
        let y_d = f.transpose() * u;
        let tau = f_pinv * x - sol.damping() * y_d;
        IdaStep {
            tau,
            hd_local: 0.5 * p.dot(&u) + sol.local_potential(q),
            y_d,
        }
    }
}

/// Gravity compensation for a fully actuated agent: `Md = M`, `J2 = 0`, damping `Kv`
/// (Section 6: `Kv = 5 I_3`) and a local potential `Vs` (eq. 12; none by default, Section 7 holds
/// the Panda's flange height with one). The law reduces to
/// `tau = dV/dq - dVs/dq - J^T dVc/dz - Kv q_dot` (docs/algorithms.md 4.3, last paragraph).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GravityCompensation<const N: usize, Vs = NoSubtask> {
    /// Diagonal of `Kv` (N m s / rad).
    pub damping: Vector<N>,
    /// Local potential `Vs(q)`.
    pub local: Vs,
}

impl<const N: usize> GravityCompensation<N> {
    /// `Vs = 0`.
    pub fn new(damping: Vector<N>) -> Self {
        Self {
            damping,
            local: NoSubtask,
        }
    }
}

impl<const N: usize, const L: usize, Mo: MechanicalModel<N, N, L>, Vs: SubtaskPotential<N>>
    IdaPbcSolution<N, N, L, Mo> for GravityCompensation<N, Vs>
{
    fn desired_inertia(&self, model: &Mo, q: &Vector<N>) -> Matrix<N, N> {
        model.mass_matrix(q)
    }
    fn desired_kinetic_gradient(&self, model: &Mo, q: &Vector<N>, p: &Vector<N>) -> Vector<N> {
        let q_dot = model
            .mass_matrix(q)
            .cholesky()
            .map(|c| c.solve(p))
            .unwrap_or(*p);
        model.kinetic_gradient(q, &q_dot)
    }
    fn gyroscopic(&self, _q: &Vector<N>, _p: &Vector<N>) -> Matrix<N, N> {
        Matrix::zeros()
    }
    fn local_potential(&self, q: &Vector<N>) -> f64 {
        self.local.value(q)
    }
    fn local_potential_gradient(&self, q: &Vector<N>) -> Vector<N> {
        self.local.gradient(q)
    }
    fn damping(&self) -> Matrix<N, N> {
        Matrix::from_diagonal(&self.damping)
    }
    fn input_pseudo_inverse(&self, _model: &Mo, _q: &Vector<N>) -> Matrix<N, N> {
        Matrix::identity()
    }
    fn is_gravity_compensation(&self) -> bool {
        true
    }
}

/// Which vector the UAV's gyroscopic term uses in `J_1` (erratum 10).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UavJ2 {
    /// `J_1 = p^T Md^-1 [+2 eps cos q3, 2 eps sin q3, 1]^T`: satisfies kinetic matching (10).
    Corrected,
    /// `J_1 = p^T Md^-1 [-2 eps cos q3, 2 eps sin q3, 1]^T` as printed; violates (10). Kept only to
    /// show the erratum in tests.
    AsPrinted,
}

/// The PVTOL IDA-PBC solution of Acosta et al. as printed in Section 6 (docs/algorithms.md 4.2):
///
/// ```text
/// Md(q3) = [ k1 eps c^2 + k3, k1 eps c s, k1 c ; k1 eps c s, -k1 eps c^2 + k3, k1 s ; k1 c, k1 s, k2 ]
/// Vs(q3) = g / (k1 - eps k2) (1 - cos q3)
/// J2     = -(k1 G / 2) [ 0 a b ; -a 0 cc ; -b -cc 0 ],  u = Md^-1 p,
///          a = u^T [2 eps c, 2 eps s, 1] (corrected sign), b = u_2, cc = -u_1,  G = k1 - eps k2
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UavSolution {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    /// epsilon of the model (m).
    pub epsilon: f64,
    /// g of the model (m/s^2).
    pub gravity: f64,
    /// Diagonal of `Kv` (2 x 2).
    pub damping: Vector<2>,
    pub j2: UavJ2,
}

impl UavSolution {
    /// `G = k1 - eps k2`, which must be positive.
    pub fn g_gain(&self) -> f64 {
        self.k1 - self.epsilon * self.k2
    }

    pub fn md(&self, q3: f64) -> Matrix<3, 3> {
        let (c, s, e, k1, k2, k3) = (q3.cos(), q3.sin(), self.epsilon, self.k1, self.k2, self.k3);
        Matrix::<3, 3>::new(
            k1 * e * c * c + k3,
            k1 * e * c * s,
            k1 * c,
            k1 * e * c * s,
            -k1 * e * c * c + k3,
            k1 * s,
            k1 * c,
            k1 * s,
            k2,
        )
    }

    /// `dMd/dq3`.
    pub fn md_derivative(&self, q3: f64) -> Matrix<3, 3> {
        let (c, s, e, k1) = (q3.cos(), q3.sin(), self.epsilon, self.k1);
        let c2 = c * c - s * s;
        Matrix::<3, 3>::new(
            -2.0 * k1 * e * c * s,
            k1 * e * c2,
            -k1 * s,
            k1 * e * c2,
            2.0 * k1 * e * c * s,
            k1 * c,
            -k1 * s,
            k1 * c,
            0.0,
        )
    }
}

impl<Mo: MechanicalModel<3, 2, 2>> IdaPbcSolution<3, 2, 2, Mo> for UavSolution {
    fn desired_inertia(&self, _model: &Mo, q: &Vector<3>) -> Matrix<3, 3> {
        self.md(q[2])
    }
    fn desired_kinetic_gradient(&self, _model: &Mo, q: &Vector<3>, p: &Vector<3>) -> Vector<3> {
        // d/dq3 (1/2 p^T Md^-1 p) = -1/2 u^T (dMd/dq3) u with u = Md^-1 p.
        let u = self.md(q[2]).cholesky().map(|c| c.solve(p)).unwrap_or(*p);
        Vector::<3>::new(0.0, 0.0, -0.5 * u.dot(&(self.md_derivative(q[2]) * u)))
    }
    fn gyroscopic(&self, q: &Vector<3>, p: &Vector<3>) -> Matrix<3, 3> {
        let (c, s, e) = (q[2].cos(), q[2].sin(), self.epsilon);
        let u = self.md(q[2]).cholesky().map(|ch| ch.solve(p)).unwrap_or(*p);
        let sign = match self.j2 {
            UavJ2::Corrected => 1.0,
            UavJ2::AsPrinted => -1.0,
        };
        let a = u.dot(&Vector::<3>::new(sign * 2.0 * e * c, 2.0 * e * s, 1.0));
        let b = u[1];
        let cc = -u[0];
        let scale = -self.k1 * self.g_gain() / 2.0;
        Matrix::<3, 3>::new(0.0, a, b, -a, 0.0, cc, -b, -cc, 0.0) * scale
    }
    fn local_potential(&self, q: &Vector<3>) -> f64 {
        self.gravity / self.g_gain() * (1.0 - q[2].cos())
    }
    fn local_potential_gradient(&self, q: &Vector<3>) -> Vector<3> {
        Vector::<3>::new(0.0, 0.0, self.gravity / self.g_gain() * q[2].sin())
    }
    fn damping(&self) -> Matrix<2, 2> {
        Matrix::from_diagonal(&self.damping)
    }
    fn input_pseudo_inverse(&self, model: &Mo, q: &Vector<3>) -> Matrix<2, 3> {
        let f = model.input_matrix(q);
        (f.transpose() * f)
            .try_inverse()
            .map(|inv| inv * f.transpose())
            .unwrap_or_else(Matrix::zeros)
    }
}
