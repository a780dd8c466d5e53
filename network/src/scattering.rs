//! The scattering transformation (ST) of paper eqs 25-26 on one side of an edge, and the
//! per-sample algebraic loop between the ST and the coupling (docs/algorithms.md 1.1-1.2).
//!
//! Per dimension `k`, with impedance `b_k > 0` and `sigma` = [`Side::sigma`]:
//!
//! ```text
//! s_out = sigma (tau - b r) / sqrt(2b)        s_in = sigma (tau + b r) / sqrt(2b)
//! r     = (sigma sqrt(2b) s_in - tau) / b     (the virtual output r_js / r_is)
//! ```
//!
//! Side `I`: `s_out = s_ij^+ = (-tau_jsi + b r_js)/sqrt(2b)`, `s_in = s_ij^- = (-tau_jsi - b r_js)/sqrt(2b)`;
//! side `J`: `s_out = s_ji^- = (tau_isj - b r_is)/sqrt(2b)`, `s_in = s_ji^+ = (tau_isj + b r_is)/sqrt(2b)`.
//! Either way `1/2 (|s_out|^2 - |s_in|^2) = -tau^T r` (the power entering the channel, 1.1).

use coop_agents::potentials::{EdgePotential, Quadratic, Scaled};
use coop_agents::{Matrix, Vector};

use crate::scaled_loop::{self, ProfilePiece};
use crate::side::Side;

/// Why a scattering transformation cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ScatteringError {
    #[error("scattering impedance b[{index}] must be finite and > 0, got {value}")]
    BadImpedance { index: usize, value: f64 },
}

/// Scattering transformation with a diagonal impedance `b` (one value per cooperative dimension;
/// units of `tau / r`). Passivity holds for any `b > 0`; `b = A` (matched) removes wave reflection
/// for the quadratic coupling (docs/algorithms.md 1.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scattering<const L: usize> {
    b: Vector<L>,
    sqrt_2b: Vector<L>,
}

/// The solution of the per-sample loop on one side (docs/algorithms.md 1.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopSolution<const L: usize> {
    /// Force on the local agent, `tau_jsi = dV/d(r_hat)` (eq. 31), in r-PBC input units.
    pub tau: Vector<L>,
    /// Virtual copy of the remote output, `r_js` (side I) or `r_is` (side J).
    pub r_virtual: Vector<L>,
    /// The outgoing wave, `s_ij^+` (side I) or `s_ji^-` (side J), sqrt(W) per dimension.
    pub s_out: Vector<L>,
    /// `r_hat = r_virtual - r_i - r*`, the argument of the coupling.
    pub r_hat: Vector<L>,
    /// Newton iterations used (0 for the closed form).
    pub iterations: u32,
    /// Whether the coupling equation `tau = grad V(r_hat)` holds to the solver tolerance. The wave
    /// relations (25)/(26) and the power identity hold exactly in any case: `r_virtual` is always
    /// recomputed from `s_in` and `tau`.
    pub converged: bool,
    /// How many solutions the loop has at this sample: 1 where it is unique by construction
    /// (the quadratic coupling, or Newton without enumeration), all of them for the scaled
    /// coupling ([`crate::scaled_loop`]).
    pub solutions: u8,
    /// Scaled coupling: the piece of the profile the solution taken lies on.
    pub piece: Option<ProfilePiece>,
}

/// Newton iteration limit of [`Scattering::solve`].
pub const MAX_NEWTON_ITERATIONS: u32 = 60;
/// Relative residual tolerance of [`Scattering::solve`].
pub const NEWTON_TOLERANCE: f64 = 1e-13;

impl<const L: usize> Scattering<L> {
    /// ST with impedance `b` per dimension; every entry must be finite and positive.
    pub fn new(b: Vector<L>) -> Result<Self, ScatteringError> {
        for (index, &value) in b.iter().enumerate() {
            if !(value.is_finite() && value > 0.0) {
                return Err(ScatteringError::BadImpedance { index, value });
            }
        }
        Ok(Self {
            b,
            sqrt_2b: b.map(|x| (2.0 * x).sqrt()),
        })
    }

    /// ST with the same impedance in every dimension.
    pub fn uniform(b: f64) -> Result<Self, ScatteringError> {
        Self::new(Vector::<L>::repeat(b))
    }

