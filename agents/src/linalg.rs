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

    /// `A^-1 B`, column by column.
    pub fn solve_matrix<const C: usize>(&self, b: &Matrix<N, C>) -> Matrix<N, C> {
        let mut x = Matrix::<N, C>::zeros();
        for c in 0..C {
            x.set_column(c, &self.solve(&b.column(c).into_owned()));
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!((a * f.solve_matrix(&bm) - bm).amax() < 1e-15);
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
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..200 {
            let b = Matrix::<5, 5>::from_fn(|_, _| next() * 4.0);
            let a = b * b.transpose() + Matrix::<5, 5>::identity();
            let rhs = Vector::<5>::from_fn(|_, _| next());
            let x = Ldlt::new(&a).unwrap().solve(&rhs);
            let want = a.cholesky().unwrap().solve(&rhs);
            assert!((x - want).amax() <= 1e-12 * (1.0 + want.amax()));
        }
    }
}
