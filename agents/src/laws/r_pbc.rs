//! Cooperative r-passivity-based control (paper Section 5, Theorems 3, 4 and 6).
//!
//! Output `r = z_dot + lambda z` (eq. 29). With `K_z = J((lambda + gamma) I - M^-1 M') + J'` (33):
//!
//! ```text
//! Thm 6 (50, corrected):  tau = dH/dq + M J^+ ( Mz^-1 tau_c - K_z q' - 1/2 Mz^-1 Mz' r - gamma (Mz^-1 - I) z' )
//! Thm 3 (32):             the same with Mz = I:  tau = dH/dq + M J^+ (tau_c - K_z q')
//! Thm 4 (41, 42):         minus  M J_perp ( xi dVp/dq + K_v q' + J_perp' w ),
//!                         K_v = d2Vp/dq2 + xi I - M^-1 M',  w = q' + dVp/dq,  e_s = J_perp w
//! ```
//!
//! Closed loop: `Mz r' + 1/2 Mz' r + gamma z' = tau_c`, r-passive with storage
//! `U = 1/2 r^T Mz r + 1/2 gamma lambda z^T z` and dissipation `S = gamma |z'|^2` (eqs 34, 51):
//! `U' + S = tau_c^T r`. Under Thm 4, `|e_s|` decays as `exp(-xi t)` (eq. 44).
//!
//! The paper prints `-1/2 Mz Mz' r` in (50) (erratum 7); that breaks the passivity identity for a
//! time-varying `Mz`. [`Theorem6Form::AsPrinted`] keeps it only so a test can show the difference.

use super::pseudo_inverse::{RightPseudoInverse, SingularityGuard};
use super::subtask::SubtaskPotential;
use crate::linalg::SpdFactor;
use crate::model::{Matrix, MechanicalModel, Vector};

/// Desired cooperative inertia `Mz(t) > 0` of Theorem 6.
pub trait CooperativeInertia<const L: usize> {
    /// `(Mz, dMz/dt, Mz^-1)` at time `t_s`.
    fn at(&self, t_s: f64) -> (Matrix<L, L>, Matrix<L, L>, Matrix<L, L>);
}

/// Constant `Mz` (Section 7: `Mz = 0.015 I_2` for the Panda); `Mz = I` gives Theorem 3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantInertia<const L: usize> {
    mz: Matrix<L, L>,
    mz_inv: Matrix<L, L>,
}

impl<const L: usize> ConstantInertia<L> {
    /// `Mz = I`: Theorem 3's point-mass cooperative dynamics.
    pub fn identity() -> Self {
        Self {
            mz: Matrix::identity(),
            mz_inv: Matrix::identity(),
        }
    }
    /// `Mz`, if symmetric positive definite.
    pub fn new(mz: Matrix<L, L>) -> Option<Self> {
        if (mz - mz.transpose()).amax() > 1e-12 * mz.amax().max(1.0) {
            return None;
        }
        let mz_inv = mz.cholesky()?.inverse();
        Some(Self { mz, mz_inv })
    }
    pub fn matrix(&self) -> &Matrix<L, L> {
        &self.mz
    }
}

impl<const L: usize> CooperativeInertia<L> for ConstantInertia<L> {
    fn at(&self, _t_s: f64) -> (Matrix<L, L>, Matrix<L, L>, Matrix<L, L>) {
        (self.mz, Matrix::zeros(), self.mz_inv)
    }
}

/// Which form of eq. 50 to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Theorem6Form {
    /// `-1/2 Mz^-1 Mz' r` (docs/algorithms.md 5.3, verified).
    #[default]
    Corrected,
    /// `-1/2 Mz Mz' r` as printed; not passive for time-varying `Mz`. For tests only.
    AsPrinted,
}

/// Null-space damping and subtask of Theorem 4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NullSpace<Vp> {
    /// Convergence rate xi > 0 of the subtask error (1/s).
    pub xi: f64,
    /// Subtask potential `V_p`.
    pub subtask: Vp,
}

/// The r-PBC law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RPbc<Mz, Vp> {
    /// lambda > 0 of the output r = z' + lambda z (1/s).
    pub lambda: f64,
    /// Cooperative damping gamma > 0 (1/s).
    pub gamma: f64,
    pub inertia: Mz,
    /// `None`: Theorem 3/6 only (the null space is left undamped).
    pub null_space: Option<NullSpace<Vp>>,
    pub guard: SingularityGuard,
    pub form: Theorem6Form,
}

/// What one step computes before the cooperative input is known.
#[derive(Clone, Copy, Debug)]
pub struct RPbcPrepared<const N: usize, const L: usize> {
    pub q: Vector<N>,
    pub q_dot: Vector<N>,
    pub z: Vector<L>,
    pub z_dot: Vector<L>,
    /// Output r = z' + lambda z (eq. 29).
    pub r: Vector<L>,
    jac: Matrix<L, N>,
    jac_dot: Matrix<L, N>,
    mass: Matrix<N, N>,
    /// `M^-1 M' q'` (rad/s^2).
    m_inv_m_dot_q_dot: Vector<N>,
    dh_dq: Vector<N>,
    pinv: RightPseudoInverse<L, N>,
}

