//! Small dense linear algebra the per-step code needs beyond nalgebra's fixed-size types.

use crate::model::{Matrix, Vector};

/// `A = L D L^T` of a symmetric positive definite `A` (unit lower triangular `L`, diagonal `D`):
/// solves with `A` in one division per pivot and no square root, where a Cholesky factor costs a
/// square root and a division per column and two more divisions per solve. On the plant's
/// critical path (`q_dot = M^-1 p` at every RK4 stage) those latencies dominate a small `M`.
#[derive(Clone, Copy, Debug)]
pub struct Ldlt<const N: usize> {
    /// Strictly lower part of `L` (the unit diagonal and upper part are not stored).
    l: Matrix<N, N>,
    /// `1 / D_jj`.
    d_inv: [f64; N],
}

impl<const N: usize> Ldlt<N> {
    /// Factors `a` (only its lower triangle is read). `None` unless every pivot `D_jj` is
    /// positive and finite, i.e. unless `a` is positive definite (to rounding).
    pub fn new(a: &Matrix<N, N>) -> Option<Self> {
        let mut l = Matrix::<N, N>::zeros();
        let mut d = [0.0; N];
        let mut d_inv = [0.0; N];
        // One test at the end instead of a branch per pivot (which costs more than the pivot).
        let mut definite = true;
        for j in 0..N {
            // l[(j, k)] * d[k] for k < j, reused by every row below.
            let mut ld = [0.0; N];
            let mut pivot = a[(j, j)];
            for k in 0..j {
                ld[k] = l[(j, k)] * d[k];
                pivot -= l[(j, k)] * ld[k];
            }
            // False for NaN too.
            definite &= pivot > 0.0 && pivot < f64::INFINITY;
            d[j] = pivot;
            d_inv[j] = 1.0 / pivot;
            for i in (j + 1)..N {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= l[(i, k)] * ld[k];
                }
                l[(i, j)] = s * d_inv[j];
            }
        }
        definite.then_some(Self { l, d_inv })
    }

    /// `A^-1 b`.
    pub fn solve(&self, b: &Vector<N>) -> Vector<N> {
        let mut x = *b;
        // L y = b.
        for i in 0..N {
            for k in 0..i {
                x[i] -= self.l[(i, k)] * x[k];
            }
        }
        // D z = y.
        for i in 0..N {
            x[i] *= self.d_inv[i];
        }
        // L^T x = z.
        for i in (0..N).rev() {
            for k in (i + 1)..N {
                x[i] -= self.l[(k, i)] * x[k];
            }
        }
        x
    }
}

/// A symmetric positive definite `A` ready to solve with: for `N <= 3` its adjugate and
/// determinant, otherwise [`Ldlt`]. The plant's `q_dot = M^-1 p` at every RK4 stage is a chain of
/// dependent operations; the adjugate's cofactors and determinant are independent products with
/// one division at the end, where `L D L^T` waits on a division per pivot and then substitutes
/// forward and back.
#[derive(Clone, Copy, Debug)]
pub enum SpdFactor<const N: usize> {
    /// `N <= 3`, embedded in the 3 x 3 identity: the cofactors `C_ij` (symmetric) and `1/det A`.
    Adjugate {
        cofactors: [[f64; 3]; 3],
        det_inv: f64,
    },
    Ldlt(Ldlt<N>),
}

impl<const N: usize> SpdFactor<N> {
    /// `None` unless `a` is positive definite (to rounding); only its upper triangle is read
    /// for `N <= 3`, its lower one otherwise.
    #[inline]
    pub fn new(a: &Matrix<N, N>) -> Option<Self> {
        if N > 3 {
            return Ldlt::new(a).map(Self::Ldlt);
        }
        // The extra rows and columns of the identity leave the rest unchanged.
        let m = |i: usize, j: usize| match (i < N, j < N) {
            (true, true) => a[(i, j)],
            _ => f64::from(u8::from(i == j)),
        };
        let (a00, a01, a02, a11, a12, a22) = (m(0, 0), m(0, 1), m(0, 2), m(1, 1), m(1, 2), m(2, 2));
        let c00 = a11 * a22 - a12 * a12;
        let c01 = a02 * a12 - a01 * a22;
        let c02 = a01 * a12 - a02 * a11;
        let c11 = a00 * a22 - a02 * a02;
        let c12 = a01 * a02 - a00 * a12;
        let c22 = a00 * a11 - a01 * a01;
        let det = a00 * c00 + a01 * c01 + a02 * c02;
        // Sylvester's criterion on the leading minors A_00, C_22 and det A, in one test (false
        // for NaN too) instead of a branch per minor.
        let definite = a00 > 0.0 && c22 > 0.0 && det > 0.0 && det < f64::INFINITY;
        let det_inv = 1.0 / det;
        (definite && det_inv < f64::INFINITY).then_some(Self::Adjugate {
            cofactors: [[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]],
            det_inv,
        })
    }

    /// `A^-1 b`.
    #[inline]
    pub fn solve(&self, b: &Vector<N>) -> Vector<N> {
        match self {
            Self::Adjugate {
                cofactors: c,
                det_inv,
            } => Vector::<N>::from_fn(|i, _| {
                let v = |j: usize| if j < N { b[j] } else { 0.0 };
                (c[i][0] * v(0) + c[i][1] * v(1) + c[i][2] * v(2)) * det_inv
            }),
            Self::Ldlt(f) => f.solve(b),
        }
    }

