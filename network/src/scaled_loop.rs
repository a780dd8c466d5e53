//! Every solution of the per-sample loop for the scaled coupling `V(x) = A f(|x|)`, and the one
//! coop takes (docs/algorithms.md 1.2).
//!
//! The loop `A k(|x|) x + b .* x = g` (with `k(d) = f'(d)/d >= 0`, docs/algorithms.md 3.2) is one
//! equation in the radius: a solution is `x_k = g_k / (A k(d) + b_k)` with `d = |x|`, so the
//! solutions are exactly the roots `d >= 0` of
//!
//! ```text
//! F(d) = sum_k (g_k / (A k(d) + b_k))^2 - d^2
//! ```
//!
//! With a uniform impedance `b` (the matched one of a scaled edge, and every shipped scenario)
//! `x` is parallel to `g` and `F = 0` is `A f'(d) + b d = |g|`, a quadratic on each piece of the
//! profile: the roots are in closed form. Otherwise each piece is scanned on a grid and every
//! sign change bisected.
//!
//! Below the uniqueness bound ([`crate::scattering::scaled_unique_impedance`]) there can be three
//! solutions: one near consensus (inner or outer piece), a saddle of `Phi` on the concave outer
//! piece, and one on the flat piece `d >= 2 R_w`, where the force is zero. coop takes the stable
//! solution (a minimum of `Phi`) with the **smallest** `|x|`: the branch that connects to the
//! unique solution at small `|g|`, i.e. to consensus, whenever it exists. The flat solution exists
//! whenever `|g| >= 2 R_w b`; it exerts no force, so once taken, following it by continuity keeps
//! the arms where they are (the dead start of `paper-s6-scaled-rpbc` before this rule).

use coop_agents::potentials::{EdgePotential, Scaled};
use coop_agents::{Matrix, Vector};

/// Most solutions [`solutions`] reports (the loop has at most 5 for any `b`; 3 for a uniform one).
pub const MAX_SOLUTIONS: usize = 8;

/// Grid cells per profile piece for a non-uniform impedance.
const GRID: usize = 64;

/// Where a solution lies on the profile `f`: `|x| <= r`, `r < |x| < 2 R_w`, or `|x| >= 2 R_w`
/// (no force).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProfilePiece {
    Inner = 0,
    Outer = 1,
    Flat = 2,
}

impl ProfilePiece {
    /// The piece of `f` at radius `d` for inner radius `r` and outer radius `r_w`.
    pub fn at(d: f64, r: f64, r_w: f64) -> Self {
        if d <= r {
            ProfilePiece::Inner
        } else if d < 2.0 * r_w {
            ProfilePiece::Outer
        } else {
            ProfilePiece::Flat
        }
    }

    /// The summary's name.
    pub fn name(self) -> &'static str {
        match self {
            ProfilePiece::Inner => "inner",
            ProfilePiece::Outer => "outer",
            ProfilePiece::Flat => "flat",
        }
    }
}

/// The loop's solutions, by increasing `|x|`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solutions<const L: usize> {
    x: [Vector<L>; MAX_SOLUTIONS],
    stable: [bool; MAX_SOLUTIONS],
    n: usize,
}

impl<const L: usize> Solutions<L> {
    /// How many solutions.
    pub fn len(&self) -> usize {
        self.n
    }
    /// Whether there are none (never for a finite `g`: `Phi` is coercive).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
    /// Solution `i` (by increasing `|x|`) and whether it is a minimum of `Phi`.
    pub fn get(&self, i: usize) -> Option<(Vector<L>, bool)> {
        (i < self.n).then(|| (self.x[i], self.stable[i]))
    }
    /// The solution coop takes: the stable one with the smallest `|x|`.
    pub fn chosen(&self) -> Option<Vector<L>> {
        (0..self.n).find(|&i| self.stable[i]).map(|i| self.x[i])
    }
}

