//! The run's bookkeeping, once: per edge the channel energy `E_ch(k)` (docs/algorithms.md 1.3),
//! the consensus error and the last times it was at or above 1 cm and 1 mm; per agent the path
//! length, the largest `|tau|` and the singular steps; for IDA-PBC the largest one-step increase
//! of `H_d`; and at the end the [`Summary`].
//!
//! `coop sim` feeds it from its nodes, the recorder of `coop run` from the agents' output samples,
//! with the same calls in the same order, so both do the same floating-point operations: that is
//! what makes a lock-step run equal the simulator to the bit.
//!
//! Per control step `k`: [`RunStats::begin_step`], [`RunStats::edge`] for every edge in edge
//! order, [`RunStats::agent`] for every agent in index order, [`RunStats::end_step`]. The
//! simulator may take the edges and the agents at once, on a thread pool or not
//! ([`RunStats::step_all`]), with the same result.

use crate::agent::{MAX_N, V2};
use crate::node;
use crate::summary::{AgentSummary, EdgeSummary, EnergySummary, LinkSummary, LoopSummary, Summary};
use coop_agents::potentials::EdgePotential;
use coop_network::{ChannelLedger, Coupling, EndCounters};
use coop_scenario::{Method, PotentialSpec, Scenario};
use rayon::prelude::*;

/// The error thresholds of the summary (m): "below 1 cm" and "below 1 mm".
const CM: f64 = 0.01;
const MM: f64 = 0.001;

struct EdgeRun {
    a: usize,
    b: usize,
    z_star: V2,
    coupling: Coupling<2>,
    scaled: bool,
    ledger: ChannelLedger,
    last_above_cm: Option<f64>,
    last_above_mm: Option<f64>,
    error: f64,
}

impl EdgeRun {
    /// This edge's part of [`RunStats::edge`]: its channel energy, error and thresholds; returns
    /// its potential (IDA-PBC: the caller adds it to `H_d`), `E_ch(k)` and the error. Inlined:
    /// a tuple returned through memory and read back at once stalls the load.
    #[inline]
    fn step(
        &mut self,
        method: Method,
        every: &[u64],
        k: u64,
        t_s: f64,
        a: &EndSample,
        b: &EndSample,
    ) -> (Option<f64>, f64, f64) {
        self.add_channel_energy(method, every, k, Some(a), Some(b));
        // Consensus error on the true coordinates, eq. 5; for IDA-PBC also the edge potential.
        let err_vec = a.z - b.z + self.z_star;
        let potential =
            (method == Method::IdaPbc).then(|| EdgePotential::value(&self.coupling, &err_vec));
        let err = err_vec.norm();
        self.error = err;
        if err >= CM {
            self.last_above_cm = Some(t_s);
        }
        if err >= MM {
            self.last_above_mm = Some(t_s);
        }
        (potential, self.ledger.energy_j(), err)
    }

    /// r-PBC: adds to `E_ch` the energy of the ends given that sampled at `k`.
    fn add_channel_energy(
        &mut self,
        method: Method,
        every: &[u64],
        k: u64,
        a: Option<&EndSample>,
        b: Option<&EndSample>,
    ) {
        if method != Method::RPbc {
            return;
        }
        let acts = |agent: usize| k.is_multiple_of(every[agent]);
        let mut energy_j = 0.0;
        if let Some(a) = a.filter(|_| acts(self.a)) {
            energy_j += a.energy_in_j;
        }
        if let Some(b) = b.filter(|_| acts(self.b)) {
            energy_j += b.energy_in_j;
        }
        self.ledger.add(energy_j);
    }
}

struct AgentRun {
    path: f64,
    last_z: Option<V2>,
    /// The largest `|tau_j|`, `j < inputs`: inline, since a vector of its own was a cache miss
    /// per agent and step at many agents.
    max_tau: [f64; MAX_N],
    inputs: usize,
    singular: u64,
}