impl<const N: usize, const L: usize> RPbcPrepared<N, L> {
    /// The output sent into the scattering transformation.
    pub fn output(&self) -> Vector<L> {
        self.r
    }
    /// True when the pseudo-inverse was damped (near a singularity) this step.
    pub fn singular(&self) -> bool {
        self.pinv.damped
    }
}

/// Result of one r-PBC step.
#[derive(Clone, Copy, Debug)]
pub struct RPbcStep<const N: usize> {
    pub tau: Vector<N>,
    /// Storage U (eqs 34, 51).
    pub storage: f64,
    /// Dissipation rate S = gamma |z'|^2.
    pub dissipation: f64,
    /// Subspace tracking error e_s = J_perp w (eq. 40); zero without a null-space term.
    pub e_s: Vector<N>,
    /// Damped least squares used.
    pub singular: bool,
}

impl<Mz, Vp> RPbc<Mz, Vp> {
    /// Step 1: measure; computes z, r and the model terms.
    pub fn prepare<const N: usize, const L: usize, Mo>(
        &self,
        model: &Mo,
        q: &Vector<N>,
        q_dot: &Vector<N>,
    ) -> RPbcPrepared<N, L>
    where
        Mo: MechanicalModel<N, N, L>,
    {
        // Every model term at once (one pass of the Panda's recursive dynamics).
        let t = model.terms(q, q_dot);
        let (jac, mass, z) = (t.jac, t.mass, t.z);
        // K_z (33) and K_v (42) enter the law only through K q': one solve for M^-1 M' q'.
        let m_inv_m_dot_q_dot =
            SpdFactor::new(&mass).map_or(Vector::zeros(), |f| f.solve(&(t.mass_dot * q_dot)));
        let z_dot = jac * q_dot;
        RPbcPrepared {
            q: *q,
            q_dot: *q_dot,
            z,
            z_dot,
            r: z_dot + z * self.lambda,
            jac,
            jac_dot: t.jac_dot,
            mass,
            m_inv_m_dot_q_dot,
            dh_dq: t.dh_dq,
            pinv: RightPseudoInverse::new(&jac, &self.guard),
        }
    }

    /// Step 2: the law (50)/(32), plus (41) with a null-space term, for cooperative input `tau_c`.
    pub fn torque<const N: usize, const L: usize>(
        &self,
        s: &RPbcPrepared<N, L>,
        tau_c: &Vector<L>,
        t_s: f64,
    ) -> RPbcStep<N>
    where
        Mz: CooperativeInertia<L>,
        Vp: SubtaskPotential<N>,
    {
        // Products with vectors only: K_z q' (33) = (lambda + gamma) z' - J M^-1 M' q' + J' q'.
        let m_inv_m_dot_q_dot = &s.m_inv_m_dot_q_dot;
        let k_z_q_dot =
            s.z_dot * (self.lambda + self.gamma) - s.jac * m_inv_m_dot_q_dot + s.jac_dot * s.q_dot;
        let (mz, mz_dot, mz_inv) = self.inertia.at(t_s);
        let inertia_rate = match self.form {
            Theorem6Form::Corrected => mz_inv * mz_dot * s.r * 0.5,
            Theorem6Form::AsPrinted => mz * mz_dot * s.r * 0.5,
        };
        let v = mz_inv * tau_c
            - k_z_q_dot
            - inertia_rate
            - (mz_inv - Matrix::<L, L>::identity()) * s.z_dot * self.gamma;
        let mut tau = s.dh_dq + s.mass * s.pinv.apply(&v);
        let mut e_s = Vector::<N>::zeros();
        if let Some(ns) = &self.null_space {
            let dvp = ns.subtask.gradient(&s.q);
            // w (40), and K_v q' (42) = d2Vp/dq2 q' + xi q' - M^-1 M' q'.
            let w = s.q_dot + dvp;
            let k_v_q_dot =
                ns.subtask.hessian(&s.q) * s.q_dot + s.q_dot * ns.xi - m_inv_m_dot_q_dot;
            let u =
                dvp * ns.xi + k_v_q_dot + s.pinv.null_projector_dot_times(&s.jac, &s.jac_dot, &w);
            tau -= s.mass * s.pinv.null_project(&s.jac, &u); // (41)
            e_s = s.pinv.null_project(&s.jac, &w);
        }
        RPbcStep {
            tau,
            storage: 0.5 * s.r.dot(&(mz * s.r))
                + 0.5 * self.gamma * self.lambda * s.z.norm_squared(),
            dissipation: self.gamma * s.z_dot.norm_squared(),
            e_s,
            singular: s.pinv.damped,
        }
    }
}
