//! `coop check SCENARIO.toml`: validate a scenario without running it.

use super::Failure;
use coop_network::graph::DENSE_SPECTRUM_MAX_NODES;
use coop_scenario::analyse_graph;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Scenario file (TOML, see scenarios/README.md).
    pub scenario: PathBuf,
    /// Allow a run of up to this many control steps (default 10^7, MAX_STEPS), as `coop sim`
    /// and `coop run` would be told.
    #[arg(long, value_name = "N")]
    pub max_steps: Option<u64>,
    /// Also refuse (exit code 2) what only `coop run` refuses: names that cannot name its
    /// processes and services, more edges per agent or agents per run than it carries, two
    /// agents on one robot.
    #[arg(long)]
    pub run: bool,
}

pub fn run(args: &CheckArgs) -> Result<(), Failure> {
    let s = super::load_scenario_with(&args.scenario, None, None, args.max_steps)?;
    let graph = analyse_graph(&s).map_err(|mut e| {
        e.file = args.scenario.display().to_string();
        e
    })?;
    if args.run {
        s.check_runnable()?;
    }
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
    println!(
        "  steps: {} control steps of {} s ({} agent-steps; at most {} without --max-steps)",
        s.steps(None),
        s.period_s,
        s.steps(None).saturating_mul(s.agents.len() as u64),
        coop_scenario::limits::MAX_STEPS
    );
    match s.check_runnable() {
        Ok(()) => println!("  coop run: ok ({} agent processes)", s.agents.len()),
        Err(e) => println!("  coop run: refuses it (coop sim runs it): {e}"),
    }
    // The one rule of coop run that depends on its mode, not on the file alone.
    if let Some((i, a)) = s
        .agents
        .iter()
        .enumerate()
        .find(|(_, a)| a.backend != coop_scenario::BackendSpec::Sim)
    {
        println!(
            "  coop run --lockstep: refuses it: agents[{i}] ({}) drives a real robot ({}); lock-step runs on virtual time, run it in real time",
            a.name,
            a.backend.kind()
        );
    }
    match &graph.spectrum {
        Some(sp) => println!(
            "  graph: connected, weighted Laplacian (w_ab = mean of diag A_ab): lambda_2 = {:.6}, lambda_max = {:.6}",
            sp.lambda_2(),
            sp.lambda_max()
        ),
        None => println!(
            "  graph: connected; Laplacian spectrum skipped: {} agents > {DENSE_SPECTRUM_MAX_NODES} (the dense eigen-solver is O(n^3) time, 8 n^2 bytes)",
            s.agents.len()
        ),
    }
    let f = &graph.formation;
    println!(
        "  formation: consistent on {} independent cycle(s){} (largest residual {:.3e} m, tolerance {:.1e} m)",
        f.cycles,
        if f.worst_leader.is_some() { " and across the leaders" } else { "" },
        f.worst_cycle
            .as_ref()
            .map_or(0.0, |c| c.norm_m())
            .max(f.worst_leader.as_ref().map_or(0.0, |l| l.norm_m())),
        f.tolerance_m()
    );
    if s.agents.len() > 50 {
        println!("  (agent and edge lists omitted above 50 agents)");
        return Ok(());
    }
    for a in &s.agents {
        let (n, m) = a.model.dims();
        println!(
            "  agent {:<12} {:<11} n = {n}, m = {m}{}{}",
            a.name,
            a.model.kind(),
            if a.leader.is_some() { ", leader" } else { "" },
            {
                let (bound, from) = a.torque_bound();
                format!(", |tau| <= {bound:?} ({from})")
            }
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
