//! The planar arm's closed form against the generic chain-point path (to 1e-12) and against
//! finite differences, for N = 1..5 links of unequal parameters on a base away from the origin.

mod common;

use common::*;
use coop_agents::models::planar_arm::generic::GenericPlanarArm;
use coop_agents::models::planar_arm::Link;
use coop_agents::models::PlanarArm;
use coop_agents::{Matrix, MechanicalModel, Vector};
use rand::Rng;

/// An arm with random unequal links and base.
fn random_arm<const N: usize>(seed: u64) -> PlanarArm<N> {
    let mut r = rng(seed);
    let links = std::array::from_fn(|_| Link {
        length: r.random_range(0.2..0.8),
        mass: r.random_range(0.3..3.0),
        inertia: r.random_range(0.005..0.1),
    });
    PlanarArm {
        links,
        base: [r.random_range(-1.5..1.5), r.random_range(-1.0..1.0)],
        gravity: G,
    }
}

/// `|got - want| <= 1e-12 (1 + |want|_max)`, entry by entry.
fn close<const R: usize, const C: usize>(what: &str, got: &Matrix<R, C>, want: &Matrix<R, C>) {
    let tol = 1e-12 * (1.0 + want.amax());
    assert!(
        (got - want).amax() <= tol,
        "{what}: closed form {got} vs generic {want} (tolerance {tol:e})"
    );
}

fn close_scalar(what: &str, got: f64, want: f64) {
    let tol = 1e-12 * (1.0 + want.abs());
    assert!(
        (got - want).abs() <= tol,
        "{what}: closed form {got} vs generic {want}"
    );
}

/// Every term of the closed form equals the generic path's at `count` random states.
fn closed_form_matches_generic<const N: usize>(seed: u64, count: usize) {
    let arm = random_arm::<N>(seed);
    let reference = GenericPlanarArm(arm);
    let mut r = rng(seed + 1000);
    for _ in 0..count {
        let q = random_vector::<N>(&mut r, std::f64::consts::PI);
        let q_dot = random_vector::<N>(&mut r, 3.0);
        close("M", &arm.mass_matrix(&q), &reference.mass_matrix(&q));
        close(
            "dM/dt",
            &arm.mass_matrix_dot(&q, &q_dot),
            &reference.mass_matrix_dot(&q, &q_dot),
        );
        close(
            "kinetic gradient",
            &arm.kinetic_gradient(&q, &q_dot),
            &reference.kinetic_gradient(&q, &q_dot),
        );
        close_scalar("V", arm.potential(&q), reference.potential(&q));
        close(
            "dV/dq",
            &arm.potential_gradient(&q),
            &reference.potential_gradient(&q),
        );
        close(
            "dH/dq",
            &arm.hamiltonian_gradient(&q, &q_dot),
            &reference.hamiltonian_gradient(&q, &q_dot),
        );
        close("z", &arm.end_effector(&q), &reference.end_effector(&q));
        close("J", &arm.jacobian(&q), &reference.jacobian(&q));
        close(
            "dJ/dt",
            &arm.jacobian_dot(&q, &q_dot),
            &reference.jacobian_dot(&q, &q_dot),
        );
        close_scalar("H", arm.energy(&q, &q_dot), reference.energy(&q, &q_dot));

        // The one-call bundle and the plant's right-hand side agree with the generic methods.
        let (t, g) = (arm.terms(&q, &q_dot), reference.terms(&q, &q_dot));
        close("terms.mass", &t.mass, &g.mass);
        close("terms.mass_dot", &t.mass_dot, &g.mass_dot);
        close("terms.dh_dq", &t.dh_dq, &g.dh_dq);
        close("terms.dv_dq", &t.dv_dq, &g.dv_dq);
        close("terms.z", &t.z, &g.z);
        close("terms.jac", &t.jac, &g.jac);
        close("terms.jac_dot", &t.jac_dot, &g.jac_dot);
        let p = reference.mass_matrix(&q) * q_dot;
        let (v, dh) = arm.velocity_and_gradient(&q, &p);
        let (v_ref, dh_ref) = reference.velocity_and_gradient(&q, &p);
        close("velocity", &v, &v_ref);
        close("velocity", &v, &q_dot);
        close("dH/dq at fixed p", &dh, &dh_ref);

        // M exactly symmetric (the closed form mirrors its upper triangle).
        let m = arm.mass_matrix(&q);
        assert_eq!(m, m.transpose(), "M symmetric");
        let md = arm.mass_matrix_dot(&q, &q_dot);
        assert_eq!(md, md.transpose(), "dM/dt symmetric");

        // The outline ends at the tip.
        let mut outline = [[0.0; 2]; 8];
        let n = arm.outline(&q, &mut outline);
        assert_eq!(n, N + 1);
        assert_eq!(outline[0], arm.base);
        let tip = arm.end_effector(&q);
        assert!((outline[N][0] - tip[0]).abs() < 1e-14 && (outline[N][1] - tip[1]).abs() < 1e-14);
    }
}

