//! `coop check SCENARIO.toml`: validate a scenario without running it.

use super::Failure;
use crate::scenario;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Scenario file (TOML, see scenarios/README.md).
    pub scenario: PathBuf,
}

pub fn run(args: &CheckArgs) -> Result<(), Failure> {
    let s = scenario::load(&args.scenario)?;
    println!(
        "{}: ok — {} ({}), {} agents, {} edges, {:.3} s at {} Hz",
        args.scenario.display(),
        s.name,
        s.method.as_str(),
        s.agents.len(),
        s.edges.len(),
        s.duration_s,
        (1.0 / s.period_s).round()
    );
    for a in &s.agents {
        let (n, m) = a.model.dims();
        println!(
            "  agent {:<12} {:<11} n = {n}, m = {m}{}",
            a.name,
            a.model.kind(),
            if a.leader.is_some() { ", leader" } else { "" }
        );
    }
    for e in &s.edges {
        println!(
            "  edge  {} - {}  A = diag({}, {}), z* = ({}, {})",
            s.agents[e.a].name, s.agents[e.b].name, e.gain[0], e.gain[1], e.z_star[0], e.z_star[1]
        );
    }
    Ok(())
}
