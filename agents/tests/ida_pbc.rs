//! Cooperative IDA-PBC (Thm 1, eq. 19): the UAV solution's matching conditions (10), (11),
//! Assumption 1 for its cooperative coordinates, and conservation / decrease of H_d.

mod common;

use common::*;
use coop_agents::laws::{GravityCompensation, IdaPbc, IdaPbcSolution, UavJ2, UavSolution};
use coop_agents::models::UavCoordinates;
use coop_agents::plant::PlantState;
use coop_agents::{Matrix, MechanicalModel, Vector};

fn uav_solution(j2: UavJ2, damping: f64) -> UavSolution {
    let (k1, k2, k3) = UAV_GAINS;
    UavSolution {
        k1,
        k2,
        k3,
        epsilon: 0.1,
        gravity: G,
        damping: Vector::<2>::repeat(damping),
        j2,
    }
}

/// Residual of the kinetic matching condition (10) with M = I:
/// `F_perp ( -Md d/dq(p^T Md^-1 p) + 2 J2 Md^-1 p )`.
fn kinetic_matching_residual(sol: &UavSolution, q: &Vector<3>, p: &Vector<3>) -> f64 {
    let model = uav_assumption1();
    let md = sol.md(q[2]);
    let u = md.cholesky().unwrap().solve(p);
    let d_kin = IdaPbcSolution::<3, 2, 2, _>::desired_kinetic_gradient(sol, &model, q, p) * 2.0;
    let j2 = IdaPbcSolution::<3, 2, 2, coop_agents::models::Uav>::gyroscopic(sol, q, p);
    (model.input_annihilator(q) * (-(md * d_kin) + j2 * u * 2.0))[0]
}

#[test]
fn uav_gains_are_admissible() {
    let sol = uav_solution(UavJ2::Corrected, 1.0);
    assert!(
        sol.g_gain() > 0.0,
        "k1 - eps k2 = {} must be > 0",
        sol.g_gain()
    );
    for i in 0..=200 {
        let q3 = -std::f64::consts::PI + i as f64 * std::f64::consts::TAU / 200.0;
        assert!(
            sol.md(q3).cholesky().is_some(),
            "Md must be positive definite at q3 = {q3}"
        );
    }
}

#[test]
fn uav_matching_conditions_hold_with_the_corrected_j2_and_fail_as_printed() {
    let corrected = uav_solution(UavJ2::Corrected, 1.0);
    let printed = uav_solution(UavJ2::AsPrinted, 1.0);
    let model = uav_assumption1();
    let mut r = rng(21);
    let mut worst_printed: f64 = 0.0;
    for _ in 0..500 {
        let q = random_vector::<3>(&mut r, 1.2);
        let p = random_vector::<3>(&mut r, 3.0);
        let res = kinetic_matching_residual(&corrected, &q, &p);
        assert!(res.abs() < 1e-9, "kinetic matching (10) residual {res}");
        worst_printed = worst_printed.max(kinetic_matching_residual(&printed, &q, &p).abs());
        // Potential matching (11): F_perp (dV/dq - Md M^-1 dVs/dq) = 0.
        let dvs = IdaPbcSolution::<3, 2, 2, coop_agents::models::Uav>::local_potential_gradient(
            &corrected, &q,
        );
        let res = (model.input_annihilator(&q)
            * (model.potential_gradient(&q) - corrected.md(q[2]) * dvs))[0];
        assert!(res.abs() < 1e-9, "potential matching (11) residual {res}");
        // J2 is skew.
        let j2 =
            IdaPbcSolution::<3, 2, 2, coop_agents::models::Uav>::gyroscopic(&corrected, &q, &p);
        assert!((j2 + j2.transpose()).amax() < 1e-15);
    }
    assert!(
        worst_printed > 1e-2,
        "the printed J2 must violate (10); worst residual {worst_printed}"
    );
}

