//! A fixed arithmetic kernel to time next to a whole program on a noisy machine: the criterion
//! benches' baseline (10 chained 3x3 matrix-vector products) repeated a fixed number of times.
//! `perf stat -e task-clock -r 5 target/release/examples/baseline_kernel [REPEATS]` in the same
//! run as the program under test turns its time into a ratio (BENCHMARKS.md).

use coop_agents::{Matrix, Vector};
use std::hint::black_box;

fn main() {
    let repeats: u64 = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("REPEATS must be a whole number"))
        .unwrap_or(400_000);
    let m = Matrix::<3, 3>::new(1.0, 0.2, 0.1, 0.2, 2.0, 0.3, 0.1, 0.3, 3.0) * 0.25;
    let mut acc = 0.0;
    for _ in 0..repeats {
        let mut v = black_box(Vector::<3>::new(2.02, -0.59, -1.46));
        for _ in 0..10 {
            v = m * v;
        }
        acc += black_box(v)[0];
    }
    println!("{acc:e}");
}