impl AgentRun {
    /// This agent's part of [`RunStats::agent`] (all but `H_d`).
    #[inline]
    fn step(&mut self, s: &AgentStep<'_>) {
        if let Some(last) = self.last_z {
            self.path += (s.z - last).norm();
        }
        self.last_z = Some(s.z);
        for (m, tau) in self.max_tau[..self.inputs].iter_mut().enumerate() {
            if let Some(t) = s.tau.get(m) {
                *tau = tau.max(t.abs());
            }
        }
        self.singular += u64::from(s.singular);
    }
}

/// Edges or agents per parallel task of the bookkeeping: tens of nanoseconds each, so a task
/// of this many is worth handing to a thread.
const ITEMS_PER_TASK: usize = 256;

/// One edge end at one step, as [`RunStats::edge`] needs it.
#[derive(Clone, Copy, Debug, Default)]
pub struct EndSample {
    /// The agent's `z` right after its measurement (m).
    pub z: V2,
    /// Energy the end put into the channel this step, `Ts P_in` (J), counted only at the end's
    /// own steps.
    pub energy_in_j: f64,
}

/// One agent at one step, as [`RunStats::agent`] needs it.
#[derive(Clone, Copy, Debug)]
pub struct AgentStep<'a> {
    pub z: V2,
    pub tau: &'a [f64],
    pub singular: bool,
    pub storage_j: f64,
    pub leader_potential_j: f64,
}

/// The final state of one agent, for its summary line.
#[derive(Clone, Copy, Debug)]
pub struct AgentEnd<'a> {
    pub model: &'a str,
    pub method: &'a str,
    pub z: [f64; 2],
    pub q: &'a [f64],
}

/// The running statistics of one run.
pub struct RunStats {
    name: String,
    method: Method,
    period_s: f64,
    substeps: u32,
    agent_names: Vec<String>,
    /// Each agent's control periods per step (1: every step).
    every: Vec<u64>,
    edges: Vec<EdgeRun>,
    agents: Vec<AgentRun>,
    hd: f64,
    hd_prev: Option<f64>,
    hd_max_increase: f64,
}