/// Every solution `x = r_hat` of `A k(|x|) x + b .* x = g` for the scaled coupling `c`, by
/// increasing `|x|`, each marked stable when `hess V(x) + diag(b) > 0` (a minimum of `Phi`).
/// Non-finite input gives no solutions.
pub fn solutions<const L: usize>(c: &Scaled, b: &Vector<L>, g: &Vector<L>) -> Solutions<L> {
    let mut out = Solutions {
        x: [Vector::<L>::zeros(); MAX_SOLUTIONS],
        stable: [false; MAX_SOLUTIONS],
        n: 0,
    };
    if !(g.iter().chain(b.iter()).all(|v| v.is_finite()) && c.gain.is_finite()) {
        return out;
    }
    let mut radii = [0.0; MAX_SOLUTIONS];
    let n = if b.iter().all(|&bk| bk == b[0]) {
        uniform_radii(c, b[0], g.norm(), &mut radii)
    } else {
        general_radii(c, b, g, &mut radii)
    };
    let bmat = Matrix::<L, L>::from_diagonal(b);
    for &d in &radii[..n] {
        let a_k = c.gain * c.profile.k(d);
        let x = Vector::<L>::from_fn(|k, _| g[k] / (a_k + b[k]));
        out.x[out.n] = x;
        out.stable[out.n] = (EdgePotential::<L>::hessian(c, &x) + bmat)
            .cholesky()
            .is_some();
        out.n += 1;
    }
    out
}

/// Keeps `d` if it is in `[lo, hi]` (a little rounding allowed) and not a repeat.
fn push(radii: &mut [f64; MAX_SOLUTIONS], n: &mut usize, d: f64, lo: f64, hi: f64) {
    let slack = 1e-12 * (1.0 + if hi.is_finite() { hi } else { lo });
    if !(d.is_finite() && d >= lo - slack && d <= hi + slack) || *n == MAX_SOLUTIONS {
        return;
    }
    let d = d.clamp(lo, hi);
    if radii[..*n].iter().any(|&e| (e - d).abs() <= slack) {
        return;
    }
    radii[*n] = d;
    *n += 1;
}

/// Real roots of `qa d^2 + qb d + qc = 0` (`qa != 0`), computed without cancellation.
fn quadratic_roots(qa: f64, qb: f64, qc: f64) -> Option<(f64, f64)> {
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 {
        return None;
    }
    let q = -0.5 * (qb + qb.signum() * disc.sqrt());
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    Some((q / qa, qc / q))
}

/// Radii for a uniform impedance `beta`: the roots of `A f'(d) + beta d = |g|`, piece by piece
/// (docs/algorithms.md 3.2: `f'` is `3 a1 d^2 + 2 b1 d` inside `r`, `3 a2 d^2 + 2 b2 d + c2` up to
/// `2 R_w`, 0 beyond), sorted.
fn uniform_radii(c: &Scaled, beta: f64, g_norm: f64, radii: &mut [f64; MAX_SOLUTIONS]) -> usize {
    let mut n = 0;
    if g_norm == 0.0 {
        radii[0] = 0.0;
        return 1;
    }
    let p = &c.profile;
    let [a1, b1, a2, b2, c2, _] = p.coefficients();
    let a = c.gain;
    let (r, two_rw) = (p.r, 2.0 * p.r_w);
    if let Some((d1, d2)) = quadratic_roots(3.0 * a * a1, 2.0 * a * b1 + beta, -g_norm) {
        push(radii, &mut n, d1, 0.0, r);
        push(radii, &mut n, d2, 0.0, r);
    }
    if let Some((d1, d2)) = quadratic_roots(3.0 * a * a2, 2.0 * a * b2 + beta, a * c2 - g_norm) {
        push(radii, &mut n, d1, r, two_rw);
        push(radii, &mut n, d2, r, two_rw);
    }
    push(radii, &mut n, g_norm / beta, two_rw, f64::INFINITY);
    radii[..n].sort_by(f64::total_cmp);
    n
}

