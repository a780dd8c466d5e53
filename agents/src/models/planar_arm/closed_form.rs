//! The planar arm's terms in closed form from the link parameters (docs/algorithms.md 5.5 for
//! N = 3), for any N, with no allocation and one sine and cosine per link and evaluation.
//!
//! With absolute angles `gamma_j`, rates `omega_j = q_dot_1 + ... + q_dot_j` and
//! `e(a) = (cos a, sin a)`, the centre of mass of link k is `base + sum_j c^k_j e(gamma_j)` with
//! `c^k_j = l_j` (j < k), `l_k / 2` (j = k), 0 (j > k). Then
//!
//! ```text
//! T      = 1/2 sum_jl a_jl cos(gamma_j - gamma_l) omega_j omega_l + 1/2 sum_k I_k omega_k^2
//! a_jl   = sum_{k >= max(j,l)} m_k c^k_j c^k_l
//!        = l_j l_l mu_l (j < l),   l_j^2 (m_j / 4 + sum_{k > j} m_k) (j = l)
//! mu_j   = m_j / 2 + sum_{k > j} m_k,    b_j = l_j mu_j = sum_k m_k c^k_j
//! M_ab   = sum_{j >= a} sum_{l >= b} a_jl cos(gamma_j - gamma_l) + sum_{k >= max(a,b)} I_k
//! dM/dt  : the same double suffix sum of -a_jl sin(gamma_j - gamma_l) (omega_j - omega_l)
//! -dT/dq_p (the kinetic part of dH/dq at fixed p)
//!        = sum_{r >= p} omega_r sum_l a_rl sin(gamma_r - gamma_l) omega_l
//! V      = g (base_y sum_k m_k + sum_j b_j sin gamma_j),  dV/dq_p = g sum_{j >= p} b_j cos gamma_j
//! z      = base + sum_j l_j e(gamma_j),  J col i = sum_{j >= i} l_j e_perp(gamma_j),
//! dJ/dt col i = -sum_{j >= i} l_j e(gamma_j) omega_j
//! ```
//!
//! because `gamma_j` depends on `q_p` exactly when `p <= j`, so that a derivative with respect to
//! `q_p` is the suffix sum over `j >= p` of the derivative with respect to `gamma_j`. The
//! differences `cos(gamma_j - gamma_l)`, `sin(gamma_j - gamma_l)` come from the links' own sines
//! and cosines by the angle-difference identities. `generic.rs` computes the same terms from the
//! Jacobians of the chain points; the tests hold the two to 1e-12.

// The sums are written with the indices of the formulas above.
#![allow(clippy::needless_range_loop)]

use super::PlanarArm;
use crate::linalg::solve_spd;
use crate::model::{Matrix, Vector};
use crate::trig;

/// Constants of the closed form, from the link parameters alone.
pub(super) struct LinkSums<const N: usize> {
    /// `a_jl` (kg m^2), symmetric.
    a: [[f64; N]; N],
    /// First moments `b_j` (kg m).
    b: [f64; N],
    /// `I_k` (kg m^2).
    inertia: [f64; N],
    /// `sum_k m_k` (kg).
    total_mass: f64,
}

impl<const N: usize> LinkSums<N> {
    pub(super) fn new(arm: &PlanarArm<N>) -> Self {
        let (mut a, mut b, mut inertia) = ([[0.0; N]; N], [0.0; N], [0.0; N]);
        // Walk from the tip: `outer` is sum_{k > j} m_k.
        let mut outer = 0.0;
        let mut mu = [0.0; N];
        for j in (0..N).rev() {
            let link = &arm.links[j];
            mu[j] = 0.5 * link.mass + outer;
            a[j][j] = link.length * link.length * (0.25 * link.mass + outer);
            b[j] = link.length * mu[j];
            inertia[j] = link.inertia;
            outer += link.mass;
        }
        for l in 0..N {
            for j in 0..l {
                a[j][l] = arm.links[j].length * arm.links[l].length * mu[l];
                a[l][j] = a[j][l];
            }
        }
        Self {
            a,
            b,
            inertia,
            total_mass: outer,
        }
    }
}

