//! Shared fixtures for the agents tests: the paper's models and seeded random states.
#![allow(dead_code)]

use coop_agents::models::planar_arm::Link;
use coop_agents::models::{PlanarArm, Uav, UavCoordinates};
use coop_agents::{Matrix, MechanicalModel, Vector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const G: f64 = 9.81;

/// Section 6 arm: l = 0.5 m, m = 2 kg, I = 0.05 kg m^2, with a base offset.
pub fn paper_arm() -> PlanarArm<3> {
    PlanarArm::uniform(
        Link {
            length: 0.5,
            mass: 2.0,
            inertia: 0.05,
        },
        [0.3, -0.2],
        G,
    )
}

pub fn paper_uav(coordinates: UavCoordinates) -> Uav {
    Uav {
        epsilon: 0.1,
        gravity: G,
        coordinates,
    }
}

pub const UAV_GAINS: (f64, f64, f64) = (2.0, 6.67, 1.02);

pub fn uav_assumption1() -> Uav {
    let (k1, k2, k3) = UAV_GAINS;
    paper_uav(UavCoordinates::Assumption1 { k1, k2, k3 })
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn random_vector<const N: usize>(rng: &mut ChaCha8Rng, scale: f64) -> Vector<N> {
    Vector::<N>::from_fn(|_, _| rng.random_range(-scale..scale))
}

/// Central difference of a vector function along direction `dir`.
pub fn fd_vec<const N: usize, const R: usize>(
    f: impl Fn(&Vector<N>) -> Vector<R>,
    q: &Vector<N>,
    dir: &Vector<N>,
    h: f64,
) -> Vector<R> {
    (f(&(q + dir * h)) - f(&(q - dir * h))) / (2.0 * h)
}

/// Central difference of a matrix function along direction `dir`.
pub fn fd_mat<const N: usize, const R: usize, const C: usize>(
    f: impl Fn(&Vector<N>) -> Matrix<R, C>,
    q: &Vector<N>,
    dir: &Vector<N>,
    h: f64,
) -> Matrix<R, C> {
    (f(&(q + dir * h)) - f(&(q - dir * h))) / (2.0 * h)
}

/// Gradient of a scalar function by central differences.
pub fn fd_grad<const N: usize>(f: impl Fn(&Vector<N>) -> f64, q: &Vector<N>, h: f64) -> Vector<N> {
    Vector::<N>::from_fn(|k, _| {
        let mut e = Vector::<N>::zeros();
        e[k] = h;
        (f(&(q + e)) - f(&(q - e))) / (2.0 * h)
    })
}

/// Checks J, dJ/dt, dM/dt, the kinetic gradient, dV/dq and M's symmetry/positivity of a model
/// against finite differences at `count` random states.
pub fn check_model_derivatives<const N: usize, const M: usize, const L: usize>(
    model: &impl MechanicalModel<N, M, L>,
    seed: u64,
    count: usize,
) {
    let mut r = rng(seed);
    let h = 1e-6;
    for _ in 0..count {
        let q = random_vector::<N>(&mut r, 2.5);
        let q_dot = random_vector::<N>(&mut r, 2.0);
        let name = model.kind();
        // J = dz/dq (eq. 2): J q_dot is the directional derivative of z.
        let jz = model.jacobian(&q) * q_dot;
        let fd = fd_vec(|x| model.end_effector(x), &q, &q_dot, h);
        assert!(
            (jz - fd).amax() < 1e-7,
            "{name}: J q_dot {jz} vs finite difference {fd}"
        );
        // dJ/dt and dM/dt along q_dot.
        let fd = fd_mat(|x| model.jacobian(x), &q, &q_dot, h);
        assert!(
            (model.jacobian_dot(&q, &q_dot) - fd).amax() < 1e-7,
            "{name}: dJ/dt"
        );
        let fd = fd_mat(|x| model.mass_matrix(x), &q, &q_dot, h);
        assert!(
            (model.mass_matrix_dot(&q, &q_dot) - fd).amax() < 1e-7,
            "{name}: dM/dt"
        );
        // Kinetic part of dH/dq at fixed p: d/dq (1/2 p^T M(q)^-1 p).
        let p = model.mass_matrix(&q) * q_dot;
        let kinetic =
            |x: &Vector<N>| 0.5 * p.dot(&model.mass_matrix(x).cholesky().unwrap().solve(&p));
        let fd = fd_grad(kinetic, &q, h);
        assert!(
            (model.kinetic_gradient(&q, &q_dot) - fd).amax() < 1e-6,
            "{name}: kinetic gradient {} vs {fd}",
            model.kinetic_gradient(&q, &q_dot)
        );
        let fd = fd_grad(|x| model.potential(x), &q, h);
        assert!(
            (model.potential_gradient(&q) - fd).amax() < 1e-6,
            "{name}: dV/dq"
        );
        let m = model.mass_matrix(&q);
        assert!((m - m.transpose()).amax() < 1e-14, "{name}: M symmetric");
        assert!(m.cholesky().is_some(), "{name}: M positive definite");
    }
}