#[test]
fn assumption_1_holds_for_the_cooperative_coordinates_not_for_the_landing_gear() {
    let sol = uav_solution(UavJ2::Corrected, 1.0);
    let gear = paper_uav(UavCoordinates::LandingGear);
    let coop = uav_assumption1();
    let mut r = rng(22);
    let mut worst_gear: f64 = 0.0;
    for _ in 0..200 {
        let q = random_vector::<3>(&mut r, 1.2);
        // F_perp Md M^-1 J^T, M = I.
        let a1 = coop.input_annihilator(&q) * sol.md(q[2]) * coop.jacobian(&q).transpose();
        assert!(a1.amax() < 1e-12, "Assumption 1 residual {a1}");
        let a1 = gear.input_annihilator(&q) * sol.md(q[2]) * gear.jacobian(&q).transpose();
        worst_gear = worst_gear.max(a1.amax());
    }
    assert!(
        worst_gear > 0.1,
        "the landing gear point violates Assumption 1: {worst_gear}"
    );
    // Both agree when upright.
    let q = Vector::<3>::new(0.8, 1.5, 0.0);
    assert_eq!(coop.end_effector(&q), gear.end_effector(&q));
}

/// Closed loop of one agent with a leader potential Vc = 1/2 |z - z*|_B^2, the control evaluated
/// inside every RK4 stage (continuous time), returning H_d along the trajectory.
fn closed_loop_hd<const N: usize, const M: usize, Mo, S>(
    model: &Mo,
    law: &IdaPbc<S>,
    q0: Vector<N>,
    b: Vector<2>,
    z_star: Vector<2>,
    dt: f64,
    steps: usize,
) -> Vec<f64>
where
    Mo: MechanicalModel<N, M, 2>,
    S: IdaPbcSolution<N, M, 2, Mo>,
{
    let hd = |x: &PlantState<N>| {
        let q_dot = x.velocity(model);
        let prep = law.prepare(model, &x.q, &q_dot);
        let e = prep.z - z_star;
        let dvc = e.component_mul(&b);
        law.torque(model, &prep, &dvc).hd_local + 0.5 * e.dot(&dvc)
    };
    let f = |x: &PlantState<N>| {
        let q_dot = x.velocity(model);
        let prep = law.prepare(model, &x.q, &q_dot);
        let dvc = (prep.z - z_star).component_mul(&b);
        let tau = law.torque(model, &prep, &dvc).tau;
        coop_agents::plant::derivative(model, x, &tau)
    };
    let mut x = PlantState::from_velocity(model, q0, Vector::zeros());
    let mut out = vec![hd(&x)];
    let add = |a: &PlantState<N>, b: &PlantState<N>, s: f64| PlantState {
        q: a.q + b.q * s,
        p: a.p + b.p * s,
    };
    for _ in 0..steps {
        let k1 = f(&x);
        let k2 = f(&add(&x, &k1, dt / 2.0));
        let k3 = f(&add(&x, &k2, dt / 2.0));
        let k4 = f(&add(&x, &k3, dt));
        x.q += (k1.q + (k2.q + k3.q) * 2.0 + k4.q) * (dt / 6.0);
        x.p += (k1.p + (k2.p + k3.p) * 2.0 + k4.p) * (dt / 6.0);
        out.push(hd(&x));
    }
    out
}

#[test]
fn uav_hd_is_conserved_without_damping_and_never_rises_with_damping() {
    let model = uav_assumption1();
    let (b, z_star) = (Vector::<2>::new(0.5, 1.0), Vector::<2>::new(0.3, 0.2));
    let q0 = Vector::<3>::new(0.8, 1.5, 0.15);
    let conserved = closed_loop_hd(
        &model,
        &IdaPbc::new(uav_solution(UavJ2::Corrected, 0.0)),
        q0,
        b,
        z_star,
        1e-3,
        5000,
    );
    let drift = conserved
        .iter()
        .map(|h| (h - conserved[0]).abs())
        .fold(0.0, f64::max);
    assert!(
        drift < 1e-8,
        "Kv = 0: H_d must be conserved, drifted {drift}"
    );
    let printed = closed_loop_hd(
        &model,
        &IdaPbc::new(uav_solution(UavJ2::AsPrinted, 0.0)),
        q0,
        b,
        z_star,
        1e-3,
        5000,
    );
    let drift_printed = printed
        .iter()
        .map(|h| (h - printed[0]).abs())
        .fold(0.0, f64::max);
    assert!(
        drift_printed > 1e3 * drift.max(1e-12),
        "the printed J2 drifts H_d: {drift_printed}"
    );
    let damped = closed_loop_hd(
        &model,
        &IdaPbc::new(uav_solution(UavJ2::Corrected, 1.0)),
        q0,
        b,
        z_star,
        1e-3,
        5000,
    );
    let worst_rise = damped
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        worst_rise < 1e-10,
        "Kv > 0: H_d rose by {worst_rise} in one step"
    );
    assert!(damped.last().unwrap() < &(0.5 * damped[0]));
}

