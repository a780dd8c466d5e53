//! Checks of the Panda model (`coop_agents::models::panda`) by finite differences, energy
//! conservation and against the Gaz et al. parameter set. The Pinocchio comparison lives in
//! coop-tests (`tests/tests/panda_pinocchio.rs`).

use std::path::PathBuf;

use coop_agents::models::panda::reflected_inertia::FRANKA_REFLECTED_INERTIA;
use coop_agents::models::panda::{
    limits, FlangeHeightPotential, PandaModel, PandaModelError, PandaParameters, RigidBodyInertia,
    PANDA_LINKS,
};
use coop_agents::{Matrix, MechanicalModel, Vector};
use nalgebra::Rotation3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn urdf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/panda/panda.urdf")
}

fn urdf_model() -> PandaModel {
    PandaModel::from_urdf_file(urdf_path()).expect("panda.urdf loads")
}

/// Seeded states inside the joint position and velocity limits.
fn states(seed: u64, count: usize) -> Vec<(Vector<7>, Vector<7>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let q =
                Vector::<7>::from_fn(|i, _| rng.random_range(limits::Q_MIN[i]..limits::Q_MAX[i]));
            let v = Vector::<7>::from_fn(|i, _| {
                rng.random_range(-limits::Q_DOT_MAX[i]..limits::Q_DOT_MAX[i])
            });
            (q, v)
        })
        .collect()
}

fn unit(k: usize) -> Vector<7> {
    Vector::<7>::from_fn(|i, _| if i == k { 1.0 } else { 0.0 })
}

/// `-1/2 q_dot^T dM/dq_k q_dot` for every k, each `dM/dq_k` by a central difference of `M`.
fn kinetic_gradient_by_differences(model: &PandaModel, q: &Vector<7>, v: &Vector<7>) -> Vector<7> {
    let h = 1e-6;
    Vector::<7>::from_fn(|k, _| {
        let dm = (model.mass_matrix(&(q + unit(k) * h)) - model.mass_matrix(&(q - unit(k) * h)))
            / (2.0 * h);
        -0.5 * v.dot(&(dm * v))
    })
}

/// Step for a central difference along `dir` with `h |dir|` = 1e-6 (docs/algorithms.md 5.5).
fn step(dir: &Vector<7>) -> f64 {
    1e-6 / dir.norm()
}

#[test]
fn kind_names_the_parameter_set() {
    let urdf = urdf_model();
    let gaz = PandaModel::gaz_identified();
    assert_eq!(urdf.parameters(), PandaParameters::Urdf);
    assert_eq!(urdf.kind(), "panda-urdf");
    assert_eq!(gaz.parameters(), PandaParameters::GazIdentified);
    assert_eq!(gaz.kind(), "panda-gaz2019");
}

#[test]
fn flange_jacobian_matches_finite_differences_of_forward_kinematics() {
    for model in [urdf_model(), PandaModel::gaz_identified()] {
        let mut worst = 0.0_f64;
        for (q, _) in states(1, 20) {
            let j = model.flange_jacobian(&q);
            for k in 0..7 {
                let h = 1e-6;
                let plus = model.flange_pose(&(q + unit(k) * h));
                let minus = model.flange_pose(&(q - unit(k) * h));
                let lin = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
                let rel: Rotation3<f64> = plus.rotation.to_rotation_matrix()
                    * minus.rotation.to_rotation_matrix().inverse();
                // vee of the skew part: sin(angle) axis, exact to O(h^3) (acos of the trace
                // would lose half the digits at this small angle).
                let r = rel.matrix();
                let skew = nalgebra::Vector3::new(
                    r[(2, 1)] - r[(1, 2)],
                    r[(0, 2)] - r[(2, 0)],
                    r[(1, 0)] - r[(0, 1)],
                ) * 0.5;
                let ang = skew / (2.0 * h);
                let col = j.column(k);
                worst = worst
                    .max((col.fixed_rows::<3>(0) - lin).amax())
                    .max((col.fixed_rows::<3>(3) - ang).amax());
            }
        }
        println!("{}: max |J - FD(FK)| = {worst:.2e}", model.kind());
        assert!(
            worst < 1e-8,
            "{}: J vs FK differences {worst:e}",
            model.kind()
        );
    }
}