#[test]
fn closed_form_matches_the_generic_path_for_one_to_five_links() {
    closed_form_matches_generic::<1>(11, 300);
    closed_form_matches_generic::<2>(12, 300);
    closed_form_matches_generic::<3>(13, 300);
    closed_form_matches_generic::<4>(14, 300);
    closed_form_matches_generic::<5>(15, 300);
    // The paper's uniform arm too.
    let arm = paper_arm();
    let reference = GenericPlanarArm(arm);
    let mut r = rng(16);
    for _ in 0..200 {
        let q = random_vector::<3>(&mut r, 3.0);
        let q_dot = random_vector::<3>(&mut r, 2.0);
        let (t, g) = (arm.terms(&q, &q_dot), reference.terms(&q, &q_dot));
        close("paper arm M", &t.mass, &g.mass);
        close("paper arm dH/dq", &t.dh_dq, &g.dh_dq);
        close("paper arm dM/dt", &t.mass_dot, &g.mass_dot);
    }
}

#[test]
fn closed_form_derivatives_match_finite_differences_for_one_to_five_links() {
    // J, dJ/dt, dM/dt, the kinetic gradient (of 1/2 p^T M^-1 p at fixed p) and dV/dq.
    check_model_derivatives(&random_arm::<1>(21), 21, 100);
    check_model_derivatives(&random_arm::<2>(22), 22, 100);
    check_model_derivatives(&random_arm::<3>(23), 23, 100);
    check_model_derivatives(&random_arm::<4>(24), 24, 100);
    check_model_derivatives(&random_arm::<5>(25), 25, 100);
    // The reference path stays checked on its own.
    check_model_derivatives(&GenericPlanarArm(random_arm::<4>(26)), 26, 50);
}

#[test]
fn closed_form_energy_is_half_q_dot_m_q_dot_plus_v() {
    let arm = random_arm::<4>(31);
    let mut r = rng(32);
    for _ in 0..100 {
        let q = random_vector::<4>(&mut r, 3.0);
        let q_dot = random_vector::<4>(&mut r, 3.0);
        let want = 0.5 * q_dot.dot(&(arm.mass_matrix(&q) * q_dot)) + arm.potential(&q);
        close_scalar("H", arm.energy(&q, &q_dot), want);
    }
    // dV/dq is the gradient of V (finite differences, done above) and V at q = 0 is known:
    // every centre of mass at the base height.
    let zero = Vector::<4>::zeros();
    let mass: f64 = arm.links.iter().map(|l| l.mass).sum();
    close_scalar("V(0)", arm.potential(&zero), G * mass * arm.base[1]);
}

/// The plant's evaluator near a configuration equals `velocity_and_gradient` to rounding, at
/// offsets of a step's motion (the rotated sines and cosines) and beyond the offset limit (its
/// own evaluation), for N = 1..5.
fn near_evaluator_matches<const N: usize>(seed: u64) {
    let arm = random_arm::<N>(seed);
    let mut r = rng(seed + 500);
    for i in 0..300 {
        let q0 = random_vector::<N>(&mut r, 20.0);
        let p = random_vector::<N>(&mut r, 3.0);
        // Three scales: a 1 kHz step's motion, near the limit, and far beyond it.
        let scale = [1e-3, 0.02, 1.0][i % 3];
        let q = q0 + random_vector::<N>(&mut r, scale);
        let near = arm.velocity_and_gradient_near(&q0);
        let (got, want) = (near(&q, &p), arm.velocity_and_gradient(&q, &p));
        for (what, g, w) in [("q_dot", got.0, want.0), ("dH/dq", got.1, want.1)] {
            let tol = 1e-13 * (1.0 + w.amax());
            assert!(
                (g - w).amax() <= tol,
                "N = {N}, {what} near q0 = {q0} at q = {q}: {g} vs {w}"
            );
        }
        // At q0 itself the rotation is the identity: bit for bit.
        assert_eq!(near(&q0, &p), arm.velocity_and_gradient(&q0, &p));
    }
}

#[test]
fn the_plants_near_evaluator_matches_a_fresh_evaluation_for_one_to_five_links() {
    near_evaluator_matches::<1>(41);
    near_evaluator_matches::<2>(42);
    near_evaluator_matches::<3>(43);
    near_evaluator_matches::<4>(44);
    near_evaluator_matches::<5>(45);
}
