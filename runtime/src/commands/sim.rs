//! `coop sim SCENARIO.toml`: run a scenario in the deterministic single-process simulator.

use super::Failure;
use crate::observe::RunObserver;
use crate::scenario;
use crate::sim::{self, SimOptions};
use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// Scenario file (TOML, see scenarios/README.md).
    pub scenario: PathBuf,
    /// Write the run summary as JSON.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Override the scenario's duration (s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(args: &SimArgs) -> Result<(), Failure> {
    let scenario = scenario::load(&args.scenario)?;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "--duration {d}: must be a positive number of seconds"
            )));
        }
    }
    let mut observers: Vec<&mut dyn RunObserver> = Vec::new();
    let options = SimOptions {
        duration_s: args.duration,
        progress: !args.quiet,
    };
    let summary = sim::run(&scenario, &options, &mut observers).map_err(|e| {
        Failure::Runtime(anyhow::Error::new(e).context(format!("{}", args.scenario.display())))
    })?;
    if let Some(path) = &args.summary {
        let json = serde_json::to_string_pretty(&summary).context("serialising the summary")?;
        std::fs::write(path, json + "\n").with_context(|| format!("writing {}", path.display()))?;
    }
    if !args.quiet {
        print!("{}", summary.table());
    }
    Ok(())
}