#[test]
fn cooperative_jacobian_is_the_derivative_of_z() {
    let model = urdf_model();
    for (q, _) in states(2, 10) {
        let j = model.jacobian(&q);
        for k in 0..7 {
            let h = 1e-6;
            let fd = (model.end_effector(&(q + unit(k) * h))
                - model.end_effector(&(q - unit(k) * h)))
                / (2.0 * h);
            assert!((j.column(k) - fd).amax() < 1e-8);
        }
        let p = model.flange_position(&q);
        assert_eq!(model.end_effector(&q), Vector::<2>::new(p.x, p.y));
        assert_eq!(model.input_matrix(&q), Matrix::<7, 7>::identity());
    }
}

#[test]
fn jacobian_dot_matches_directional_central_differences() {
    let model = urdf_model();
    let mut worst = 0.0_f64;
    for (q, v) in states(3, 20) {
        let h = step(&v);
        let fd =
            (model.flange_jacobian(&(q + v * h)) - model.flange_jacobian(&(q - v * h))) / (2.0 * h);
        worst = worst.max((model.flange_jacobian_dot(&q, &v) - fd).amax());
        let fd2 = (model.jacobian(&(q + v * h)) - model.jacobian(&(q - v * h))) / (2.0 * h);
        assert!((model.jacobian_dot(&q, &v) - fd2).amax() < 1e-8);
        let fd3 = (model.position_jacobian(&(q + v * h)) - model.position_jacobian(&(q - v * h)))
            / (2.0 * h);
        assert!((model.position_jacobian_dot(&q, &v) - fd3).amax() < 1e-8);
    }
    println!("max |dJ/dt - FD| = {worst:.2e}");
    assert!(worst < 1e-8, "dJ/dt vs FD {worst:e}");
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for model in [urdf_model(), PandaModel::gaz_identified()] {
        let mut min_eig = f64::INFINITY;
        for (q, _) in states(4, 50) {
            let m = model.mass_matrix(&q);
            assert_eq!(m, m.transpose(), "M is exactly symmetric");
            assert!(m.cholesky().is_some(), "M > 0 at {q:?}");
            min_eig = min_eig.min(m.symmetric_eigenvalues().min());
        }
        println!(
            "{}: min eigenvalue of M over 50 states = {min_eig:.4e} kg m^2",
            model.kind()
        );
        assert!(min_eig > 0.0);
    }
}

#[test]
fn mass_matrix_dot_matches_directional_central_differences() {
    for model in [urdf_model(), PandaModel::gaz_identified()] {
        let mut worst = 0.0_f64;
        for (q, v) in states(5, 20) {
            let h = step(&v);
            let fd =
                (model.mass_matrix(&(q + v * h)) - model.mass_matrix(&(q - v * h))) / (2.0 * h);
            worst = worst.max((model.mass_matrix_dot(&q, &v) - fd).amax());
        }
        println!("{}: max |dM/dt - FD| = {worst:.2e}", model.kind());
        assert!(worst < 1e-8, "dM/dt vs FD {worst:e}");
    }
}

#[test]
fn kinetic_gradient_matches_finite_differences_of_the_mass_matrix() {
    // -1/2 [q_dot^T dM/dq_k q_dot]_k, each dM/dq_k by a central difference.
    let model = urdf_model();
    let mut worst = 0.0_f64;
    for (q, v) in states(6, 20) {
        let (kg, fd) = (
            model.kinetic_gradient(&q, &v),
            kinetic_gradient_by_differences(&model, &q, &v),
        );
        for k in 0..7 {
            worst = worst.max((kg[k] - fd[k]).abs());
        }
        // dH/dq = g + C q_dot - M_dot q_dot (docs/algorithms.md 5).
        let d = model.dynamics(&q, &v);
        let dh = d.gravity + d.coriolis - d.mass_dot * v;
        assert!((model.hamiltonian_gradient(&q, &v) - dh).amax() < 1e-10);
        assert!((model.kinetic_gradient(&q, &v) - (d.coriolis - d.mass_dot * v)).amax() < 1e-10);
    }
    println!("max |kinetic_gradient - FD| = {worst:.2e}");
    assert!(worst < 1e-8, "kinetic gradient vs FD {worst:e}");
}

