//! The right pseudo-inverse of a wide Jacobian, with damped least squares near singularities.
//!
//! r-PBC needs `J^+ = J^T (J J^T)^-1` (docs/algorithms.md 5, erratum 1: the paper's left inverse does
//! not exist for a wide J), so that `J J^+ = I_l` and `J_perp = I - J^+ J` is a projector. Near a
//! kinematic singularity `(J J^T)^-1` blows up; there we switch to damped least squares
//! `J^T (J J^T + mu^2 I)^-1`, which breaks `J J^+ = I` and with it exact r-passivity. Every step
//! that uses it is reported so a run's summary can say how often that happened.

use crate::linalg::SpdFactor;
use crate::model::{Matrix, Vector};

/// When to switch to damped least squares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularityGuard {
    /// Smallest singular value of J below which DLS is used (same unit as J, m/rad for an arm).
    pub threshold: f64,
    /// Damping mu of the DLS inverse.
    pub damping: f64,
}

impl Default for SingularityGuard {
    fn default() -> Self {
        Self {
            threshold: 1e-3,
            damping: 1e-2,
        }
    }
}

/// `J^+`, `(J J^T)^-1` as used, and whether DLS was needed.
#[derive(Clone, Copy, Debug)]
pub struct RightPseudoInverse<const L: usize, const N: usize> {
    pub pinv: Matrix<N, L>,
    /// The inverse of `J J^T` (or of `J J^T + mu^2 I` under DLS).
    pub gram_inverse: Matrix<L, L>,
    /// Smallest singular value of J.
    pub sigma_min: f64,
    pub damped: bool,
}

impl<const L: usize, const N: usize> RightPseudoInverse<L, N> {
    /// Computes `J^+` with the guard. Never returns non-finite entries for finite `J`.
    pub fn new(jac: &Matrix<L, N>, guard: &SingularityGuard) -> Self {
        let gram = jac * jac.transpose();
        let eigen_min = smallest_eigenvalue(gram).max(0.0);
        let sigma_min = eigen_min.sqrt();
        // Damped also when either is NaN.
        let damped = sigma_min < guard.threshold || sigma_min.is_nan() || guard.threshold.is_nan();
        let regularised = if damped {
            gram + Matrix::<L, L>::identity() * (guard.damping * guard.damping)
        } else {
            gram
        };
        // Symmetric positive definite by construction; the factor fails only for mu = 0 at an exact
        // singularity, where the zero inverse (no cooperative motion) is the safe answer.
        let gram_inverse = SpdFactor::new(&regularised)
            .map(|f| f.inverse())
            .unwrap_or_else(Matrix::zeros);
        Self {
            pinv: jac.transpose() * gram_inverse,
            gram_inverse,
            sigma_min,
            damped,
        }
    }

    /// Null-space projector `J_perp = I - J^+ J` (eq. 39).
    pub fn null_projector(&self, jac: &Matrix<L, N>) -> Matrix<N, N> {
        Matrix::<N, N>::identity() - self.pinv * jac
    }

    /// `d/dt J^+ = J'^T (J J^T)^-1 - J^+ (J' J^T + J J'^T)(J J^T)^-1` (docs/algorithms.md 5.5).
    pub fn pinv_dot(&self, jac: &Matrix<L, N>, jac_dot: &Matrix<L, N>) -> Matrix<N, L> {
        let gram_dot = jac_dot * jac.transpose() + jac * jac_dot.transpose();
        jac_dot.transpose() * self.gram_inverse - self.pinv * gram_dot * self.gram_inverse
    }

    /// `d/dt J_perp = -((J^+)' J + J^+ J')`.
    pub fn null_projector_dot(&self, jac: &Matrix<L, N>, jac_dot: &Matrix<L, N>) -> Matrix<N, N> {
        -(self.pinv_dot(jac, jac_dot) * jac + self.pinv * jac_dot)
    }

    /// `J_perp x = x - J^+ (J x)` without forming `J_perp` (eq. 39).
    pub fn null_project(&self, jac: &Matrix<L, N>, x: &Vector<N>) -> Vector<N> {
        x - self.pinv * (jac * x)
    }

    /// `J_perp' w = -((J^+)' (J w) + J^+ (J' w))` without forming `J_perp'`
    /// ([`Self::null_projector_dot`]), where `(J^+)' y = J'^T G y - J^+ (J' (J^T G y) + J (J'^T
    /// G y))` and `G` is [`Self::gram_inverse`] ([`Self::pinv_dot`]).
    pub fn null_projector_dot_times(
        &self,
        jac: &Matrix<L, N>,
        jac_dot: &Matrix<L, N>,
        w: &Vector<N>,
    ) -> Vector<N> {
        let g = self.gram_inverse * (jac * w);
        let pinv_dot_jw = jac_dot.transpose() * g
            - self.pinv * (jac_dot * (jac.transpose() * g) + jac * (jac_dot.transpose() * g));
        -(pinv_dot_jw + self.pinv * (jac_dot * w))
    }