/// Radii for a per-dimension impedance: sign changes of `F` on a grid over `[0, r]` and
/// `[r, 2 R_w]`, each bisected to rounding, and the flat piece's `|g ./ b|`; sorted.
fn general_radii<const L: usize>(
    c: &Scaled,
    b: &Vector<L>,
    g: &Vector<L>,
    radii: &mut [f64; MAX_SOLUTIONS],
) -> usize {
    let mut n = 0;
    let p = &c.profile;
    let f = |d: f64| {
        let a_k = c.gain * p.k(d);
        (0..L).map(|k| (g[k] / (a_k + b[k])).powi(2)).sum::<f64>() - d * d
    };
    let (r, two_rw) = (p.r, 2.0 * p.r_w);
    for (lo, hi) in [(0.0, r), (r, two_rw)] {
        let step = (hi - lo) / GRID as f64;
        let mut x0 = lo;
        let mut f0 = f(x0);
        if f0 == 0.0 {
            push(radii, &mut n, x0, lo, hi);
        }
        for i in 1..=GRID {
            let x1 = if i == GRID { hi } else { lo + step * i as f64 };
            let f1 = f(x1);
            if f1 == 0.0 {
                push(radii, &mut n, x1, lo, hi);
            } else if f0 * f1 < 0.0 {
                let (mut a, mut fa, mut z) = (x0, f0, x1);
                for _ in 0..200 {
                    let m = 0.5 * (a + z);
                    if m <= a || m >= z {
                        break;
                    }
                    let fm = f(m);
                    if fm == 0.0 {
                        a = m;
                        z = m;
                        break;
                    }
                    if (fm < 0.0) == (fa < 0.0) {
                        a = m;
                        fa = fm;
                    } else {
                        z = m;
                    }
                }
                push(radii, &mut n, 0.5 * (a + z), lo, hi);
            }
            x0 = x1;
            f0 = f1;
        }
    }
    push(
        radii,
        &mut n,
        g.component_div(b).norm(),
        two_rw,
        f64::INFINITY,
    );
    radii[..n].sort_by(f64::total_cmp);
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scattering::scaled_unique_impedance;
    use coop_agents::potentials::ScaledProfile;

    type V2 = Vector<2>;

    fn s6() -> Scaled {
        Scaled {
            gain: 6.0,
            profile: ScaledProfile::new(0.05, 0.5).unwrap(),
        }
    }

    /// `grad V(x) + b .* x - g`, the loop's residual.
    fn residual(c: &Scaled, b: &V2, g: &V2, x: &V2) -> f64 {
        (EdgePotential::<2>::gradient(c, x) + b.component_mul(x) - g).amax()
    }

    /// Sign changes of `F` along the ray of `g` (uniform `b`) on a fine grid: the number of
    /// solutions a brute-force search finds (roots at a grid point or tangent ones aside).
    fn brute_force_count(c: &Scaled, beta: f64, g_norm: f64) -> usize {
        let h = |d: f64| c.gain * c.profile.df(d) + beta * d - g_norm;
        let top = g_norm / beta * 1.5 + 2.0 * c.profile.r_w;
        let n = 200_000;
        let mut count = 0;
        let mut prev = h(0.0);
        for i in 1..=n {
            let v = h(top * i as f64 / n as f64);
            if (prev < 0.0) != (v < 0.0) {
                count += 1;
            }
            prev = v;
        }
        count
    }

    #[test]
    fn every_solution_solves_the_loop_and_a_brute_force_search_finds_no_other() {
        let c = s6();
        let bound = scaled_unique_impedance(&c);
        let mut seen_three = false;
        for beta in [0.5, 2.0, 6.0, 12.0, bound * 1.01, 40.0] {
            let b = V2::new(beta, beta);
            for i in 1..200 {
                // Off the grid of radii where a root touches zero without a sign change
                // (|g| = 2 R_w b exactly), which a sign-change search cannot see.
                let g_norm = 0.05 * i as f64 + 0.0123;
                let angle = 0.37 * i as f64;
                let g = V2::new(angle.cos(), angle.sin()) * g_norm;
                let all = solutions(&c, &b, &g);
                assert_eq!(
                    all.len(),
                    brute_force_count(&c, beta, g_norm),
                    "b = {beta}, |g| = {g_norm}"
                );
                if beta > bound {
                    assert_eq!(all.len(), 1, "unique above the bound, b = {beta}");
                }
                seen_three |= all.len() == 3;
                let mut last = -1.0;
                for k in 0..all.len() {
                    let (x, _) = all.get(k).unwrap();
                    let r = residual(&c, &b, &g, &x);
                    assert!(
                        r <= 1e-9 * (1.0 + g_norm),
                        "b = {beta}, |g| = {g_norm}: {r}"
                    );
                    assert!(x.norm() > last, "sorted by |x|");
                    last = x.norm();
                }
                // The one taken is stable and the smallest stable one.
                let chosen = all.chosen().expect("a stable solution always exists");
                let first_stable = (0..all.len()).find(|&k| all.get(k).unwrap().1).unwrap();
                assert_eq!(chosen, all.get(first_stable).unwrap().0);
            }
        }
        assert!(seen_three, "b = 6 (s6) has three solutions for some |g|");
    }

    #[test]
    fn three_solutions_are_stable_saddle_stable_and_the_smallest_is_taken() {
        let c = s6();
        // b = 6 (s6): |g| between the outer piece's local maximum of A f'(d) + b d and the flat
        // piece's threshold 2 R_w b = 6 has three roots.
        let b = V2::new(6.0, 6.0);
        let g = V2::new(6.05, 0.0);
        let all = solutions(&c, &b, &g);
        assert_eq!(all.len(), 3, "{all:?}");
        let stable: Vec<bool> = (0..3).map(|k| all.get(k).unwrap().1).collect();
        assert_eq!(stable, [true, false, true]);
        let (inner, _) = all.get(0).unwrap();
        let (flat, _) = all.get(2).unwrap();
        assert_eq!(
            ProfilePiece::at(flat.norm(), c.profile.r, c.profile.r_w),
            ProfilePiece::Flat
        );
        assert_eq!(all.chosen(), Some(inner));
        assert_ne!(
            ProfilePiece::at(inner.norm(), c.profile.r, c.profile.r_w),
            ProfilePiece::Flat
        );
    }

    #[test]
    fn a_per_dimension_impedance_is_scanned_and_agrees_with_the_closed_form_when_uniform() {
        let c = s6();
        for i in 1..100 {
            let g = V2::new(0.07 * i as f64, -0.03 * i as f64);
            // Uniform: the grid-and-bisect search finds the closed form's radii.
            let b = V2::new(6.0, 6.0);
            let (mut closed, mut scanned) = ([0.0; MAX_SOLUTIONS], [0.0; MAX_SOLUTIONS]);
            let n = uniform_radii(&c, 6.0, g.norm(), &mut closed);
            let m = general_radii(&c, &b, &g, &mut scanned);
            assert_eq!(n, m, "|g| = {}", g.norm());
            for k in 0..n {
                assert!(
                    (closed[k] - scanned[k]).abs() < 1e-9,
                    "{closed:?} vs {scanned:?}"
                );
            }
            // Per dimension: every reported solution solves the loop.
            let b = V2::new(3.0, 9.0);
            let all = solutions(&c, &b, &g);
            assert!(!all.is_empty());
            for k in 0..all.len() {
                let (x, _) = all.get(k).unwrap();
                assert!(residual(&c, &b, &g, &x) < 1e-9, "{x} for g = {g}");
            }
        }
    }

    #[test]
    fn non_finite_input_gives_no_solution() {
        let c = s6();
        let b = V2::new(6.0, 6.0);
        assert!(solutions(&c, &b, &V2::new(f64::NAN, 0.0)).is_empty());
        assert!(solutions(&c, &V2::new(f64::INFINITY, 1.0), &V2::new(1.0, 0.0)).is_empty());
        let zero = solutions(&c, &b, &V2::zeros());
        assert_eq!((zero.len(), zero.chosen()), (1, Some(V2::zeros())));
    }
}