#[test]
fn gravity_is_the_gradient_of_the_potential() {
    for model in [urdf_model(), PandaModel::gaz_identified()] {
        let mut worst = 0.0_f64;
        for (q, _) in states(7, 20) {
            let g = model.gravity(&q);
            assert_eq!(g, model.potential_gradient(&q));
            for k in 0..7 {
                let h = 1e-6;
                let fd = (model.potential(&(q + unit(k) * h))
                    - model.potential(&(q - unit(k) * h)))
                    / (2.0 * h);
                worst = worst.max((g[k] - fd).abs());
            }
        }
        println!("{}: max |g - dV/dq FD| = {worst:.2e}", model.kind());
        assert!(worst < 1e-7, "g vs dV/dq {worst:e}");
    }
}

#[test]
fn separate_methods_agree_with_the_one_pass_bundle() {
    let model = urdf_model();
    for (q, v) in states(8, 5) {
        let d = model.dynamics(&q, &v);
        assert_eq!(d.mass, model.mass_matrix(&q));
        assert_eq!(d.mass_dot, model.mass_matrix_dot(&q, &v));
        assert_eq!(d.coriolis, model.coriolis(&q, &v));
        assert_eq!(d.gravity, model.gravity(&q));
        assert_eq!(d.hamiltonian_gradient, model.hamiltonian_gradient(&q, &v));
        assert_eq!(d.flange_jacobian, model.flange_jacobian(&q));
        assert_eq!(d.flange_jacobian_dot, model.flange_jacobian_dot(&q, &v));
        assert_eq!(d.flange_position, model.flange_position(&q));
    }
}

/// `q_ddot = M^-1 (-C q_dot - g)`: the unforced arm.
fn acceleration(model: &PandaModel, q: &Vector<7>, v: &Vector<7>) -> Vector<7> {
    let m = model.mass_matrix(q);
    let rhs = -(model.coriolis(q, v) + model.gravity(q));
    m.cholesky().expect("M > 0").solve(&rhs)
}

#[test]
fn unforced_dynamics_conserve_energy_under_rk4() {
    for model in [urdf_model(), with_drives(&urdf_model())] {
        unforced_motion_conserves_energy(&model);
    }
}

fn with_drives(model: &PandaModel) -> PandaModel {
    model.with_reflected_inertia(FRANKA_REFLECTED_INERTIA)
}

#[test]
fn reflected_inertia_adds_to_the_diagonal_of_m_only() {
    for rigid in [urdf_model(), PandaModel::gaz_identified()] {
        let drives = with_drives(&rigid);
        assert_eq!(drives.reflected_inertia(), FRANKA_REFLECTED_INERTIA);
        assert_eq!(rigid.reflected_inertia(), [0.0; 7]);
        assert_eq!(drives.kind(), format!("{}-drives", rigid.kind()));
        let b = Matrix::<7, 7>::from_diagonal(&Vector::<7>::from(FRANKA_REFLECTED_INERTIA));
        for (q, v) in states(21, 20) {
            let (d, r) = (drives.dynamics(&q, &v), rigid.dynamics(&q, &v));
            assert!((d.mass - r.mass - b).amax() < 1e-14, "M + B");
            assert_eq!(d.mass, drives.mass_matrix(&q));
            // B is constant: dM/dt, C q_dot, g and dH/dq at fixed q_dot are the rigid arm's.
            assert_eq!(d.mass_dot, r.mass_dot);
            assert_eq!(d.coriolis, r.coriolis);
            assert_eq!(d.gravity, r.gravity);
            assert_eq!(d.hamiltonian_gradient, r.hamiltonian_gradient);
            let kinetic = 0.5 * v.dot(&(b * v));
            let gap = drives.energy(&q, &v) - rigid.energy(&q, &v) - kinetic;
            assert!(
                gap.abs() < 1e-12 * kinetic.max(1.0),
                "H + 1/2 q_dot^T B q_dot: {gap:e}"
            );
            // And the kinetic gradient is still -1/2 q_dot^T dM/dq_k q_dot of the new M.
            let fd = kinetic_gradient_by_differences(&drives, &q, &v);
            for k in 0..7 {
                assert!((drives.kinetic_gradient(&q, &v)[k] - fd[k]).abs() < 1e-8);
            }
        }
    }
    // A payload on the flange keeps the drives.
    let payload = RigidBodyInertia {
        mass: 0.5,
        com: nalgebra::Vector3::new(0.0, 0.0, 0.05),
        inertia_com: nalgebra::Matrix3::identity() * 1e-3,
    };
    let loaded = with_drives(&urdf_model()).with_flange_payload(&payload);
    assert_eq!(loaded.reflected_inertia(), FRANKA_REFLECTED_INERTIA);
}