    /// The impedance `b`.
    pub fn impedance(&self) -> &Vector<L> {
        &self.b
    }

    /// Outgoing wave of `side` for port values `(tau, r)` (eq. 25 `s_ij^+` / eq. 26 `s_ji^-`).
    pub fn outgoing(&self, side: Side, tau: &Vector<L>, r: &Vector<L>) -> Vector<L> {
        let sigma = side.sigma();
        Vector::<L>::from_fn(|k, _| sigma * (tau[k] - self.b[k] * r[k]) / self.sqrt_2b[k])
    }

    /// Incoming wave of `side` consistent with port values `(tau, r)` (eq. 25 `s_ij^-` / eq. 26 `s_ji^+`).
    pub fn incoming(&self, side: Side, tau: &Vector<L>, r: &Vector<L>) -> Vector<L> {
        let sigma = side.sigma();
        Vector::<L>::from_fn(|k, _| sigma * (tau[k] + self.b[k] * r[k]) / self.sqrt_2b[k])
    }

    /// The virtual output `r = (sigma sqrt(2b) s_in - tau) / b` decoded from the incoming wave.
    pub fn virtual_output(&self, side: Side, s_in: &Vector<L>, tau: &Vector<L>) -> Vector<L> {
        let sigma = side.sigma();
        Vector::<L>::from_fn(|k, _| (sigma * self.sqrt_2b[k] * s_in[k] - tau[k]) / self.b[k])
    }

    /// Right-hand side `g` of the loop equation `grad V(x) + B x = g` in `x = r_hat`, with
    /// `g = sigma sqrt(2b) s_in - b (r_i + r*)`.
    pub(crate) fn loop_rhs(
        &self,
        side: Side,
        s_in: &Vector<L>,
        r_i: &Vector<L>,
        r_star: &Vector<L>,
    ) -> Vector<L> {
        let sigma = side.sigma();
        Vector::<L>::from_fn(|k, _| {
            sigma * self.sqrt_2b[k] * s_in[k] - self.b[k] * (r_i[k] + r_star[k])
        })
    }

    /// Assemble the solution from `tau`, recomputing `r_virtual` from `s_in` so (25)/(26) hold exactly.
    fn finish(
        &self,
        side: Side,
        s_in: &Vector<L>,
        tau: Vector<L>,
        r_hat: Vector<L>,
        iterations: u32,
        converged: bool,
    ) -> LoopSolution<L> {
        let r_virtual = self.virtual_output(side, s_in, &tau);
        LoopSolution {
            tau,
            r_virtual,
            s_out: self.outgoing(side, &tau, &r_virtual),
            r_hat,
            iterations,
            converged,
            solutions: 1,
            piece: None,
        }
    }

    /// Closed-form loop solution for the quadratic coupling `tau = A r_hat` with diagonal `A`
    /// (docs/algorithms.md 1.2): `r_hat = g / (A + b)`, so `s_out = rho s_in + ...` with
    /// `rho = (A - b)/(A + b)` on side I.
    pub fn solve_quadratic(
        &self,
        side: Side,
        s_in: &Vector<L>,
        r_i: &Vector<L>,
        r_star: &Vector<L>,
        gain: &Vector<L>,
    ) -> LoopSolution<L> {
        let g = self.loop_rhs(side, s_in, r_i, r_star);
        let r_hat = Vector::<L>::from_fn(|k, _| g[k] / (gain[k] + self.b[k]));
        let tau = r_hat.component_mul(gain);
        self.finish(side, s_in, tau, r_hat, 0, true)
    }

