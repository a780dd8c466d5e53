//! The simple mechanical system of paper eq. (1) as a trait.
//!
//! An agent has configuration `q` (n), momenta `p = M(q) q_dot` (n), inputs `tau` (m) entering
//! through `F(q)` (n x m), Hamiltonian `H = 1/2 p^T M^-1 p + V(q)` (eq. 1c) and generalised
//! end-effector coordinates `z(q)` (l) with Jacobian `J = dz/dq` (eq. 2).
//!
//! Everything the control laws need is a function of `(q, q_dot)` only (docs/algorithms.md 5.6):
//! no acceleration is ever measured.

use nalgebra::{SMatrix, SVector};

/// Column vector of fixed size.
pub type Vector<const R: usize> = SVector<f64, R>;
/// Matrix of fixed size.
pub type Matrix<const R: usize, const C: usize> = SMatrix<f64, R, C>;

/// The state-dependent terms a cooperative law needs at one `(q, q_dot)`, from
/// [`MechanicalModel::terms`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelTerms<const N: usize, const L: usize> {
    /// `M(q)`.
    pub mass: Matrix<N, N>,
    /// `dM/dt` along `q_dot`.
    pub mass_dot: Matrix<N, N>,
    /// `dH/dq` at fixed momentum (eq. 1c).
    pub dh_dq: Vector<N>,
    /// Its potential part `dV/dq` (the gravity torque `g(q)` of an arm).
    pub dv_dq: Vector<N>,
    /// `z(q)`.
    pub z: Vector<L>,
    /// `J(q)` (eq. 2).
    pub jac: Matrix<L, N>,
    /// `dJ/dt` along `q_dot`.
    pub jac_dot: Matrix<L, N>,
}

/// A simple mechanical system (paper eq. 1) with `N` configuration coordinates, `M` inputs and
/// `L` cooperative (end-effector) coordinates. Units are SI throughout.
///
/// Implementations must not allocate in any method: they are called inside the control step.
pub trait MechanicalModel<const N: usize, const M: usize, const L: usize> {
    /// Short name of the model kind, e.g. `"planar-arm-3"`.
    fn kind(&self) -> &'static str;

    /// Inertia matrix `M(q) = M(q)^T > 0` (kg, kg m, kg m^2 entries).
    fn mass_matrix(&self, q: &Vector<N>) -> Matrix<N, N>;