fn unforced_motion_conserves_energy(model: &PandaModel) {
    let (mut q, _) = states(9, 1)[0];
    let mut v = Vector::<7>::from_column_slice(&[0.5, -0.3, 0.4, 0.2, -0.6, 0.3, 0.8]);
    let e0 = model.energy(&q, &v);
    let dt = 2e-4;
    let mut worst = 0.0_f64;
    // 0.5 s of free motion under gravity.
    for _ in 0..2500 {
        let k1q = v;
        let k1v = acceleration(model, &q, &v);
        let k2q = v + k1v * (dt / 2.0);
        let k2v = acceleration(model, &(q + k1q * (dt / 2.0)), &k2q);
        let k3q = v + k2v * (dt / 2.0);
        let k3v = acceleration(model, &(q + k2q * (dt / 2.0)), &k3q);
        let k4q = v + k3v * dt;
        let k4v = acceleration(model, &(q + k3q * dt), &k4q);
        q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
        v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
        worst = worst.max((model.energy(&q, &v) - e0).abs());
    }
    println!(
        "energy {e0:.6} J, max drift over 0.5 s = {worst:.3e} J, final |q_dot| = {:.3} rad/s",
        v.norm()
    );
    assert!(v.norm() > 0.1, "the arm moved");
    assert!(worst < 1e-6 * e0.abs().max(1.0), "energy drift {worst:e} J");
}

#[test]
fn urdf_and_gaz_models_agree_except_for_the_hand() {
    let urdf = urdf_model();
    let gaz = PandaModel::gaz_identified();
    // The URDF's arm inertials are Gaz et al.'s values; only link 7 differs (hand + fingers).
    for i in 0..6 {
        let (a, b) = (&urdf.chain().joints[i].body, &gaz.chain().joints[i].body);
        assert!((a.mass - b.mass).abs() < 1e-12, "link {} mass", i + 1);
        assert!((a.com - b.com).amax() < 1e-12, "link {} CoM", i + 1);
        assert!(
            (a.inertia_com - b.inertia_com).amax() < 1e-12,
            "link {} inertia",
            i + 1
        );
    }
    let extra = urdf.chain().joints[6].body.mass - gaz.chain().joints[6].body.mass;
    assert!(
        (extra - (0.73 + 2.0 * 0.015)).abs() < 1e-12,
        "hand and fingers: {extra} kg"
    );

    let (mut dp, mut dm, mut dg, mut dc) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    let (mut rel_m, mut rel_g) = (0.0_f64, 0.0_f64);
    for (q, v) in states(10, 50) {
        dp = dp.max((urdf.flange_position(&q) - gaz.flange_position(&q)).amax());
        let (a, b) = (urdf.dynamics(&q, &v), gaz.dynamics(&q, &v));
        dm = dm.max((a.mass - b.mass).amax());
        dg = dg.max((a.gravity - b.gravity).amax());
        dc = dc.max((a.coriolis - b.coriolis).amax());
        rel_m = rel_m.max((a.mass - b.mass).norm() / a.mass.norm());
        rel_g = rel_g.max((a.gravity - b.gravity).norm() / a.gravity.norm().max(1.0));
    }
    println!(
        "URDF (with hand) vs Gaz (bare arm) over 50 states: flange position {dp:.1e} m, \
         M {dm:.3} kg m^2 (rel {rel_m:.2}), g {dg:.3} N m (rel {rel_g:.2}), C q_dot {dc:.3} N m"
    );
    assert!(dp < 1e-12, "URDF joint origins reproduce the DH table");
    // The hand (0.76 kg, about 0.1 m past the flange) at most ~1 m from any axis: under 10 N m.
    assert!(
        dg < 10.0 && dm < 2.0,
        "differences stay of the size of the hand"
    );
}

