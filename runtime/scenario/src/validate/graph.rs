//! The edges and the graph they make: each edge's two agents, potential, gain and offset; one
//! edge per pair; periods that divide each other across an edge; then the graph connected and
//! its formation feasible (see [`crate::feasibility`]), the error pointing at the edge or leader
//! to change.

use super::Check;
use crate::error::ScenarioError;
use crate::feasibility::{self, GraphProblem};
use crate::schema::*;
use crate::spec::{AgentSpec, EdgeSpec, PotentialSpec};
use std::collections::HashMap;
use toml::Spanned;

/// (lower, upper) agent index -> edge index.
pub(super) type Pairs = HashMap<(usize, usize), usize>;

impl Check<'_> {
    /// Every edge, stored with its lower agent index first, and (a, b) -> edge index: one edge
    /// per unordered pair in O(E).
    pub(super) fn edges(
        &self,
        raw: &RawScenario,
        agents: &[AgentSpec],
        names: &HashMap<String, usize>,
        period_s: f64,
    ) -> Result<(Vec<EdgeSpec>, Pairs), ScenarioError> {
        let mut edges: Vec<EdgeSpec> = Vec::with_capacity(raw.edges.len());
        let mut pairs: Pairs = HashMap::with_capacity(raw.edges.len());
        for (k, e) in raw.edges.iter().enumerate() {
            let edge = self.edge(e, k, agents, names)?;
            // The network runs at the slower side's period: the faster side sends one packet
            // per block of its steps (rate transition), so one period must divide the other.
            let (ea, eb) = (agents[edge.a].every, agents[edge.b].every);
            if ea.max(eb) % ea.min(eb) != 0 {
                return self.err(
                    e.a.span(),
                    &format!("edges[{k}]"),
                    format!("{} - {}", e.a.get_ref(), e.b.get_ref()),
                    format!(
                        "joins agents with periods {} s and {} s: one must be a whole multiple of the other",
                        ea as f64 * period_s,
                        eb as f64 * period_s
                    ),
                );
            }
            if let Some(first) = pairs.insert((edge.a, edge.b), k) {
                return self.err(
                    e.a.span(),
                    &format!("edges[{k}]"),
                    format!("{} - {}", e.a.get_ref(), e.b.get_ref()),
                    format!("duplicates edges[{first}] (an undirected edge: b - a is a - b)"),
                );
            }
            edges.push(edge);
        }
        Ok((edges, pairs))
    }

    fn edge(
        &self,
        e: &RawEdge,
        k: usize,
        agents: &[AgentSpec],
        names: &HashMap<String, usize>,
    ) -> Result<EdgeSpec, ScenarioError> {
        let field = |f: &str| format!("edges[{k}].{f}");
        let index = |n: &Spanned<String>, f: &str| match names.get(n.get_ref()) {
            Some(&i) => Ok(i),
            None => self.err(
                n.span(),
                &field(f),
                n.get_ref(),
                format!(
                    "no agent has this name (agents: {})",
                    feasibility::agent_list(agents, &(0..agents.len()).collect::<Vec<_>>())
                ),
            ),
        };
        let (ia, ib) = (index(&e.a, "a")?, index(&e.b, "b")?);
        if ia == ib {
            return self.err(
                e.b.span(),
                &field("b"),
                e.b.get_ref(),
                "an edge joins two different agents",
            );
        }
        let potential = match e.potential.as_ref().map(|p| p.get_ref().as_str()) {
            None | Some("quadratic") => PotentialSpec::Quadratic,
            Some("scaled") => {
                let need = |v: &Option<SF64>, n: &str| match v {
                    Some(v) => self.positive(v, &field(n)),
                    None => self.err(
                        e.potential.as_ref().unwrap().span(),
                        &field(n),
                        "",
                        "the scaled potential needs r and r_w",
                    ),
                };
                let (r, r_w) = (need(&e.r, "r")?, need(&e.r_w, "r_w")?);
                if r >= 2.0 * r_w {
                    return self.err(
                        e.r.as_ref().unwrap().span(),
                        &field("r"),
                        r,
                        format!("needs r < 2 r_w (r_w = {r_w})"),
                    );
                }
                PotentialSpec::Scaled { r, r_w }
            }
            Some(other) => {
                return self.err(
                    e.potential.as_ref().unwrap().span(),
                    &field("potential"),
                    other,
                    "use \"quadratic\" or \"scaled\"",
                )
            }
        };
        let gain = match potential {
            PotentialSpec::Quadratic => {
                Self::pair(&self.positive_diagonal(&e.gain, 2, &field("gain"))?)
            }
            PotentialSpec::Scaled { .. } => {
                let g = self
                    .positive_diagonal(&e.gain, 1, &field("gain"))
                    .map_err(|mut err| {
                        err.message = format!(
                            "{} (the scaled potential A f(d) takes one scalar gain)",
                            err.message
                        );
                        err
                    })?;
                [g[0], g[0]]
            }
        };
        let mut z_star = match &e.z_star {
            Some(z) => Self::pair(&self.vector(z, 2, &field("z_star"))?),
            None => [0.0, 0.0],
        };
        let (mut a, mut b) = (ia, ib);
        if a > b {
            // Store with the lower id first; z*_ba = -z*_ab (Problem 1).
            std::mem::swap(&mut a, &mut b);
            z_star = [-z_star[0], -z_star[1]];
        }
        Ok(EdgeSpec {
            a,
            b,
            gain,
            z_star,
            potential,
        })
    }

    /// Connected, and a feasible formation (eq. 5): the error points at the edge that closes the
    /// worst cycle, or at the leader whose reference disagrees.
    pub(super) fn graph(
        &self,
        raw: &RawScenario,
        agents: &[AgentSpec],
        edges: &[EdgeSpec],
    ) -> Result<(), ScenarioError> {
        let Err(problem) = feasibility::check(agents, edges) else {
            return Ok(());
        };
        let message = problem.describe(agents, edges);
        Err(match &problem {
            GraphProblem::Cycle { cycle, .. } => {
                let k = cycle.closing_edge;
                let e = &raw.edges[k];
                self.src.error(
                    Some(e.a.span()),
                    format!("edges[{k}]"),
                    format!("{} - {}", e.a.get_ref(), e.b.get_ref()),
                    message,
                )
            }
            GraphProblem::Leaders { leaders, .. } => {
                let i = leaders.leader;
                let span = raw.agents[i]
                    .leader
                    .as_ref()
                    .map(|l| l.z_star.span())
                    .unwrap_or(raw.agents[i].name.span());
                self.src.error(
                    Some(span),
                    format!("agents[{i}].leader.z_star"),
                    "",
                    message,
                )
            }
            GraphProblem::Disconnected { .. } | GraphProblem::NotSimple(_) => {
                self.src.error(None, "edges", "", message)
            }
        })
    }
}
