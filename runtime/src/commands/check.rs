//! `coop check SCENARIO.toml`: validate a scenario without running it.

use super::Failure;
use crate::scenario::feasibility::{self, GraphProblem};
use crate::scenario::{self, Scenario, ScenarioError};
use coop_network::graph::{FormationCheck, Graph, Spectrum, DENSE_SPECTRUM_MAX_NODES};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Scenario file (TOML, see scenarios/README.md).
    pub scenario: PathBuf,
}

pub fn run(args: &CheckArgs) -> Result<(), Failure> {
    let s = scenario::load(&args.scenario)?;
    let graph = analyse_graph(&s).map_err(|mut e| {
        e.file = args.scenario.display().to_string();
        e
    })?;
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

/// What [`analyse_graph`] found.
#[derive(Clone, Debug)]
pub struct GraphAnalysis {
    /// The weighted Laplacian's spectrum; `None` above [`DENSE_SPECTRUM_MAX_NODES`] agents.
    pub spectrum: Option<Spectrum>,
    pub formation: FormationCheck,
}

/// The scenario's graph as an undirected weighted graph (see [`feasibility::graph`]).
// Same error type as `scenario::load`, so the lead can call this from validation.
#[allow(clippy::result_large_err)]
pub fn scenario_graph(s: &Scenario) -> Result<Graph, ScenarioError> {
    feasibility::graph(&s.agents, &s.edges)
        .map_err(|e| error(s, GraphProblem::NotSimple(e).describe(&s.agents, &s.edges)))
}

fn error(s: &Scenario, message: String) -> ScenarioError {
    ScenarioError {
        file: s.name.clone(),
        line: None,
        column: None,
        field: "edges".into(),
        value: String::new(),
        message,
    }
}

/// Checks the graph of a scenario: undirected and connected (names the components if not),
/// formation feasibility (paper eq. 5: the offsets sum to zero around every cycle, and the
/// leaders' references agree with them), and the Laplacian spectrum up to
/// [`DENSE_SPECTRUM_MAX_NODES`] agents. `scenario::load` already refuses a disconnected graph or
/// an infeasible formation; this checks again for scenarios changed after loading.
#[allow(clippy::result_large_err)]
pub fn analyse_graph(s: &Scenario) -> Result<GraphAnalysis, ScenarioError> {
    let (graph, formation) = feasibility::check(&s.agents, &s.edges)
        .map_err(|p| error(s, p.describe(&s.agents, &s.edges)))?;
    let spectrum = if s.agents.len() <= DENSE_SPECTRUM_MAX_NODES {
        Some(
            graph
                .spectrum()
                .map_err(|e| error(s, format!("Laplacian spectrum: {e}")))?,
        )
    } else {
        None
    };
    Ok(GraphAnalysis {
        spectrum,
        formation,
    })
}