/// Sines and cosines of the links' absolute angles at one configuration, and of their pairwise
/// differences.
pub(super) struct Chain<const N: usize> {
    cos: [f64; N],
    sin: [f64; N],
    /// `cos(gamma_j - gamma_l)`, symmetric, ones on the diagonal.
    cos_diff: [[f64; N]; N],
    /// `sin(gamma_j - gamma_l)`, antisymmetric.
    sin_diff: [[f64; N]; N],
}

impl<const N: usize> Chain<N> {
    /// One sine and cosine per link ([`trig::sin_cos_n`]).
    pub(super) fn new(q: &Vector<N>) -> Self {
        let mut gamma = [0.0; N];
        let mut sum = 0.0;
        for k in 0..N {
            sum += q[k];
            gamma[k] = sum;
        }
        let (sin, cos) = trig::sin_cos_n(&gamma);
        Self::from_sin_cos(sin, cos)
    }

    /// The chain at `q` from `base`, the chain at a nearby `q0`: each link's sine and cosine
    /// rotated by `gamma_k(q) - gamma_k(q0)` ([`trig::sin_cos_offset`]), half of their own
    /// evaluation; [`Self::new`] where an offset exceeds [`trig::OFFSET_LIMIT`] or is not finite.
    /// Equal to [`Self::new`]'s to rounding.
    #[inline(always)]
    pub(super) fn near(base: &Self, q0: &Vector<N>, q: &Vector<N>) -> Self {
        let mut delta = [0.0; N];
        let mut sum = 0.0;
        for k in 0..N {
            sum += q[k] - q0[k];
            delta[k] = sum;
        }
        // NaN fails the test too.
        if !delta.iter().all(|d| d.abs() <= trig::OFFSET_LIMIT) {
            return Self::new(q);
        }
        let (mut sin, mut cos) = ([0.0; N], [0.0; N]);
        for k in 0..N {
            (sin[k], cos[k]) = trig::sin_cos_offset(base.sin[k], base.cos[k], delta[k]);
        }
        Self::from_sin_cos(sin, cos)
    }

    /// The pairwise differences by the angle-difference identities.
    #[inline(always)]
    fn from_sin_cos(sin: [f64; N], cos: [f64; N]) -> Self {
        let (mut cos_diff, mut sin_diff) = ([[1.0; N]; N], [[0.0; N]; N]);
        for j in 0..N {
            for l in (j + 1)..N {
                cos_diff[j][l] = cos[j] * cos[l] + sin[j] * sin[l];
                cos_diff[l][j] = cos_diff[j][l];
                sin_diff[j][l] = sin[j] * cos[l] - cos[j] * sin[l];
                sin_diff[l][j] = -sin_diff[j][l];
            }
        }
        Self {
            cos,
            sin,
            cos_diff,
            sin_diff,
        }
    }
}

/// Absolute angle rates `omega_j = q_dot_1 + ... + q_dot_j` (rad/s).
pub(super) fn rates<const N: usize>(q_dot: &Vector<N>) -> [f64; N] {
    let mut omega = [0.0; N];
    let mut sum = 0.0;
    for k in 0..N {
        sum += q_dot[k];
        omega[k] = sum;
    }
    omega
}

/// `S_ab = sum_{j >= a} sum_{l >= b} d_jl` for symmetric `d`, exactly symmetric (the upper
/// triangle is computed and mirrored).
fn double_suffix_sum<const N: usize>(d: &[[f64; N]; N]) -> Matrix<N, N> {
    // Row suffix sums r_jb = sum_{l >= b} d_jl, then column suffix sums of r.
    let mut r = [[0.0; N]; N];
    for j in 0..N {
        let mut acc = 0.0;
        for b in (0..N).rev() {
            acc += d[j][b];
            r[j][b] = acc;
        }
    }
    let mut s = Matrix::<N, N>::zeros();
    for b in 0..N {
        let mut acc = 0.0;
        for a in (0..N).rev() {
            acc += r[a][b];
            if a <= b {
                s[(a, b)] = acc;
                s[(b, a)] = acc;
            }
        }
    }
    s
}

