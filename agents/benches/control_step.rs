//! One control step per law and model (prepare + torque), next to a baseline measured in the same
//! run (a 3x3 matrix-vector product chain) so figures can be read as ratios on a noisy machine.
//! The `-generic` entries run the same step on the planar arm's generic chain-point path
//! (`GenericPlanarArm`), which the closed form replaced, for a before/after in one run.

use coop_agents::laws::r_pbc::NullSpace;
use coop_agents::laws::{
    ConstantInertia, GravityCompensation, IdaPbc, NoSubtask, RPbc, SingularityGuard, Theorem6Form,
    UavJ2, UavSolution,
};
use coop_agents::models::planar_arm::generic::GenericPlanarArm;
use coop_agents::models::planar_arm::Link;
use coop_agents::models::{PlanarArm, PointMass, Uav, UavCoordinates};
use coop_agents::plant::{rk4, PlantState};
use coop_agents::{Matrix, MechanicalModel, Vector};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let arm = PlanarArm::<3>::uniform(
        Link {
            length: 0.5,
            mass: 2.0,
            inertia: 0.05,
        },
        [0.0, 0.0],
        9.81,
    );
    let (q, q_dot) = (
        Vector::<3>::new(2.02, -0.59, -1.46),
        Vector::<3>::new(0.1, -0.2, 0.3),
    );
    let coop = Vector::<2>::new(0.3, -0.4);
    let mut g = c.benchmark_group("control_step");
    let m = Matrix::<3, 3>::new(1.0, 0.2, 0.1, 0.2, 2.0, 0.3, 0.1, 0.3, 3.0);
    g.bench_function("baseline/mat3_vec_x10", |b| {
        b.iter(|| {
            let mut v = black_box(q);
            for _ in 0..10 {
                v = m * v;
            }
            v
        })
    });
    let rpbc = RPbc {
        lambda: 1.0,
        gamma: 3.0,
        inertia: ConstantInertia::identity(),
        null_space: Some(NullSpace {
            xi: 1.0,
            subtask: NoSubtask,
        }),
        guard: SingularityGuard::default(),
        form: Theorem6Form::Corrected,
    };
    g.bench_function("r-pbc-thm4/planar-arm-3", |b| {
        b.iter(|| {
            rpbc.torque(
                &rpbc.prepare(&arm, black_box(&q), black_box(&q_dot)),
                &coop,
                0.0,
            )
        })
    });
    let generic = GenericPlanarArm(arm);
    g.bench_function("r-pbc-thm4/planar-arm-3-generic", |b| {
        b.iter(|| {
            rpbc.torque(
                &rpbc.prepare(&generic, black_box(&q), black_box(&q_dot)),
                &coop,
                0.0,
            )
        })
    });
    let rpbc3 = RPbc {
        null_space: None::<NullSpace<NoSubtask>>,
        ..rpbc
    };
    g.bench_function("r-pbc-thm3/planar-arm-3", |b| {
        b.iter(|| {
            rpbc3.torque(
                &rpbc3.prepare(&arm, black_box(&q), black_box(&q_dot)),
                &coop,
                0.0,
            )
        })
    });
    let ida = IdaPbc::new(GravityCompensation::<3>::new(Vector::repeat(5.0)));
    g.bench_function("ida-pbc/planar-arm-3", |b| {
        b.iter(|| {
            ida.torque(
                &arm,
                &ida.prepare(&arm, black_box(&q), black_box(&q_dot)),
                &coop,
            )
        })
    });
    g.bench_function("ida-pbc/planar-arm-3-generic", |b| {
        b.iter(|| {
            ida.torque(
                &generic,
                &ida.prepare(&generic, black_box(&q), black_box(&q_dot)),
                &coop,
            )
        })
    });
    let uav = Uav {
        epsilon: 0.1,
        gravity: 9.81,
        coordinates: UavCoordinates::Assumption1 {
            k1: 2.0,
            k2: 6.67,
            k3: 1.02,
        },
    };
    let uav_law = IdaPbc::new(UavSolution {
        k1: 2.0,
        k2: 6.67,
        k3: 1.02,
        epsilon: 0.1,
        gravity: 9.81,
        damping: Vector::repeat(1.25),
        j2: UavJ2::Corrected,
    });
    let qu = Vector::<3>::new(0.8, 1.5, 0.15);
    g.bench_function("ida-pbc/uav", |b| {
        b.iter(|| {
            uav_law.torque(
                &uav,
                &uav_law.prepare(&uav, black_box(&qu), black_box(&q_dot)),
                &coop,
            )
        })
    });
    let point = PointMass::<2> { mass: 1.0 };
    let rp = RPbc {
        null_space: None::<NullSpace<NoSubtask>>,
        ..rpbc
    };
    g.bench_function("r-pbc-thm3/point-mass", |b| {
        b.iter(|| {
            rp.torque(
                &rp.prepare(&point, black_box(&coop), black_box(&coop)),
                &coop,
                0.0,
            )
        })
    });
    let x = PlantState::from_velocity(&arm, q, q_dot);
    g.bench_function("plant-rk4x2/planar-arm-3", |b| {
        b.iter(|| rk4(&arm, black_box(&x), &q, 1e-3, 2))
    });
    // Each step from the last one's state, as the simulator steps a plant: the time of the
    // dependency chain through the eight stages (latency), where the entry above, whose calls
    // are independent, lets the processor overlap them (throughput). The arm swings freely
    // under gravity (tau = 0); its energy is conserved, so the state stays bounded.
    let mut chained = x;
    g.bench_function("plant-rk4x2-chained/planar-arm-3", |b| {
        b.iter(|| {
            chained = rk4(&arm, &chained, &Vector::<3>::zeros(), 1e-3, 2);
            chained.q[0]
        })
    });
    let xg = PlantState::from_velocity(&generic, q, q_dot);
    g.bench_function("plant-rk4x2/planar-arm-3-generic", |b| {
        b.iter(|| rk4(&generic, black_box(&xg), &q, 1e-3, 2))
    });
    g.bench_function("terms/planar-arm-3", |b| {
        b.iter(|| arm.terms(black_box(&q), black_box(&q_dot)))
    });
    g.bench_function("terms/planar-arm-3-generic", |b| {
        b.iter(|| generic.terms(black_box(&q), black_box(&q_dot)))
    });
    // The three link angles' sines and cosines: the C library against coop_agents::trig.
    g.bench_function("sin-cos-x3/libm", |b| {
        b.iter(|| black_box(q).map(|x| x.sin_cos()))
    });
    g.bench_function("sin-cos-x3/trig", |b| {
        b.iter(|| {
            let x = black_box(q);
            coop_agents::trig::sin_cos_n(&[x[0], x[1], x[2]])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
