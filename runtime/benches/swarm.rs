//! Throughput of the parallel point-mass path: one simulated second (1000 steps at 1 kHz) of a
//! generated IDA-PBC ring of N agents (N = 10 000: 0.1 s, 100 steps). Simulated seconds per wall
//! second = simulated duration / time per iteration.
//!
//! `cargo bench -p coop-runtime --bench swarm -- --warm-up-time 1 --measurement-time 3`

use coop_runtime::generate::{generate, Formation, GenerateSpec, Topology};
use coop_runtime::scenario::{self, Method};
use coop_runtime::sim::SimOptions;
use coop_runtime::swarm;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

fn ring(n: usize) -> scenario::Scenario {
    let text = generate(&GenerateSpec {
        topology: Topology::Ring,
        agents: n,
        method: Method::IdaPbc,
        seed: 1,
        radius_m: None,
        leaders: 1,
        formation: Formation::Circle,
        duration_s: 1.0,
    })
    .expect("generator");
    scenario::parse("ring.toml", &text, "ring").expect("generated scenario is valid")
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("swarm_ring_1s_at_1khz");
    group.sample_size(10);
    for n in [10usize, 100, 1000, 10_000] {
        let sc = ring(n);
        let options = SimOptions {
            duration_s: Some(if n >= 10_000 { 0.1 } else { 1.0 }),
            progress: false,
        };
        group.bench_with_input(BenchmarkId::from_parameter(n), &sc, |b, sc| {
            b.iter(|| swarm::run(sc, &options, &mut []).expect("run"));
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
