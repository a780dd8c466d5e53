//! Cooperative potentials on an edge or a leader link: `V(e)` of the cooperative error `e`
//! (eqs 24, 30 and the scaled potential of Section 6).
//!
//! The error convention is the paper's: on edge (i, j) seen from i, `e = z_i - z_j + z*_ij`
//! (IDA-PBC, eq. 24) or `e = r_i - r_js + (lambda/2) z*_ij = -r_hat_jsi` (r-PBC, eq. 30).
//! The cooperative force on agent i is `-dV/de` (IDA-PBC) and `tau_jsi = dV/d(r_hat) = -dV/de`
//! (r-PBC, eq. 31; the potential is even, so both read the same).

mod quadratic;
mod scaled;

pub use quadratic::Quadratic;
pub use scaled::{Scaled, ScaledProfile};

use crate::model::{Matrix, Vector};

/// An even, non-negative potential `V(e)` with `V(0) = 0` on an `L`-dimensional error.
///
/// `gradient` and `hessian` are called inside the control step and in the scattering solve:
/// they must not allocate.
pub trait EdgePotential<const L: usize> {
    /// `V(e)` (J, or r-units^2 for r-PBC).
    fn value(&self, e: &Vector<L>) -> f64;
    /// `dV/de`; odd in `e`, so the coupling it defines is passive (Section 5.2).
    fn gradient(&self, e: &Vector<L>) -> Vector<L>;
    /// `d^2V/de^2`, for Newton solves of the scattering loop.
    fn hessian(&self, e: &Vector<L>) -> Matrix<L, L>;
}
