//! The simulator allocates nothing per step: a run of twice the steps makes as many allocations
//! on the calling thread as the shorter one (building the run, the summary and the observers'
//! start allocate; the steps do not). A counting global allocator armed on this thread only.

use coop_engine::{self as sim, SimOptions, PARALLEL_MIN_AGENTS};
use coop_scenario::generate::{generate, Formation, GenerateSpec, Topology};
use coop_scenario::{Method, Scenario};
use std::path::PathBuf;

#[path = "../../../tests/src/counting_alloc.rs"]
mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

fn allocations(s: &Scenario, duration_s: f64, threads: usize) -> u64 {
    let options = SimOptions {
        duration_s: Some(duration_s),
        threads: Some(threads),
    };
    counting_alloc::allocations_during(|| sim::run(s, &options, &mut []).expect("runs")).0
}

fn ring(agents: usize, delay_s: Option<f64>) -> Scenario {
    let text = generate(&GenerateSpec {
        topology: Topology::Ring,
        agents,
        method: Method::RPbc,
        seed: 3,
        radius_m: None,
        leaders: 1,
        formation: Formation::Circle,
        duration_s: 1.0,
        delay_s,
    })
    .expect("generates");
    coop_scenario::parse("ring.toml", &text, "ring").expect("loads")
}

#[test]
fn the_two_arm_runs_allocate_nothing_per_step() {
    for name in ["paper-s1-ida-two-arms", "paper-s2-rpbc-two-arms"] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(format!("{name}.toml"));
        let s = coop_scenario::load(&path).expect("loads");
        let (short, long) = (allocations(&s, 0.2, 1), allocations(&s, 0.4, 1));
        assert_eq!(
            short, long,
            "{name}: {short} allocations in 0.2 s, {long} in 0.4 s"
        );
    }
}

#[test]
fn a_large_serial_run_allocates_nothing_per_step() {
    let s = ring(PARALLEL_MIN_AGENTS, Some(0.01));
    let (short, long) = (allocations(&s, 0.1, 1), allocations(&s, 0.2, 1));
    assert_eq!(short, long, "{short} allocations in 0.1 s, {long} in 0.2 s");
}

/// On several threads without observers the whole loop runs on the pool and this thread waits
/// (a run with observers hands each step to the pool, and rayon's injector queue takes a block
/// of 63 jobs every 63 steps, freed once emptied: the bound below). The counter is armed on this
/// thread only, so the pool's own threads are not counted here.
#[test]
fn a_parallel_run_allocates_at_most_the_pool_queue_blocks_per_step() {
    let s = ring(PARALLEL_MIN_AGENTS, Some(0.01));
    let (short, long) = (allocations(&s, 0.1, 2), allocations(&s, 0.2, 2));
    let steps = 100;
    assert!(
        long <= short + steps / 63 + 1,
        "{short} allocations in 0.1 s, {long} in 0.2 s"
    );
}
