//! The graph of a scenario's agents and edges, checked as `coop` needs it before a run: simple
//! (one edge per pair), connected, and with a feasible formation (paper Problem 1, eq. 5: the
//! offsets z*_ab sum to zero around every cycle, and the leaders' references z*_i (eqs 24, 30)
//! agree with them). Linear in agents + edges (breadth-first search in coop-network), so a
//! 10 000-agent file is checked in milliseconds. `scenario::load` runs it on every file;
//! `coop check` adds the Laplacian spectrum.

use crate::spec::{AgentSpec, EdgeSpec};
use coop_network::graph::{
    CycleResidual, FormationCheck, Graph, GraphEdge, GraphError, LeaderResidual,
};

/// Why a scenario's graph cannot be run.
#[derive(Clone, Debug, PartialEq)]
pub enum GraphProblem {
    /// Not an undirected simple graph (coop-network's own check).
    NotSimple(GraphError),
    /// More than one component; each sorted, ordered by its smallest agent.
    Disconnected { components: Vec<Vec<usize>> },
    /// The offsets around this cycle do not sum to zero.
    Cycle {
        cycle: CycleResidual,
        tolerance_m: f64,
    },
    /// Two leaders' references disagree with the formation.
    Leaders {
        leaders: LeaderResidual,
        tolerance_m: f64,
    },
}

/// The scenario's graph: weight w_ab = trace(A_ab) / 2 (the mean of the diagonal gain; exact per
/// dimension when both entries are equal), offsets z*_ab.
pub fn graph(agents: &[AgentSpec], edges: &[EdgeSpec]) -> Result<Graph, GraphError> {
    Graph::new(
        agents.len(),
        edges
            .iter()
            .map(|e| GraphEdge {
                a: e.a,
                b: e.b,
                weight: 0.5 * (e.gain[0] + e.gain[1]),
                z_star: e.z_star,
            })
            .collect(),
    )
}

/// Builds the graph and checks it is connected and its formation feasible.
pub fn check(
    agents: &[AgentSpec],
    edges: &[EdgeSpec],
) -> Result<(Graph, FormationCheck), GraphProblem> {
    let graph = graph(agents, edges).map_err(GraphProblem::NotSimple)?;
    let components = graph.components();
    if components.len() > 1 {
        return Err(GraphProblem::Disconnected { components });
    }
    let leaders: Vec<(usize, [f64; 2])> = agents
        .iter()
        .enumerate()
        .filter_map(|(i, a)| a.leader.as_ref().map(|l| (i, l.z_star)))
        .collect();
    let formation = graph.formation(&leaders);
    let tolerance_m = formation.tolerance_m();
    if !formation.cycles_consistent() {
        let cycle = formation
            .worst_cycle
            .clone()
            .expect("an inconsistent formation has a cycle");
        return Err(GraphProblem::Cycle { cycle, tolerance_m });
    }
    if !formation.leaders_consistent() {
        let leaders = formation
            .worst_leader
            .clone()
            .expect("inconsistent leaders exist");
        return Err(GraphProblem::Leaders {
            leaders,
            tolerance_m,
        });
    }
    Ok((graph, formation))
}

/// Most agent names one message lists before it says how many more there are.
const NAMES_SHOWN: usize = 12;

/// `a, b, c` for the first [`NAMES_SHOWN`] agents of `nodes`, then `... (N more)`.
pub fn agent_list(agents: &[AgentSpec], nodes: &[usize]) -> String {
    let mut out = nodes
        .iter()
        .take(NAMES_SHOWN)
        .map(|&i| agents[i].name.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    if nodes.len() > NAMES_SHOWN {
        out.push_str(&format!(", ... ({} more)", nodes.len() - NAMES_SHOWN));
    }
    out
}

impl GraphProblem {
    /// What is wrong, with the agents' names.
    pub fn describe(&self, agents: &[AgentSpec], edges: &[EdgeSpec]) -> String {
        match self {
            GraphProblem::NotSimple(e) => format!("the graph is not undirected and simple: {e}"),
            GraphProblem::Disconnected { components } => {
                let groups: Vec<String> = components
                    .iter()
                    .take(NAMES_SHOWN)
                    .map(|c| format!("{{{}}}", agent_list(agents, c)))
                    .collect();
                let more = components.len().saturating_sub(NAMES_SHOWN);
                format!(
                    "the graph is not connected; components: {}{}",
                    groups.join(" "),
                    if more > 0 {
                        format!(" ... ({more} more components)")
                    } else {
                        String::new()
                    }
                )
            }
            GraphProblem::Cycle { cycle, tolerance_m } => {
                let e = &edges[cycle.closing_edge];
                format!(
                    "infeasible formation: the offsets z* around the cycle {} ({} agents, closed by edges[{}] {} - {}) sum to ({:e}, {:e}) m, not zero (tolerance {:.1e} m); no rest point has z_a - z_b + z*_ab = 0 on every edge (eq. 5)",
                    agent_list(agents, &cycle.nodes),
                    cycle.nodes.len(),
                    cycle.closing_edge,
                    agents[e.a].name,
                    agents[e.b].name,
                    cycle.residual[0],
                    cycle.residual[1],
                    tolerance_m
                )
            }
            GraphProblem::Leaders {
                leaders: l,
                tolerance_m,
            } => format!(
                "infeasible formation: leaders {} and {} have references z* whose difference is off the formation's by ({:e}, {:e}) m (tolerance {:.1e} m; eqs 5, 24, 30)",
                agents[l.reference_leader].name,
                agents[l.leader].name,
                l.residual[0],
                l.residual[1],
                tolerance_m
            ),
        }
    }
}
