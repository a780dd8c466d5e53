//! `coop sim` from code with an observer of your own: it sees every agent and edge sample as the
//! simulator produces them (the same seam coop's MCAP recorder and plots implement) and keeps
//! the smallest channel energy (the passivity check, docs/algorithms.md 1.3) and the largest
//! |tau| per agent.
//!
//! `cargo run -p coop-examples --bin observer [SCENARIO]`

use std::path::PathBuf;

use coop::engine::observe::{AgentSample, EdgeSample, ObserverError, RunMeta, RunObserver};

#[derive(Default)]
struct Extremes {
    names: Vec<String>,
    max_tau: Vec<f64>,
    min_channel_j: f64,
    samples: u64,
}

impl RunObserver for Extremes {
    fn start(&mut self, meta: &RunMeta) -> Result<(), ObserverError> {
        self.names = meta.agents.iter().map(|a| a.name.clone()).collect();
        self.max_tau = vec![0.0; self.names.len()];
        Ok(())
    }
    fn agent(&mut self, index: usize, sample: &AgentSample<'_>) {
        let m = sample.tau.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        self.max_tau[index] = self.max_tau[index].max(m);
        self.samples += 1;
    }
    fn edge(&mut self, _: usize, sample: &EdgeSample<'_>) {
        self.min_channel_j = self.min_channel_j.min(sample.ledger_j);
    }
    fn finish(&mut self) -> Result<(), ObserverError> {
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-s3-delay-rpbc.toml")
        });
    let scenario = coop::scenario::load(&path)?;
    let mut extremes = Extremes::default();
    let summary = coop::engine::run(&scenario, &Default::default(), &mut [&mut extremes])?;
    println!("{}: {} agent samples", scenario.name, extremes.samples);
    for (name, tau) in extremes.names.iter().zip(&extremes.max_tau) {
        println!("  {name}: max |tau| = {tau:.3}");
    }
    println!(
        "  smallest channel energy {:.3e} J (>= 0: no channel created energy)",
        extremes.min_channel_j
    );
    if let Some(e) = summary.edges.first() {
        println!("  final formation error {:.2e} m", e.error_final_m);
    }
    if extremes.min_channel_j < -1e-9 {
        return Err("a channel created energy".into());
    }
    Ok(())
}