    /// Time derivative `dM/dt = sum_k dM/dq_k q_dot_k` along `q_dot`.
    fn mass_matrix_dot(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Matrix<N, N>;

    /// Kinetic part of `dH/dq` at fixed momentum `p = M q_dot`:
    /// `d/dq (1/2 p^T M^-1 p) = -1/2 [q_dot^T (dM/dq_k) q_dot]_k` (docs/algorithms.md 5).
    fn kinetic_gradient(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Vector<N>;

    /// Potential energy `V(q)` (J).
    fn potential(&self, q: &Vector<N>) -> f64;

    /// Gradient `dV/dq` (N or N m).
    fn potential_gradient(&self, q: &Vector<N>) -> Vector<N>;

    /// Input matrix `F(q)` (n x m); the identity for a fully actuated model.
    fn input_matrix(&self, q: &Vector<N>) -> Matrix<N, M>;

    /// Generalised end-effector coordinates `z(q)` (m).
    fn end_effector(&self, q: &Vector<N>) -> Vector<L>;

    /// End-effector Jacobian `J(q) = dz/dq` (eq. 2), `L x N`.
    fn jacobian(&self, q: &Vector<N>) -> Matrix<L, N>;

    /// Time derivative `dJ/dt = sum_k dJ/dq_k q_dot_k` along `q_dot`.
    fn jacobian_dot(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Matrix<L, N>;

    /// `M`, `dM/dt`, `dH/dq`, `dV/dq`, `z`, `J`, `dJ/dt` at once. The default asks each method in
    /// turn; a model with a one-pass algorithm (the Panda's recursive dynamics, the planar arm's
    /// closed form) overrides it so that a law's step walks the chain once instead of seven times.
    /// Inlined: out of line, its 22 numbers for a point mass came back through memory (2-3 % of
    /// a 1000-agent ring's profile).
    #[inline]
    fn terms(&self, q: &Vector<N>, q_dot: &Vector<N>) -> ModelTerms<N, L> {
        ModelTerms {
            mass: self.mass_matrix(q),
            mass_dot: self.mass_matrix_dot(q, q_dot),
            dh_dq: self.hamiltonian_gradient(q, q_dot),
            dv_dq: self.potential_gradient(q),
            z: self.end_effector(q),
            jac: self.jacobian(q),
            jac_dot: self.jacobian_dot(q, q_dot),
        }
    }

    /// `dH/dq` at fixed momentum: `dV/dq + kinetic_gradient` (eq. 1c).
    fn hamiltonian_gradient(&self, q: &Vector<N>, q_dot: &Vector<N>) -> Vector<N> {
        self.potential_gradient(q) + self.kinetic_gradient(q, q_dot)
    }

    /// Velocity `q_dot = M^-1 p` from the momenta (eq. 1). Where `M` does not factor (a broken
    /// model; `M > 0` is the contract) it is `p` itself. The default factors
    /// [`Self::mass_matrix`] (Cholesky).
    fn velocity(&self, q: &Vector<N>, p: &Vector<N>) -> Vector<N> {
        self.mass_matrix(q)
            .cholesky()
            .map(|c| c.solve(p))
            .unwrap_or(*p)
    }

    /// The right-hand side of eq. 1a at `(q, p)` but the input: `(q_dot, dH/dq)` with `q_dot` of
    /// [`Self::velocity`] and `dH/dq` at fixed `p`. The default asks the two methods in turn; a
    /// model that shares work between them (the planar arm's one trigonometric pass) overrides
    /// it. The plant integrator calls it at every RK4 stage; inlined there, so that its pair of
    /// vectors does not come back through memory.
    #[inline]
    fn velocity_and_gradient(&self, q: &Vector<N>, p: &Vector<N>) -> (Vector<N>, Vector<N>) {
        let q_dot = self.velocity(q, p);
        (q_dot, self.hamiltonian_gradient(q, &q_dot))
    }

    /// [`Self::velocity_and_gradient`] for states near the configuration `q0`, as an evaluator:
    /// the integrator takes one per step at the step's start, and its stages stay within a
    /// step's motion of it. A model may reuse what it computes at `q0` (the planar arm rotates
    /// its links' sines and cosines from there); the result equals
    /// [`Self::velocity_and_gradient`]'s to rounding. The default evaluates from scratch.
    fn velocity_and_gradient_near(
        &self,
        q0: &Vector<N>,
    ) -> impl Fn(&Vector<N>, &Vector<N>) -> (Vector<N>, Vector<N>) + '_ {
        let _ = q0;
        |q, p| self.velocity_and_gradient(q, p)
    }

    /// Total energy `H = 1/2 q_dot^T M q_dot + V(q)` (J), eq. 1c.
    fn energy(&self, q: &Vector<N>, q_dot: &Vector<N>) -> f64 {
        0.5 * q_dot.dot(&(self.mass_matrix(q) * q_dot)) + self.potential(q)
    }

    /// Points of the model's outline in the cooperative plane for plots (e.g. base, joints and tip
    /// of an arm). Writes at most `out.len()` points and returns how many it wrote. The default
    /// draws only the end effector.
    fn outline(&self, q: &Vector<N>, out: &mut [[f64; 2]]) -> usize {
        let z = self.end_effector(q);
        if out.is_empty() || L < 2 {
            return 0;
        }
        out[0] = [z[0], z[1]];
        1
    }
}
