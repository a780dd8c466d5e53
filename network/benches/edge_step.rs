//! Receive-reconstruct-send of one r-PBC edge side per strategy (issue 3 goal: well under 1 us),
//! for a step with a fresh packet and a step with none (reconstruction), plus the scaled
//! coupling's Newton loop and the packet codec.

use std::hint::black_box;

use coop_agents::potentials::{Quadratic, Scaled, ScaledProfile};
use coop_agents::Vector;
use coop_network::{
    Coupling, CouplingSolve, PayloadKind, ReconstructionKind, RpbcEdgeSide, Scattering, Side,
    WavePacket,
};
use criterion::{criterion_group, criterion_main, Criterion};

type V2 = Vector<2>;
const TS: f64 = 1e-3;

fn bench_side<P: CouplingSolve<2> + Copy>(c: &mut Criterion, label: &str, coupling: P) {
    let st = Scattering::new(V2::new(6.0, 6.0)).unwrap();
    for kind in [
        ReconstructionKind::ZeroFill,
        ReconstructionKind::EnergyBudget,
        ReconstructionKind::Wvm,
        ReconstructionKind::HoldLastSample,
    ] {
        let name = format!("{kind:?}");
        let mut side =
            RpbcEdgeSide::new(Side::I, 1, 0, st, coupling, V2::zeros(), TS, kind).unwrap();
        let mut k = 0u64;
        c.bench_function(&format!("edge_step/{label}/{name}/fresh"), |b| {
            b.iter(|| {
                let t = k as f64 * TS;
                let wave = [0.3 * (t * 3.0).sin(), 0.2];
                let p = WavePacket::new(PayloadKind::Wave, 2, 0, k, t, &wave, 1e3 + t);
                side.receive(black_box(&p));
                let r = V2::new(0.1 * t.cos(), 0.05);
                let out = side.step(k, t, black_box(&r));
                k += 1;
                black_box(out)
            })
        });
        c.bench_function(&format!("edge_step/{label}/{name}/reconstruct"), |b| {
            b.iter(|| {
                let t = k as f64 * TS;
                let r = V2::new(0.1 * t.cos(), 0.05);
                let out = side.step(k, t, black_box(&r));
                k += 1;
                black_box(out)
            })
        });
    }
}

fn edge_step(c: &mut Criterion) {
    bench_side(c, "quadratic", Quadratic::new(V2::new(6.0, 6.0)));
    bench_side(
        c,
        "scaled",
        Coupling::Scaled(Scaled {
            gain: 6.0,
            profile: ScaledProfile::new(0.05, 0.5).unwrap(),
        }),
    );
    let p = WavePacket::new(PayloadKind::Wave, 1, 2, 3, 4.0, &[0.1, 0.2], 5.0);
    c.bench_function("packet/encode_decode", |b| {
        b.iter(|| WavePacket::decode(&black_box(&p).encode()).unwrap())
    });
}

criterion_group!(benches, edge_step);
criterion_main!(benches);