#[test]
fn flange_height_potential_gradient_and_hessian_match_finite_differences() {
    let model = urdf_model();
    let vp = FlangeHeightPotential::section7(50.0);
    assert_eq!(vp.z_ref, 0.4);
    let (mut worst_g, mut worst_h) = (0.0_f64, 0.0_f64);
    for (q, _) in states(11, 20) {
        let grad = vp.gradient(&model, &q);
        let hess = vp.hessian(&model, &q);
        assert!((hess - hess.transpose()).amax() < 1e-12);
        for k in 0..7 {
            let h = 1e-6;
            let fd = (vp.value(&model, &(q + unit(k) * h)) - vp.value(&model, &(q - unit(k) * h)))
                / (2.0 * h);
            worst_g = worst_g.max((grad[k] - fd).abs());
            let fd_col = (vp.gradient(&model, &(q + unit(k) * h))
                - vp.gradient(&model, &(q - unit(k) * h)))
                / (2.0 * h);
            worst_h = worst_h.max((hess.column(k) - fd_col).amax());
        }
        let e = model.flange_position(&q).z - 0.4;
        assert!((vp.value(&model, &q) - 25.0 * e * e).abs() < 1e-12);
    }
    println!(
        "height potential: max |dV/dq - FD| = {worst_g:.2e}, max |d2V/dq2 - FD| = {worst_h:.2e}"
    );
    assert!(worst_g < 1e-7 && worst_h < 1e-6);
}

#[test]
fn link_transforms_compose_to_the_flange_pose() {
    for model in [urdf_model(), PandaModel::gaz_identified()] {
        for (q, _) in states(7, 20) {
            let links = model.link_transforms(&q);
            assert_eq!(links.len() + 1, PANDA_LINKS.len());
            let mut pose = nalgebra::Isometry3::identity();
            let origins = model.joint_origins(&q);
            for (i, t) in links.iter().enumerate() {
                pose *= t;
                // Links 1..7 sit at the joint origins.
                if i < 7 {
                    assert!((pose.translation.vector - origins[i]).norm() < 1e-9);
                }
            }
            let flange = model.flange_pose(&q);
            let dp = (pose.translation.vector - flange.translation.vector).norm();
            let dr = pose.rotation.angle_to(&flange.rotation);
            assert!(
                dp < 1e-9 && dr < 1e-9,
                "{:?}: {dp} m, {dr} rad",
                model.kind()
            );
        }
    }
}

#[test]
fn outline_draws_base_joints_and_flange() {
    let model = urdf_model();
    let (q, _) = states(12, 1)[0];
    let mut out = [[f64::NAN; 2]; 12];
    assert_eq!(model.outline(&q, &mut out), 9);
    assert_eq!(out[0], [0.0, 0.0]);
    let joints = model.joint_origins(&q);
    for i in 0..7 {
        assert_eq!(out[i + 1], [joints[i].x, joints[i].y]);
    }
    let z = model.end_effector(&q);
    assert_eq!(out[8], [z[0], z[1]]);
    assert!(out[9][0].is_nan(), "writes nothing past the outline");
    let mut short = [[0.0; 2]; 3];
    assert_eq!(model.outline(&q, &mut short), 3);
}