    /// `J^+ v`.
    pub fn apply(&self, v: &Vector<L>) -> Vector<N> {
        self.pinv * v
    }
}

/// Smallest eigenvalue of a symmetric matrix: in closed form for 2 x 2, else by cyclic Jacobi
/// rotations (fixed size, no allocation). nalgebra's `SymmetricEigen` needs typenum
/// dimensions, which const-generic code cannot name.
fn smallest_eigenvalue<const L: usize>(mut a: Matrix<L, L>) -> f64 {
    if L == 2 {
        // Closed form (the planar cooperative space): lambda_max = mean + radius has no
        // cancellation, and lambda_min = det / lambda_max.
        let (p, q, r) = (a[(0, 0)], a[(0, 1)], a[(1, 1)]);
        let lambda_max = 0.5 * (p + r) + (0.25 * (p - r) * (p - r) + q * q).sqrt();
        return if lambda_max > 0.0 {
            (p * r - q * q) / lambda_max
        } else {
            lambda_max
        };
    }
    for _sweep in 0..30 {
        let mut off = 0.0;
        for p in 0..L {
            for q in (p + 1)..L {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off <= 1e-30 * a.norm_squared().max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..L {
            for q in (p + 1)..L {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..L {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..L {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
            }
        }
    }
    (0..L).map(|i| a[(i, i)]).fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_matches_closed_form_2x2_and_a_known_3x3() {
        let a = Matrix::<2, 2>::new(3.0, 1.2, 1.2, 0.5);
        let (tr, det): (f64, f64) = (3.5, 3.0 * 0.5 - 1.44);
        let expected = 0.5 * (tr - (tr * tr - 4.0 * det).sqrt());
        assert!((smallest_eigenvalue(a) - expected).abs() < 1e-13);
        // Eigenvalues 1, 2, 4 rotated by an orthogonal matrix.
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let d = Matrix::<3, 3>::from_diagonal(&Vector::<3>::new(4.0, 1.0, 2.0));
        assert!((smallest_eigenvalue(r * d * r.transpose()) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn damped_near_a_singularity_and_exact_away_from_it() {
        let guard = SingularityGuard::default();
        let regular = Matrix::<2, 3>::new(1.0, 0.2, 0.0, 0.0, 1.0, 0.5);
        let p = RightPseudoInverse::new(&regular, &guard);
        assert!(!p.damped);
        assert!((regular * p.pinv - Matrix::<2, 2>::identity()).amax() < 1e-14);
        let proj = p.null_projector(&regular);
        assert!(
            (proj * proj - proj).amax() < 1e-14,
            "J_perp is idempotent (eq. 39)"
        );
        assert!((regular * proj).amax() < 1e-14, "J J_perp = 0 (eq. 39)");
        let singular = Matrix::<2, 3>::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0);
        let p = RightPseudoInverse::new(&singular, &guard);
        assert!(p.damped && p.pinv.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn pinv_dot_matches_finite_differences() {
        let guard = SingularityGuard::default();
        let jac = |t: f64| Matrix::<2, 3>::new(1.0 + t, 0.2 * t.cos(), 0.3, t * t, 1.0, 0.5 - t);
        let (t, h) = (0.4, 1e-6);
        let jd = (jac(t + h) - jac(t - h)) / (2.0 * h);
        let p = RightPseudoInverse::new(&jac(t), &guard);
        let fd = (RightPseudoInverse::new(&jac(t + h), &guard).pinv
            - RightPseudoInverse::new(&jac(t - h), &guard).pinv)
            / (2.0 * h);
        assert!((p.pinv_dot(&jac(t), &jd) - fd).amax() < 1e-8);
        let fd_perp = (RightPseudoInverse::new(&jac(t + h), &guard).null_projector(&jac(t + h))
            - RightPseudoInverse::new(&jac(t - h), &guard).null_projector(&jac(t - h)))
            / (2.0 * h);
        assert!((p.null_projector_dot(&jac(t), &jd) - fd_perp).amax() < 1e-8);
        // The products with a vector agree with the matrices' to rounding.
        let w = Vector::<3>::new(0.7, -1.3, 2.1);
        let by_matrix = p.null_projector_dot(&jac(t), &jd) * w;
        let by_vector = p.null_projector_dot_times(&jac(t), &jd, &w);
        assert!(
            (by_matrix - by_vector).amax() < 1e-13,
            "{by_matrix} {by_vector}"
        );
        let by_matrix = p.null_projector(&jac(t)) * w;
        assert!((by_matrix - p.null_project(&jac(t), &w)).amax() < 1e-14);
    }
}