    /// Loop solution for a general coupling `tau = grad V(r_hat)` by safeguarded Newton.
    ///
    /// The loop equation `grad V(x) + B x = g` is the stationarity condition of
    /// `Phi(x) = V(x) + 1/2 x^T B x - g^T x`. With `V >= 0` and `B > 0`, `Phi` is coercive, so a
    /// minimiser (a solution) **always exists**. It is unique when `B + hess V(x) > 0` everywhere,
    /// i.e. when `min_k b_k` exceeds the most negative Hessian eigenvalue of `V` (for [`Scaled`]:
    /// see [`scaled_unique_impedance`]). Otherwise (the scaled potential's concave outer piece with a small b) several
    /// solutions can exist; the iteration minimises `Phi` starting at `warm_start` (the previous
    /// sample's `r_hat`), which keeps the branch continuous in time.
    ///
    /// Safeguards: the Newton direction uses `hess V + B + mu I` with the smallest shift `mu >= 0`
    /// that makes it positive definite (so it always descends on `Phi`), and a backtracking line
    /// search accepts a step only if it lowers `Phi` (Armijo), or, once rounding hides changes of
    /// `Phi`, lowers the residual without raising `Phi`. Whatever the outcome,
    /// the result satisfies (25)/(26) and the power identity exactly; `converged` says whether
    /// `tau = grad V(r_hat)` holds to [`NEWTON_TOLERANCE`] (relative).
    #[allow(clippy::too_many_arguments)]
    pub fn solve<P: EdgePotential<L> + ?Sized>(
        &self,
        side: Side,
        s_in: &Vector<L>,
        r_i: &Vector<L>,
        r_star: &Vector<L>,
        coupling: &P,
        warm_start: Option<&Vector<L>>,
    ) -> LoopSolution<L> {
        let g = self.loop_rhs(side, s_in, r_i, r_star);
        let bmat = Matrix::<L, L>::from_diagonal(&self.b);
        let phi =
            |x: &Vector<L>| coupling.value(x) + 0.5 * x.component_mul(&self.b).dot(x) - g.dot(x);
        let residual = |x: &Vector<L>| coupling.gradient(x) + x.component_mul(&self.b) - g;
        let tolerance_at =
            |x: &Vector<L>| NEWTON_TOLERANCE * (1.0 + g.amax() + x.component_mul(&self.b).amax());

        let mut x = match warm_start {
            Some(w) if w.iter().all(|v| v.is_finite()) => *w,
            _ => g.component_div(&self.b),
        };
        let mut f = residual(&x);
        let mut iterations = 0;
        let mut converged = f.amax() <= tolerance_at(&x);
        while !converged && iterations < MAX_NEWTON_ITERATIONS {
            iterations += 1;
            let jac = coupling.hessian(&x) + bmat;
            let direction = modified_newton_direction(&jac, &f, &self.b);
            let slope = f.dot(&direction);
            let phi_x = phi(&x);
            let phi_slack = 1e-13 * (1.0 + phi_x.abs());
            let f_norm = f.norm();
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..60 {
                let trial = x + direction * alpha;
                let f_trial = residual(&trial);
                let phi_trial = phi(&trial);
                // Armijo on Phi; near the solution Phi differences drown in rounding, so a step
                // that lowers the residual without raising Phi (beyond rounding) is accepted too.
                let armijo = phi_trial <= phi_x + 1e-4 * alpha * slope;
                let polish = phi_trial <= phi_x + phi_slack && f_trial.norm() < f_norm;
                if f_trial.iter().all(|v| v.is_finite()) && (armijo || polish) {
                    x = trial;
                    f = f_trial;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            converged = f.amax() <= tolerance_at(&x);
            if !accepted {
                break;
            }
        }
        let tau = coupling.gradient(&x);
        self.finish(side, s_in, tau, x, iterations, converged)
    }
}

/// Newton direction on the shifted Jacobian `jac + mu I`, with the smallest `mu` (0, then growing
/// tenfold) for which Cholesky succeeds: a descent direction for `Phi` whenever `f != 0`. Falls
/// back to the scaled gradient `-B^{-1} f`.
fn modified_newton_direction<const L: usize>(
    jac: &Matrix<L, L>,
    f: &Vector<L>,
    b: &Vector<L>,
) -> Vector<L> {
    let mut mu = 0.0;
    let base = 1e-6 * (1.0 + jac.diagonal().amax());
    for _ in 0..30 {
        if let Some(ch) = (jac + Matrix::<L, L>::identity() * mu).cholesky() {
            return -ch.solve(f);
        }
        mu = if mu == 0.0 { base } else { mu * 10.0 };
    }
    -f.component_div(b)
}

/// An impedance above which the loop for a [`Scaled`] coupling has a unique solution:
/// `A max(-f'') = A * 3 / (2 R_w (2 R_w - r))` (the most negative second derivative of `f`, at
/// `d = 2 R_w`; the transverse curvature `A k(d)` is never negative).
pub fn scaled_unique_impedance(coupling: &Scaled) -> f64 {
    let p = &coupling.profile;
    coupling.gain * 3.0 / (2.0 * p.r_w * (2.0 * p.r_w - p.r))
}

/// A coupling potential the edge can solve the loop for: the closed form for [`Quadratic`], the
/// safeguarded Newton of [`Scattering::solve`] otherwise (the default method).
pub trait CouplingSolve<const L: usize>: EdgePotential<L> {
    /// Solve the loop of `side` (see [`Scattering::solve`]).
    fn solve_loop(
        &self,
        st: &Scattering<L>,
        side: Side,
        s_in: &Vector<L>,
        r_i: &Vector<L>,
        r_star: &Vector<L>,
        warm_start: Option<&Vector<L>>,
    ) -> LoopSolution<L> {
        st.solve(side, s_in, r_i, r_star, self, warm_start)
    }
}

impl<const L: usize> CouplingSolve<L> for Quadratic<L> {
    fn solve_loop(
        &self,
        st: &Scattering<L>,
        side: Side,
        s_in: &Vector<L>,
        r_i: &Vector<L>,
        r_star: &Vector<L>,
        _warm_start: Option<&Vector<L>>,
    ) -> LoopSolution<L> {
        st.solve_quadratic(side, s_in, r_i, r_star, &self.gain)
    }
}

/// The scaled coupling: every solution of the loop is enumerated ([`scaled_loop::solutions`]),
/// the stable one with the smallest `|r_hat|` is taken (docs/algorithms.md 1.2: the branch that
/// connects to consensus) and polished by [`Scattering::solve`] from there. The warm start is
/// used only when the enumeration has nothing (non-finite input).
impl<const L: usize> CouplingSolve<L> for Scaled {
    fn solve_loop(
        &self,
        st: &Scattering<L>,
        side: Side,
        s_in: &Vector<L>,
        r_i: &Vector<L>,
        r_star: &Vector<L>,
        warm_start: Option<&Vector<L>>,
    ) -> LoopSolution<L> {
        let g = st.loop_rhs(side, s_in, r_i, r_star);
        let all = scaled_loop::solutions(self, st.impedance(), &g);
        let start = all.chosen();
        let mut solution = st.solve(side, s_in, r_i, r_star, self, start.as_ref().or(warm_start));
        solution.solutions = all.len().max(1) as u8;
        solution.piece = Some(ProfilePiece::at(
            solution.r_hat.norm(),
            self.profile.r,
            self.profile.r_w,
        ));
        solution
    }
}

/// The couplings a scenario can choose, as one type (so an edge need not be generic over it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coupling<const L: usize> {
    Quadratic(Quadratic<L>),
    Scaled(Scaled),
}

impl<const L: usize> EdgePotential<L> for Coupling<L> {
    fn value(&self, e: &Vector<L>) -> f64 {
        match self {
            Coupling::Quadratic(p) => p.value(e),
            Coupling::Scaled(p) => EdgePotential::<L>::value(p, e),
        }
    }
    fn gradient(&self, e: &Vector<L>) -> Vector<L> {
        match self {
            Coupling::Quadratic(p) => p.gradient(e),
            Coupling::Scaled(p) => p.gradient(e),
        }
    }
    fn hessian(&self, e: &Vector<L>) -> Matrix<L, L> {
        match self {
            Coupling::Quadratic(p) => p.hessian(e),
            Coupling::Scaled(p) => p.hessian(e),
        }
    }
}

impl<const L: usize> CouplingSolve<L> for Coupling<L> {
    fn solve_loop(
        &self,
        st: &Scattering<L>,
        side: Side,
        s_in: &Vector<L>,
        r_i: &Vector<L>,
        r_star: &Vector<L>,
        warm_start: Option<&Vector<L>>,
    ) -> LoopSolution<L> {
        match self {
            Coupling::Quadratic(p) => p.solve_loop(st, side, s_in, r_i, r_star, warm_start),
            Coupling::Scaled(p) => p.solve_loop(st, side, s_in, r_i, r_star, warm_start),
        }
    }
}
