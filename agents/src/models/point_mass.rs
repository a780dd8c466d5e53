//! A point mass in the cooperative space: the feedback-linearised Elisa-3 (Section 7: M = I_2,
//! J = F = I_2), or any agent whose input is a commanded acceleration times a mass.

use crate::model::{Matrix, MechanicalModel, Vector};

/// Point mass with `L` coordinates, no potential, fully actuated: `m q_ddot = tau`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMass<const L: usize> {
    /// Mass (kg); 1 for the normalised feedback-linearised robot.
    pub mass: f64,
}

impl<const L: usize> MechanicalModel<L, L, L> for PointMass<L> {
    fn kind(&self) -> &'static str {
        "point-mass"
    }
    fn mass_matrix(&self, _q: &Vector<L>) -> Matrix<L, L> {
        Matrix::identity() * self.mass
    }
    fn mass_matrix_dot(&self, _q: &Vector<L>, _q_dot: &Vector<L>) -> Matrix<L, L> {
        Matrix::zeros()
    }
    fn kinetic_gradient(&self, _q: &Vector<L>, _q_dot: &Vector<L>) -> Vector<L> {
        Vector::zeros()
    }
    fn potential(&self, _q: &Vector<L>) -> f64 {
        0.0
    }
    fn potential_gradient(&self, _q: &Vector<L>) -> Vector<L> {
        Vector::zeros()
    }
    /// `dH/dq = 0` (no potential, a constant mass): the default's `dV/dq + 0` is `0 + 0 = 0`, the
    /// same bits, without the two calls.
    #[inline]
    fn hamiltonian_gradient(&self, _q: &Vector<L>, _q_dot: &Vector<L>) -> Vector<L> {
        Vector::zeros()
    }
    fn input_matrix(&self, _q: &Vector<L>) -> Matrix<L, L> {
        Matrix::identity()
    }
    fn end_effector(&self, q: &Vector<L>) -> Vector<L> {
        *q
    }
    fn jacobian(&self, _q: &Vector<L>) -> Matrix<L, L> {
        Matrix::identity()
    }
    fn jacobian_dot(&self, _q: &Vector<L>, _q_dot: &Vector<L>) -> Matrix<L, L> {
        Matrix::zeros()
    }
    /// `q_dot = p / m` without factoring `M = m I` at every call: the plant integrator asks for
    /// it at each of its RK4 stages (8 per period at two substeps), and the general Cholesky was
    /// a sixth of a point mass's step. In the plane (L = 2) this is the very arithmetic the
    /// Cholesky solve of `m I` does (the factor `sqrt(m) I`, the forward and the back
    /// substitution with its zero off-diagonal terms kept), so the result is the same to the
    /// bit, signed zeros included; other dimensions, and a mass that is not a positive finite
    /// number (which validation rules out), take the Cholesky itself.
    #[inline]
    fn velocity(&self, q: &Vector<L>, p: &Vector<L>) -> Vector<L> {
        let m = self.mass;
        if L != 2 || !(m > 0.0 && m.is_finite()) {
            return self
                .mass_matrix(q)
                .cholesky()
                .map(|c| c.solve(p))
                .unwrap_or(*p);
        }
        let mut v = *p;
        if m == 1.0 {
            // The normalised mass (the Elisa-3, every large generated network): the factor is
            // 1 and dividing by 1 is exact for every number, so the same steps without the four
            // divisions, which bound the integrator. (A separate path: with the divisions
            // merely skipped by a test, the compiler computes them anyway and selects.)
            let y0 = p[0];
            let y1 = (-y0) * 0.0 + p[1];
            v[0] = y0 - (0.0 + 0.0 * y1);
            v[1] = y1;
            return v;
        }
        // The factor's diagonal, and its off-diagonal entry 0 / sqrt(m).
        let (s, l10) = (m.sqrt(), 0.0 / m.sqrt());
        // Forward: y = L^-1 p (nalgebra: y0 = p0 / s, then p1 += (-y0) l10, y1 = p1 / s).
        let y0 = p[0] / s;
        let y1 = ((-y0) * l10 + p[1]) / s;
        // Back: x = L^-T y (x1 = (y1 - empty dot) / s; the dot of one term starts at 0).
        let x1 = (y1 - 0.0) / s;
        v[0] = (y0 - (0.0 + l10 * x1)) / s;
        v[1] = x1;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shortcut gives the Cholesky solve's bits for masses and momenta of every kind:
    /// large, small, negative, zeros of both signs, not finite.
    #[test]
    fn velocity_is_the_cholesky_solve_to_the_bit() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            -0.3,
            1e-300,
            -2.5e-310,
            7.3e12,
            -4e200,
            1.0 / 3.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let masses = [
            1.0,
            0.5,
            2.0,
            3.7,
            1e-3,
            1e9,
            0.0,
            -1.0,
            f64::INFINITY,
            f64::NAN,
        ];
        for mass in masses {
            let model = PointMass::<2> { mass };
            let q = Vector::<2>::zeros();
            for &a in &values {
                for &b in &values {
                    let p = Vector::<2>::new(a, b);
                    let want = model
                        .mass_matrix(&q)
                        .cholesky()
                        .map(|c| c.solve(&p))
                        .unwrap_or(p);
                    let got = model.velocity(&q, &p);
                    for i in 0..2 {
                        assert_eq!(
                            got[i].to_bits(),
                            want[i].to_bits(),
                            "mass {mass}, p = ({a}, {b}), entry {i}: {} against {}",
                            got[i],
                            want[i]
                        );
                    }
                }
            }
        }
    }
}