#[test]
fn end_effector_frame_is_the_hand_tcp() {
    let model = urdf_model();
    let (q, _) = states(13, 1)[0];
    let flange = model.flange_pose(&q);
    let tcp = model.end_effector_pose(&q);
    let rel = flange.inverse() * tcp;
    assert!((rel.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 0.1034)).amax() < 1e-12);
    assert!((rel.rotation.angle() - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    let gaz = PandaModel::gaz_identified();
    assert_eq!(gaz.end_effector_pose(&q), gaz.flange_pose(&q));
}

#[test]
fn limits_match_the_urdf() {
    let robot = urdf_rs::read_file(urdf_path()).expect("URDF parses");
    for i in 0..7 {
        let name = format!("panda_joint{}", i + 1);
        let joint = robot
            .joints
            .iter()
            .find(|j| j.name == name)
            .expect("joint present");
        assert_eq!(joint.limit.lower, limits::Q_MIN[i], "{name} lower");
        assert_eq!(joint.limit.upper, limits::Q_MAX[i], "{name} upper");
        assert!(
            (joint.limit.velocity - limits::Q_DOT_MAX[i]).abs() < 1e-12,
            "{name} velocity"
        );
        assert_eq!(joint.limit.effort, limits::TAU_MAX[i], "{name} effort");
    }
    assert_eq!(limits::TAU_DOT_MAX, [1000.0; 7]);
}

#[test]
fn bad_urdf_input_gives_errors_naming_the_field() {
    let text = std::fs::read_to_string(urdf_path()).unwrap();
    let bad_mass = text.replacen("<mass value=\"0.646926\"/>", "<mass value=\"-1\"/>", 1);
    match PandaModel::from_urdf_str(&bad_mass, "test") {
        Err(PandaModelError::BadValue {
            name, field, value, ..
        }) => {
            assert_eq!(name, "panda_link2");
            assert_eq!(field, "inertial.mass");
            assert_eq!(value, -1.0);
        }
        other => panic!("expected BadValue, got {other:?}"),
    }
    let six_joints = text.replacen(
        "<joint name=\"panda_joint7\" type=\"revolute\">",
        "<joint name=\"panda_joint7\" type=\"fixed\">",
        1,
    );
    let err = PandaModel::from_urdf_str(&six_joints, "test").unwrap_err();
    assert!(matches!(err, PandaModelError::ChainShape { .. }), "{err}");
    assert!(err.to_string().contains("found 6 revolute joints"), "{err}");
    let err = PandaModel::from_urdf_str("<robot", "test").unwrap_err();
    assert!(matches!(err, PandaModelError::Urdf { .. }), "{err}");
    let err = PandaModel::from_urdf_file("/nonexistent/panda.urdf").unwrap_err();
    assert!(matches!(err, PandaModelError::Io { .. }), "{err}");
}

#[test]
fn gaz_friction_vanishes_at_rest_and_grows_with_speed() {
    use coop_agents::models::panda::friction::{gaz_friction, PHI1, PHI2, PHI3};
    assert_eq!(gaz_friction(&Vector::<7>::zeros()), Vector::<7>::zeros());
    let slow = gaz_friction(&Vector::<7>::repeat(0.1));
    let fast = gaz_friction(&Vector::<7>::repeat(1.0));
    let back = gaz_friction(&Vector::<7>::repeat(-1.0));
    for j in 0..7 {
        assert!(
            0.0 < slow[j] && slow[j] < fast[j],
            "joint {} dissipates",
            j + 1
        );
        assert!(back[j] < 0.0, "joint {} opposes negative motion", j + 1);
        // Saturation: phi1 (1 - sigmoid(phi3)) as q_dot -> infinity.
        let limit = PHI1[j] * (1.0 - 1.0 / (1.0 + (-PHI2[j] * PHI3[j]).exp()));
        let far = gaz_friction(&Vector::<7>::repeat(50.0))[j];
        assert!(
            (far - limit).abs() < 1e-9,
            "joint {} saturates at {limit}",
            j + 1
        );
    }
}

/// The one-pass `terms` (what the r-PBC law calls) agrees with the separate trait methods
/// (each checked above against finite differences) for both parameter sets.
#[test]
fn one_pass_terms_equal_the_separate_methods() {
    for model in [urdf_model(), PandaModel::gaz_identified()] {
        for (q, v) in states(11, 50) {
            let t = model.terms(&q, &v);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
            let all = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| close(*x, *y));
            assert!(all(t.mass.as_slice(), model.mass_matrix(&q).as_slice()));
            assert!(all(
                t.mass_dot.as_slice(),
                model.mass_matrix_dot(&q, &v).as_slice()
            ));
            assert!(all(
                t.dh_dq.as_slice(),
                model.hamiltonian_gradient(&q, &v).as_slice()
            ));
            assert!(all(
                t.dv_dq.as_slice(),
                model.potential_gradient(&q).as_slice()
            ));
            assert!(all(t.z.as_slice(), model.end_effector(&q).as_slice()));
            assert!(all(t.jac.as_slice(), model.jacobian(&q).as_slice()));
            assert!(all(
                t.jac_dot.as_slice(),
                model.jacobian_dot(&q, &v).as_slice()
            ));
        }
    }
}