impl RunStats {
    /// Empty statistics for `scenario` (fails only on an edge whose coupling cannot be built,
    /// which validation rules out).
    pub fn new(scenario: &Scenario) -> Result<Self, node::EdgeBuildError> {
        let edges = scenario
            .edges
            .iter()
            .map(|e| {
                let coupling = node::coupling(e).map_err(|message| node::EdgeBuildError {
                    a: scenario.agents[e.a].name.clone(),
                    b: scenario.agents[e.b].name.clone(),
                    message,
                })?;
                Ok(EdgeRun {
                    a: e.a,
                    b: e.b,
                    z_star: V2::new(e.z_star[0], e.z_star[1]),
                    coupling,
                    scaled: matches!(e.potential, PotentialSpec::Scaled { .. }),
                    ledger: ChannelLedger::new(),
                    last_above_cm: None,
                    last_above_mm: None,
                    error: f64::NAN,
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            name: scenario.name.clone(),
            method: scenario.method,
            period_s: scenario.period_s,
            substeps: scenario.substeps,
            agent_names: scenario.agents.iter().map(|a| a.name.clone()).collect(),
            every: scenario.agents.iter().map(|a| a.every.max(1)).collect(),
            edges,
            agents: scenario
                .agents
                .iter()
                .map(|a| AgentRun {
                    path: 0.0,
                    last_z: None,
                    max_tau: [0.0; MAX_N],
                    // Every model has at most MAX_N inputs (the agents' signals hold that many).
                    inputs: a.model.dims().1.min(MAX_N),
                    singular: 0,
                })
                .collect(),
            hd: 0.0,
            hd_prev: None,
            hd_max_increase: f64::NEG_INFINITY,
        })
    }

    /// Start control step `k`.
    pub fn begin_step(&mut self) {
        self.hd = 0.0;
    }

    /// Edge `e` at control step `k` (time `t_s`, s) with its ends `a` and `b`: adds the energy of
    /// the ends that sampled at `k` to `E_ch` (r-PBC), the edge potential to `H_d` (IDA-PBC),
    /// and updates the error thresholds. Returns `(E_ch(k), error)` (J, m).
    pub fn edge(&mut self, e: usize, k: u64, t_s: f64, a: &EndSample, b: &EndSample) -> (f64, f64) {
        let (method, every) = (self.method, &self.every);
        let (potential, ledger_j, err) = self.edges[e].step(method, every, k, t_s, a, b);
        if let Some(v) = potential {
            self.hd += v;
        }
        (ledger_j, err)
    }

    /// [`RunStats::edge`] for every edge in edge order, each with its ends from `ends(e, a, b)`
    /// (`a`, `b`: its agents), then [`RunStats::agent`] (not held) for every agent in index
    /// order, each from `step(i)`. The edges' and the agents' own terms (each on its own state)
    /// run on the current rayon pool when `parallel`, the edges beside the agents in one
    /// fork and join; their parts of `H_d` (the edge potentials, kept in `potentials`, one per
    /// edge; each agent's leader potential and storage) are then added in edge and agent order,
    /// as the calls one by one add them. So the result is the same to the bit on any number of
    /// threads. At many edges the serial bookkeeping was the part of a step two threads did not
    /// share. `ends` may leave `energy_in_j` zero for IDA-PBC, which does not read it.
    pub fn step_all<'s>(
        &mut self,
        k: u64,
        t_s: f64,
        potentials: &mut [f64],
        parallel: bool,
        ends: impl Fn(usize, usize, usize) -> [EndSample; 2] + Sync,
        step: impl Fn(usize) -> AgentStep<'s> + Sync,
    ) {
        let (method, every) = (self.method, &self.every);
        let (edges, agents) = (&mut self.edges, &mut self.agents);
        let one_edge = |e: usize, edge: &mut EdgeRun, v: &mut f64| {
            let [a, b] = ends(e, edge.a, edge.b);
            *v = edge.step(method, every, k, t_s, &a, &b).0.unwrap_or(0.0);
        };
        if parallel {
            rayon::join(
                || {
                    edges
                        .par_iter_mut()
                        .zip(potentials.par_iter_mut())
                        .enumerate()
                        .with_min_len(ITEMS_PER_TASK)
                        .for_each(|(e, (edge, v))| one_edge(e, edge, v))
                },
                || {
                    agents
                        .par_iter_mut()
                        .enumerate()
                        .with_min_len(ITEMS_PER_TASK)
                        .for_each(|(i, st)| st.step(&step(i)))
                },
            );
        } else {
            for (e, (edge, v)) in edges.iter_mut().zip(potentials.iter_mut()).enumerate() {
                one_edge(e, edge, v);
            }
            for (i, st) in agents.iter_mut().enumerate() {
                st.step(&step(i));
            }
        }
        if method == Method::IdaPbc {
            for v in potentials.iter() {
                self.hd += v;
            }
        }
        for i in 0..self.agents.len() {
            let s = step(i);
            self.hd += s.leader_potential_j;
            self.hd += s.storage_j;
        }
    }

    /// Edge `e` at control step `k` with a sample from only one of its ends (real time: the
    /// other end has not started yet, or is silent): that end's energy still goes into `E_ch`,
    /// so the ledger never misses energy the other end may draw on later. Returns `E_ch(k)` (J).
    pub fn edge_one_end(
        &mut self,
        e: usize,
        k: u64,
        a: Option<&EndSample>,
        b: Option<&EndSample>,
    ) -> f64 {
        self.add_channel_energy(e, k, a, b);
        self.edges[e].ledger.energy_j()
    }

    /// r-PBC: adds to `E_ch` the energy of the ends given that sampled at `k`.
    fn add_channel_energy(
        &mut self,
        e: usize,
        k: u64,
        a: Option<&EndSample>,
        b: Option<&EndSample>,
    ) {
        self.edges[e].add_channel_energy(self.method, &self.every, k, a, b);
    }

    /// Agent `i` after its command at this step. A `held` sample (a slower agent between its
    /// own steps, as the real-time recorder sees it) adds to `H_d` only.
    pub fn agent(&mut self, i: usize, s: &AgentStep<'_>, held: bool) {
        self.hd += s.leader_potential_j;
        self.hd += s.storage_j;
        if held {
            return;
        }
        self.agents[i].step(s);
    }

    /// End the step; `complete` when every agent's part of `H_d` was added.
    pub fn end_step(&mut self, complete: bool) {
        if self.method == Method::IdaPbc && complete {
            if let Some(prev) = self.hd_prev {
                self.hd_max_increase = self.hd_max_increase.max(self.hd - prev);
            }
            self.hd_prev = Some(self.hd);
        }
    }

    /// `E_ch` of edge `e` now (J).
    pub fn channel_energy_j(&self, e: usize) -> f64 {
        self.edges[e].ledger.energy_j()
    }

    /// The summary after `steps` steps: each agent's final state from `agent_end(i)`, each edge
    /// end's counters from `end(agent, edge)` (for the loop statistics), and the link ledger.
    pub fn summary<'a>(
        &self,
        steps: u64,
        agent_end: impl Fn(usize) -> AgentEnd<'a>,
        end: impl Fn(usize, usize) -> Option<EndCounters>,
        links: Vec<LinkSummary>,
        wall_time_s: f64,
    ) -> Summary {
        let ts = self.period_s;
        let rpbc = self.method == Method::RPbc;
        let channel_min = self
            .edges
            .iter()
            .map(|l| l.ledger.min_energy_j())
            .fold(f64::INFINITY, f64::min);
        let below = |last: Option<f64>| match last {
            None => Some(0.0),
            Some(t) if t + 0.5 * ts < steps as f64 * ts => Some(t + ts),
            Some(_) => None,
        };
        Summary {
            scenario: self.name.clone(),
            duration_s: steps as f64 * ts,
            agents: self
                .agents
                .iter()
                .enumerate()
                .map(|(i, st)| {
                    let a = agent_end(i);
                    AgentSummary {
                        name: self.agent_names[i].clone(),
                        model: a.model.to_string(),
                        method: a.method.to_string(),
                        z_final: a.z,
                        q_final: a.q.to_vec(),
                        path_length_m: st.path,
                        max_abs_tau: st.max_tau[..st.inputs].to_vec(),
                        singular_steps: st.singular,
                    }
                })
                .collect(),
            edges: self
                .edges
                .iter()
                .enumerate()
                .map(|(e, st)| EdgeSummary {
                    a: self.agent_names[st.a].clone(),
                    b: self.agent_names[st.b].clone(),
                    error_final_m: st.error,
                    t_below_1cm_s: below(st.last_above_cm),
                    t_below_1mm_s: below(st.last_above_mm),
                    channel_min_j: rpbc.then(|| st.ledger.min_energy_j()),
                    channel_energy_j: rpbc.then(|| st.ledger.energy_j()),
                    loop_solutions: (rpbc && st.scaled).then(|| {
                        let mut l = LoopSummary::default();
                        for c in [end(st.a, e), end(st.b, e)].into_iter().flatten() {
                            l.samples_multiple += c.loop_multiple;
                            l.taken_inner += c.loop_taken[0];
                            l.taken_outer += c.loop_taken[1];
                            l.taken_flat += c.loop_taken[2];
                        }
                        l
                    }),
                })
                .collect(),
            energy: EnergySummary {
                hd_max_increase_per_step_j: (!rpbc && self.hd_max_increase.is_finite())
                    .then_some(self.hd_max_increase),
                channel_min_j: (rpbc && channel_min.is_finite()).then_some(channel_min),
            },
            wall_time_s,
            method: self.method.as_str().to_string(),
            period_s: ts,
            steps,
            integrator: format!("rk4 x{} per period (zero-order hold)", self.substeps),
            links,
            stopped: None,
        }
    }
}