    /// `A^-1 B`, column by column.
    pub fn solve_matrix<const C: usize>(&self, b: &Matrix<N, C>) -> Matrix<N, C> {
        let mut x = Matrix::<N, C>::zeros();
        for c in 0..C {
            x.set_column(c, &self.solve(&b.column(c).into_owned()));
        }
        x
    }

    /// `A^-1`.
    pub fn inverse(&self) -> Matrix<N, N> {
        self.solve_matrix(&Matrix::<N, N>::identity())
    }
}

/// `A^-1 b` for a symmetric positive definite `A` ([`SpdFactor`]), `None` unless `A` is positive
/// definite (to rounding).
#[inline]
pub fn solve_spd<const N: usize>(a: &Matrix<N, N>, b: &Vector<N>) -> Option<Vector<N>> {
    SpdFactor::new(a).map(|f| f.solve(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform on [-0.5, 0.5) from a fixed xorshift sequence.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    #[test]
    fn solves_like_the_inverse_and_refuses_indefinite_matrices() {
        let a = Matrix::<3, 3>::new(4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0);
        let b = Vector::<3>::new(1.0, -2.0, 0.5);
        let f = Ldlt::new(&a).unwrap();
        let x = f.solve(&b);
        assert!((a * x - b).amax() < 1e-15);
        let want = a.try_inverse().unwrap() * b;
        assert!((x - want).amax() < 1e-15);
        let bm = Matrix::<3, 2>::new(1.0, 0.0, 0.0, 1.0, 2.0, -1.0);
        assert!((a * SpdFactor::Ldlt(f).solve_matrix(&bm) - bm).amax() < 1e-15);
        // Indefinite, singular and non-finite matrices have no factor.
        let indefinite = Matrix::<2, 2>::new(1.0, 2.0, 2.0, 1.0);
        assert!(Ldlt::new(&indefinite).is_none());
        assert!(Ldlt::new(&Matrix::<2, 2>::zeros()).is_none());
        assert!(Ldlt::new(&Matrix::<1, 1>::new(f64::NAN)).is_none());
        assert!(Ldlt::new(&Matrix::<1, 1>::new(f64::INFINITY)).is_none());
    }

    #[test]
    fn agrees_with_cholesky_on_random_spd_matrices() {
        // A = B B^T + I from a fixed pseudo-random sequence.
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        for _ in 0..200 {
            let b = Matrix::<5, 5>::from_fn(|_, _| next() * 4.0);
            let a = b * b.transpose() + Matrix::<5, 5>::identity();
            let rhs = Vector::<5>::from_fn(|_, _| next());
            let x = Ldlt::new(&a).unwrap().solve(&rhs);
            let want = a.cholesky().unwrap().solve(&rhs);
            assert!((x - want).amax() <= 1e-12 * (1.0 + want.amax()));
        }
    }

    #[test]
    fn the_small_solve_agrees_with_ldlt_and_refuses_what_ldlt_refuses() {
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        for _ in 0..500 {
            let b = Matrix::<3, 3>::from_fn(|_, _| next() * 4.0);
            let a = b * b.transpose() + Matrix::<3, 3>::identity() * 0.01;
            let rhs = Vector::<3>::from_fn(|_, _| next());
            let x = solve_spd(&a, &rhs).unwrap();
            let want = Ldlt::new(&a).unwrap().solve(&rhs);
            let cond = a.norm() * a.try_inverse().unwrap().norm();
            assert!((x - want).amax() <= 1e-15 * cond * (1.0 + want.amax()));
            // N = 2 and N = 1 through the same embedding.
            let a2 = a.fixed_view::<2, 2>(0, 0).into_owned();
            let r2 = rhs.fixed_rows::<2>(0).into_owned();
            let x2 = solve_spd(&a2, &r2).unwrap();
            assert!((a2 * x2 - r2).amax() <= 1e-12 * (1.0 + x2.amax()) * a2.amax());
        }
        let one = solve_spd(&Matrix::<1, 1>::new(4.0), &Vector::<1>::new(2.0)).unwrap();
        assert_eq!(one[0], 0.5);
        // Indefinite (each leading minor in turn), singular and non-finite: no solution.
        for a in [
            Matrix::<3, 3>::new(-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            Matrix::<3, 3>::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            Matrix::<3, 3>::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0),
            Matrix::<3, 3>::zeros(),
            Matrix::<3, 3>::identity() * f64::NAN,
            Matrix::<3, 3>::identity() * f64::INFINITY,
        ] {
            let rhs = Vector::<3>::new(1.0, 1.0, 1.0);
            assert!(solve_spd(&a, &rhs).is_none(), "{a}");
            assert!(Ldlt::new(&a).is_none(), "{a}");
        }
        // The factor's matrix forms.
        let a = Matrix::<3, 3>::new(4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0);
        let f = SpdFactor::new(&a).unwrap();
        assert!((f.inverse() * a - Matrix::<3, 3>::identity()).amax() < 1e-15);
        let bm = Matrix::<3, 2>::new(1.0, 0.0, 0.0, 1.0, 2.0, -1.0);
        assert!((a * f.solve_matrix(&bm) - bm).amax() < 1e-15);
        let a2 = Matrix::<2, 2>::new(2.0, 0.5, 0.5, 1.0);
        let f2 = SpdFactor::new(&a2).unwrap();
        assert!((f2.inverse() * a2 - Matrix::<2, 2>::identity()).amax() < 1e-15);
        // Five dimensions still go through L D L^T.
        let a5 = Matrix::<5, 5>::identity() * 2.0;
        let r5 = Vector::<5>::from_element(1.0);
        assert_eq!(solve_spd(&a5, &r5).unwrap(), r5 * 0.5);
    }
}
