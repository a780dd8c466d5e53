//! `coop check SCENARIO.toml`: validate a scenario without running it.

use super::Failure;
use crate::scenario::{self, Scenario, ScenarioError};
use coop_network::graph::{FormationCheck, Graph, GraphEdge, Spectrum, DENSE_SPECTRUM_MAX_NODES};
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
            "  graph: connected; spectrum skipped ({} agents > {DENSE_SPECTRUM_MAX_NODES}: dense O(n^3))",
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

/// The scenario's graph as an undirected weighted graph: weight w_ab = trace(A_ab) / 2 (the mean
/// of the diagonal gain; exact per dimension when both entries are equal), offsets z*_ab.
// Same error type as `scenario::load`, so the lead can call this from validation.
#[allow(clippy::result_large_err)]
pub fn scenario_graph(s: &Scenario) -> Result<Graph, ScenarioError> {
    Graph::new(
        s.agents.len(),
        s.edges
            .iter()
            .map(|e| GraphEdge {
                a: e.a,
                b: e.b,
                weight: 0.5 * (e.gain[0] + e.gain[1]),
                z_star: e.z_star,
            })
            .collect(),
    )
    .map_err(|e| error(s, format!("the graph is not undirected and simple: {e}")))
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

/// Checks the graph of a validated scenario: undirected and connected (names the components if
/// not), the Laplacian spectrum, and formation feasibility (paper eq. 5: the offsets sum to zero
/// around every cycle, and the leaders' references agree with them). Refuses an inconsistent
/// formation, naming the worst cycle's agents and its residual.
#[allow(clippy::result_large_err)]
pub fn analyse_graph(s: &Scenario) -> Result<GraphAnalysis, ScenarioError> {
    let graph = scenario_graph(s)?;
    let components = graph.components();
    let names = |nodes: &[usize]| {
        nodes
            .iter()
            .map(|&i| s.agents[i].name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if components.len() > 1 {
        let groups: Vec<String> = components
            .iter()
            .map(|c| format!("{{{}}}", names(c)))
            .collect();
        return Err(error(
            s,
            format!(
                "the graph is not connected; components: {}",
                groups.join(" ")
            ),
        ));
    }
    let leaders: Vec<(usize, [f64; 2])> = s
        .agents
        .iter()
        .enumerate()
        .filter_map(|(i, a)| a.leader.as_ref().map(|l| (i, l.z_star)))
        .collect();
    let formation = graph.formation(&leaders);
    if !formation.cycles_consistent() {
        let c = formation
            .worst_cycle
            .as_ref()
            .expect("inconsistent means a cycle");
        let e = &s.edges[c.closing_edge];
        return Err(error(
            s,
            format!(
                "infeasible formation: the offsets z* around the cycle {} (closed by edge {} - {}) sum to ({:e}, {:e}) m, not zero (tolerance {:.1e} m); no rest point has z_a - z_b + z*_ab = 0 on every edge (eq. 5)",
                names(&c.nodes),
                s.agents[e.a].name,
                s.agents[e.b].name,
                c.residual[0],
                c.residual[1],
                formation.tolerance_m()
            ),
        ));
    }
    if !formation.leaders_consistent() {
        let l = formation
            .worst_leader
            .as_ref()
            .expect("inconsistent means a leader");
        return Err(error(
            s,
            format!(
                "infeasible formation: leaders {} and {} have references z* whose difference is off the formation's by ({:e}, {:e}) m",
                s.agents[l.reference_leader].name,
                s.agents[l.leader].name,
                l.residual[0],
                l.residual[1]
            ),
        ));
    }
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