/// `M(q)` (kg m^2). The rotational part `sum_{k >= max(a,b)} I_k` is the double suffix sum of
/// `diag(I)`, so it enters on the diagonal of the summand.
pub(super) fn mass<const N: usize>(k: &LinkSums<N>, c: &Chain<N>) -> Matrix<N, N> {
    let mut d = [[0.0; N]; N];
    for j in 0..N {
        for l in 0..N {
            d[j][l] = k.a[j][l] * c.cos_diff[j][l];
        }
        d[j][j] += k.inertia[j];
    }
    double_suffix_sum(&d)
}

/// `dM/dt` along the rates (kg m^2 / s).
pub(super) fn mass_dot<const N: usize>(
    k: &LinkSums<N>,
    c: &Chain<N>,
    omega: &[f64; N],
) -> Matrix<N, N> {
    let mut d = [[0.0; N]; N];
    for j in 0..N {
        for l in 0..N {
            d[j][l] = -k.a[j][l] * c.sin_diff[j][l] * (omega[j] - omega[l]);
        }
    }
    double_suffix_sum(&d)
}

/// Kinetic part of `dH/dq` at fixed momentum, `-dT/dq` at fixed `q_dot` (N m).
pub(super) fn kinetic_gradient<const N: usize>(
    k: &LinkSums<N>,
    c: &Chain<N>,
    omega: &[f64; N],
) -> Vector<N> {
    let mut g = Vector::<N>::zeros();
    let mut acc = 0.0;
    for r in (0..N).rev() {
        acc += kinetic_summand(k, c, omega, r);
        g[r] = acc;
    }
    g
}

/// Link r's summand of [`kinetic_gradient`], `omega_r sum_l a_rl sin(gamma_r - gamma_l) omega_l`.
#[inline]
fn kinetic_summand<const N: usize>(
    k: &LinkSums<N>,
    c: &Chain<N>,
    omega: &[f64; N],
    r: usize,
) -> f64 {
    let mut row = 0.0;
    for l in 0..N {
        // sin(gamma_r - gamma_r) = 0.
        if l != r {
            row += k.a[r][l] * c.sin_diff[r][l] * omega[l];
        }
    }
    omega[r] * row
}

/// The absolute angle rates `omega` from the momenta, `d omega = L^-T p` (rad/s), `None` where
/// `M` is not positive definite.
///
/// With `omega = L q_dot` (`L` the lower triangular ones), `T = 1/2 omega^T d omega` for
/// `d_jl = a_jl cos(gamma_j - gamma_l) + I_j delta_jl`, so `M = L^T d L` (the double suffix sum
/// of [`mass`]) and `p = M q_dot = L^T d omega`. `L^T` sums suffixes; its inverse takes
/// differences, `(L^-T p)_j = p_j - p_(j+1)`. So the plant needs no `M`: one solve with `d`, and
/// the kinetic gradient takes `omega` as it comes. `d` is congruent to `M`, definite with it.
#[inline]
pub(super) fn absolute_rates<const N: usize>(
    k: &LinkSums<N>,
    c: &Chain<N>,
    p: &Vector<N>,
) -> Option<[f64; N]> {
    let mut d = Matrix::<N, N>::zeros();
    let mut dp = Vector::<N>::zeros();
    for j in 0..N {
        for l in j..N {
            d[(j, l)] = k.a[j][l] * c.cos_diff[j][l];
            d[(l, j)] = d[(j, l)];
        }
        d[(j, j)] += k.inertia[j];
        dp[j] = if j + 1 < N { p[j] - p[j + 1] } else { p[j] };
    }
    let omega = solve_spd(&d, &dp)?;
    Some(std::array::from_fn(|j| omega[j]))
}