#[test]
fn arm_gravity_compensation_conserves_hd_without_damping() {
    let model = paper_arm();
    let (b, z_star) = (Vector::<2>::new(6.0, 6.0), Vector::<2>::new(0.9, 0.4));
    let q0 = Vector::<3>::new(2.02, -0.59, -1.46);
    let law0 = IdaPbc::new(GravityCompensation::<3> {
        damping: Vector::zeros(),
    });
    let conserved = closed_loop_hd(&model, &law0, q0, b, z_star, 5e-4, 6000);
    let drift = conserved
        .iter()
        .map(|h| (h - conserved[0]).abs())
        .fold(0.0, f64::max);
    assert!(
        drift < 1e-7 * conserved[0].abs().max(1.0),
        "Kv = 0: H_d drifted {drift}"
    );
    let law = IdaPbc::new(GravityCompensation::<3> {
        damping: Vector::repeat(5.0),
    });
    let damped = closed_loop_hd(&model, &law, q0, b, z_star, 5e-4, 6000);
    let worst_rise = damped
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(worst_rise < 1e-10, "Kv > 0: H_d rose by {worst_rise}");
}

#[test]
fn gravity_compensation_equals_the_general_formula() {
    // With Md = M and J2 = 0 the general eq. 19 must give the shortcut's torque.
    struct General(GravityCompensation<3>);
    impl<Mo: MechanicalModel<3, 3, 2>> IdaPbcSolution<3, 3, 2, Mo> for General {
        fn desired_inertia(&self, m: &Mo, q: &Vector<3>) -> Matrix<3, 3> {
            self.0.desired_inertia(m, q)
        }
        fn desired_kinetic_gradient(&self, m: &Mo, q: &Vector<3>, p: &Vector<3>) -> Vector<3> {
            self.0.desired_kinetic_gradient(m, q, p)
        }
        fn gyroscopic(&self, q: &Vector<3>, p: &Vector<3>) -> Matrix<3, 3> {
            IdaPbcSolution::<3, 3, 2, Mo>::gyroscopic(&self.0, q, p)
        }
        fn local_potential(&self, q: &Vector<3>) -> f64 {
            IdaPbcSolution::<3, 3, 2, Mo>::local_potential(&self.0, q)
        }
        fn local_potential_gradient(&self, q: &Vector<3>) -> Vector<3> {
            IdaPbcSolution::<3, 3, 2, Mo>::local_potential_gradient(&self.0, q)
        }
        fn damping(&self) -> Matrix<3, 3> {
            IdaPbcSolution::<3, 3, 2, Mo>::damping(&self.0)
        }
        fn input_pseudo_inverse(&self, m: &Mo, q: &Vector<3>) -> Matrix<3, 3> {
            self.0.input_pseudo_inverse(m, q)
        }
    }
    let model = paper_arm();
    let gc = GravityCompensation::<3> {
        damping: Vector::repeat(5.0),
    };
    let (fast, general) = (IdaPbc::new(gc), IdaPbc::new(General(gc)));
    let mut r = rng(23);
    for _ in 0..100 {
        let (q, q_dot, dvc) = (
            random_vector::<3>(&mut r, 2.0),
            random_vector::<3>(&mut r, 2.0),
            random_vector::<2>(&mut r, 3.0),
        );
        let a = fast.torque(&model, &fast.prepare(&model, &q, &q_dot), &dvc);
        let b = general.torque(&model, &general.prepare(&model, &q, &q_dot), &dvc);
        assert!((a.tau - b.tau).amax() < 1e-10 && (a.hd_local - b.hd_local).abs() < 1e-10);
    }
}