/// Joint rates from the absolute ones, `q_dot = L^-1 omega`: `q_dot_j = omega_j - omega_(j-1)`.
#[inline]
pub(super) fn joint_rates<const N: usize>(omega: &[f64; N]) -> Vector<N> {
    Vector::<N>::from_fn(|j, _| {
        if j == 0 {
            omega[0]
        } else {
            omega[j] - omega[j - 1]
        }
    })
}

/// `dH/dq` at fixed momentum from the absolute rates: `L^T h` with, per link,
/// `h_r = omega_r sum_l a_rl sin(gamma_r - gamma_l) omega_l + g b_r cos gamma_r` (the summands
/// of [`kinetic_gradient`] and [`potential_gradient`], summed once) (N m).
#[inline]
pub(super) fn hamiltonian_gradient<const N: usize>(
    arm: &PlanarArm<N>,
    k: &LinkSums<N>,
    c: &Chain<N>,
    omega: &[f64; N],
) -> Vector<N> {
    let mut g = Vector::<N>::zeros();
    let mut acc = 0.0;
    for r in (0..N).rev() {
        acc += kinetic_summand(k, c, omega, r) + arm.gravity * k.b[r] * c.cos[r];
        g[r] = acc;
    }
    g
}

/// Potential energy `V(q)` (J).
pub(super) fn potential<const N: usize>(arm: &PlanarArm<N>, k: &LinkSums<N>, c: &Chain<N>) -> f64 {
    let mut height = arm.base[1] * k.total_mass;
    for j in 0..N {
        height += k.b[j] * c.sin[j];
    }
    arm.gravity * height
}

/// `dV/dq` (N m).
pub(super) fn potential_gradient<const N: usize>(
    arm: &PlanarArm<N>,
    k: &LinkSums<N>,
    c: &Chain<N>,
) -> Vector<N> {
    let mut g = Vector::<N>::zeros();
    let mut acc = 0.0;
    for j in (0..N).rev() {
        acc += k.b[j] * c.cos[j];
        g[j] = arm.gravity * acc;
    }
    g
}

/// Kinetic energy `T = 1/2 q_dot^T M q_dot` (J).
pub(super) fn kinetic_energy<const N: usize>(
    k: &LinkSums<N>,
    c: &Chain<N>,
    omega: &[f64; N],
) -> f64 {
    let mut t = 0.0;
    for j in 0..N {
        let mut row = 0.0;
        for l in 0..N {
            row += k.a[j][l] * c.cos_diff[j][l] * omega[l];
        }
        t += omega[j] * row + k.inertia[j] * omega[j] * omega[j];
    }
    0.5 * t
}

/// Tip position `z` (m).
pub(super) fn tip<const N: usize>(arm: &PlanarArm<N>, c: &Chain<N>) -> Vector<2> {
    let mut z = Vector::<2>::new(arm.base[0], arm.base[1]);
    for j in 0..N {
        z[0] += arm.links[j].length * c.cos[j];
        z[1] += arm.links[j].length * c.sin[j];
    }
    z
}

/// Tip Jacobian `J = dz/dq` (m/rad).
pub(super) fn jacobian<const N: usize>(arm: &PlanarArm<N>, c: &Chain<N>) -> Matrix<2, N> {
    let mut jac = Matrix::<2, N>::zeros();
    let (mut sx, mut sy) = (0.0, 0.0);
    for i in (0..N).rev() {
        sx -= arm.links[i].length * c.sin[i];
        sy += arm.links[i].length * c.cos[i];
        jac[(0, i)] = sx;
        jac[(1, i)] = sy;
    }
    jac
}

/// `dJ/dt` along the rates (m/(rad s)).
pub(super) fn jacobian_dot<const N: usize>(
    arm: &PlanarArm<N>,
    c: &Chain<N>,
    omega: &[f64; N],
) -> Matrix<2, N> {
    let mut jd = Matrix::<2, N>::zeros();
    let (mut sx, mut sy) = (0.0, 0.0);
    for i in (0..N).rev() {
        let w = arm.links[i].length * omega[i];
        sx -= w * c.cos[i];
        sy -= w * c.sin[i];
        jd[(0, i)] = sx;
        jd[(1, i)] = sy;
    }
    jd
}
