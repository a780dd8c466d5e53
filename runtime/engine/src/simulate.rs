//! The deterministic single-process simulator behind `coop sim`.
//!
//! Every agent runs at the scenario's control period with a zero-order hold of its input and an
//! RK4 integration of its plant (eq. 1a) in `substeps` equal steps per period. The network
//! between the agents uses the same edge, link and reconstruction code as the agent processes.
//! The same file gives bit-identical results on every run and on any number of threads: no
//! clocks, no hash maps, every random draw from the scenario's seed, and the agents' steps on
//! several threads ([`SimOptions::threads`]) only where no agent reads what another writes.

use crate::agent;
use crate::build;
use crate::node::{self, EndTick, Node};
use crate::observe::{
    AgentMeta, AgentSample, EdgeMeta, EdgeSample, LinkSample, RunMeta, RunObserver,
};
use crate::stats::{AgentEnd, AgentStep, EndSample, RunStats};
use crate::summary::{self, RunStop, Summary};
use coop_network::prefetch::prefetch;
use coop_network::Link;
use coop_network::WavePacket;
use coop_scenario::Scenario;
use std::time::Instant;

/// Options of one run.
#[derive(Clone, Debug, Default)]
pub struct SimOptions {
    /// Override of the scenario's duration (s).
    pub duration_s: Option<f64>,
    /// Threads that step the agents: `None` every core, `Some(1)` the calling thread only. A run
    /// of fewer than [`PARALLEL_MIN_AGENTS`] agents runs on the calling thread whatever this
    /// says (threads would cost more than they save). The result is the same to the bit for
    /// every value.
    pub threads: Option<usize>,
}

/// Agents from which a run steps them on several threads.
pub const PARALLEL_MIN_AGENTS: usize = 256;

/// Agents per parallel task: enough work (about 10 us) to amortise handing a task to a thread.
const AGENTS_PER_TASK: usize = 64;

/// The thread pool of a run of `agents` agents on `threads` threads (`None`: every core), or
/// none for a serial run.
fn pool(threads: Option<usize>, agents: usize) -> Option<rayon::ThreadPool> {
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if threads <= 1 || agents < PARALLEL_MIN_AGENTS {
        return None;
    }
    // A pool that cannot be built (no threads left) leaves the run serial, with the same result.
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("coop-sim-{i}"))
        .build()
        .ok()
}

/// Why a node's pass stopped.
enum Fault {
    Measure(agent::AgentFault),
    Command(agent::AgentFault),
}

/// Every edge end's network state, in flat arrays indexed by end: node `i`'s ends are
/// `first[i] .. first[i + 1]`, in the node's end order, so a pass over the nodes walks each
/// array once from start to end (at many agents one heap block per node's ends and links was a
/// cache miss per block).
struct Ends {
    /// Index of each node's first end; `first[nodes]` is the number of ends.
    first: Vec<usize>,
    /// The link carrying packets towards each end: `links[e][1 - slot]`.
    inbound: Vec<Link>,
    /// The other end of each end's edge.
    peer: Vec<usize>,
    /// What each end did at its last step.
    ticks: Vec<EndTick>,
    /// Per edge, its ends: `edge[e][slot]`.
    edge: Vec<[usize; 2]>,
}

impl Ends {
    /// Numbers the nodes' ends and moves each directed link to the end it delivers to.
    fn new(nodes: &[Node], links: Vec<[Link; 2]>) -> Self {
        let mut first = Vec::with_capacity(nodes.len() + 1);
        first.push(0);
        for n in nodes {
            first.push(first.last().copied().unwrap_or(0) + n.ends.len());
        }
        let mut edge = vec![[usize::MAX; 2]; links.len()];
        for (n, &x0) in nodes.iter().zip(first.iter()) {
            for (j, end) in n.ends.iter().enumerate() {
                edge[end.edge][end.slot] = x0 + j;
            }
        }
        let mut links: Vec<[Option<Link>; 2]> =
            links.into_iter().map(|[a, b]| [Some(a), Some(b)]).collect();
        let ends = nodes.iter().flat_map(|n| n.ends.iter());
        let (inbound, peer) = ends
            .map(|end| {
                let link = links[end.edge][1 - end.slot]
                    .take()
                    .expect("one inbound link per edge end");
                (link, edge[end.edge][1 - end.slot])
            })
            .unzip();
        Self {
            ticks: vec![EndTick::default(); first[nodes.len()]],
            first,
            inbound,
            peer,
            edge,
        }
    }
}

/// What the bookkeeping ([`RunStats::agent`]) takes from one agent after its command, copied in
/// the pass while the agent is in cache: at many agents, reading it from the agents after the
/// pass was a cache miss per agent.
#[derive(Clone, Copy, Debug, Default)]
struct AgentTick {
    /// The input tau (first `m` entries; N m or N).
    tau: [f64; agent::MAX_N],
    m: usize,
    singular: bool,
    /// The law's storage this step (J).
    storage_j: f64,
    /// The leader potential this step (J).
    leader_potential_j: f64,
}

impl AgentTick {
    fn of(node: &Node) -> Self {
        let s = node.agent.signals();
        Self {
            tau: s.tau,
            m: s.m,
            singular: s.singular,
            storage_j: s.storage_j,
            leader_potential_j: node.leader_potential_j,
        }
    }
}

/// One control step of one node ([`run`]).
struct Pass<'a> {
    k: u64,
    t_s: f64,
    ts: f64,
    /// What every end sent at the previous step, by end.
    sent_before: &'a [Option<WavePacket>],
}

/// One node's share of the flat per-end arrays ([`Ends`]) for one pass: its ends' slices.
struct NodeEnds<'s> {
    inbound: &'s mut [Link],
    peer: &'s [usize],
    ticks: &'s mut [EndTick],
    /// What its ends send at this step.
    out: &'s mut [Option<WavePacket>],
}

impl Pass<'_> {
    /// One node's step; `z` gets its `z` at this step's measurement (for the edge statistics),
    /// `tick` what the bookkeeping takes from it after its command, and `fault` how its pass
    /// failed, written only then ([`Stepping::faults`]). Returns whether it failed.
    fn node(
        &self,
        node: &mut Node,
        z: &mut crate::agent::V2,
        tick: &mut AgentTick,
        fault: &mut Option<Fault>,
        ends: NodeEnds<'_>,
    ) -> bool {
        let (k, t) = (self.k, self.t_s);
        ends.out.fill(None);
        // What the peers sent at step k - 1 enters the links at its send time, after the links
        // delivered at k - 1 (as an agent process sends after it received).
        let t_before = k.saturating_sub(1) as f64 * self.ts;
        let sent_before = |peer: usize| (k > 0).then(|| self.sent_before[peer].as_ref()).flatten();
        if k > 0 {
            node.agent.advance(self.ts);
        }
        if let Err(f) = node.measure(k) {
            *fault = Some(Fault::Measure(f));
            for (link, &peer) in ends.inbound.iter_mut().zip(ends.peer) {
                if let Some(p) = sent_before(peer) {
                    link.send(p, t_before);
                }
            }
            return true;
        }
        *z = node.agent.z();
        // Each inbound link takes the peer's packet and delivers what is due in one call (the
        // plant's advance and the measurement touch no link or end, so sending after them is
        // the same as before them; a failed measurement sends only, above).
        for ((link, &peer), end) in ends.inbound.iter_mut().zip(ends.peer).zip(&mut node.ends) {
            match sent_before(peer) {
                Some(p) => link.send_then_deliver_due(p, t_before, t, |p| end.receive(p)),
                None => link.deliver_due(t, |p| end.receive(p)),
            };
        }
        let mut j = 0;
        let (ticks, out) = (ends.ticks, ends.out);
        node.exchange(k, t, |_, tick, packet| {
            ticks[j] = *tick;
            out[j] = packet.copied();
            j += 1;
        });
        if let Err(f) = node.command(k, t) {
            *fault = Some(Fault::Command(f));
            return true;
        }
        *tick = AgentTick::of(node);
        false
    }
}

/// Nodes ahead of the one stepping whose blocks (agent, ends, inbound links, the packets their
/// peers sent) a pass asks the CPU to load ([`prefetch`]): far enough for a miss to memory
/// (about 0.1-0.2 us) to finish while one node steps (about 0.5 us), near enough that the
/// lines are still in cache when used.
const PREFETCH_AHEAD: usize = 2;

/// Most of an agent a pass prefetches (B): a simulated agent (law, model, plant, signals) is a
/// few hundred bytes to a few kilobytes.
const PREFETCH_AGENT_BYTES: usize = 4096;

/// A run of consecutive nodes with their slices of the per-node and per-end arrays: a pass
/// takes a block node by node, or splits it in two halves on two threads (each node writes
/// only its own slices, so the split changes no operation).
struct Block<'s> {
    nodes: &'s mut [Node],
    z: &'s mut [crate::agent::V2],
    agent_ticks: &'s mut [AgentTick],
    faults: &'s mut [Option<Fault>],
    /// `first[i] - first[0]`: node i's first end in the slices below; one more than `nodes`.
    first: &'s [usize],
    inbound: &'s mut [Link],
    peer: &'s [usize],
    ticks: &'s mut [EndTick],
    sent: &'s mut [Option<WavePacket>],
}

impl Block<'_> {
    /// Steps every node of the block; on the current rayon pool when `parallel`, in tasks of at
    /// most [`AGENTS_PER_TASK`] nodes. Returns whether a node failed.
    fn pass(self, pass: &Pass<'_>, parallel: bool) -> bool {
        let n = self.nodes.len();
        if parallel && n > AGENTS_PER_TASK {
            let (left, right) = self.split(n / 2);
            let (a, b) = rayon::join(|| left.pass(pass, true), || right.pass(pass, true));
            return a | b;
        }
        let x0 = self.first[0];
        let mut failed = false;
        for i in 0..n {
            if i + PREFETCH_AHEAD < n {
                let ahead = i + PREFETCH_AHEAD;
                let next = &self.nodes[ahead];
                prefetch(&*next.agent, PREFETCH_AGENT_BYTES);
                for end in &next.ends {
                    prefetch(end, next.end_bytes());
                }
                let ends = self.first[ahead] - x0..self.first[ahead + 1] - x0;
                for (link, &peer) in self.inbound[ends.clone()].iter().zip(&self.peer[ends]) {
                    link.prefetch();
                    // The packet the peer sent at the previous step: anywhere in the array on a
                    // random graph, whose neighbours' indices are far apart (a third of its
                    // pass waited on this load).
                    prefetch(&pass.sent_before[peer], usize::MAX);
                }
            }
            let (node, z) = (&mut self.nodes[i], &mut self.z[i]);
            let (tick, fault) = (&mut self.agent_ticks[i], &mut self.faults[i]);
            let ends = self.first[i] - x0..self.first[i + 1] - x0;
            let ends = NodeEnds {
                inbound: &mut self.inbound[ends.clone()],
                peer: &self.peer[ends.clone()],
                ticks: &mut self.ticks[ends.clone()],
                out: &mut self.sent[ends],
            };
            failed |= pass.node(node, z, tick, fault, ends);
        }
        failed
    }

    /// The first `m` nodes and the rest.
    fn split(self, m: usize) -> (Self, Self) {
        let x = self.first[m] - self.first[0];
        let (nodes, nodes_r) = self.nodes.split_at_mut(m);
        let (z, z_r) = self.z.split_at_mut(m);
        let (agent_ticks, agent_ticks_r) = self.agent_ticks.split_at_mut(m);
        let (faults, faults_r) = self.faults.split_at_mut(m);
        let (inbound, inbound_r) = self.inbound.split_at_mut(x);
        let (peer, peer_r) = self.peer.split_at(x);
        let (ticks, ticks_r) = self.ticks.split_at_mut(x);
        let (sent, sent_r) = self.sent.split_at_mut(x);
        (
            Block {
                nodes,
                z,
                agent_ticks,
                faults,
                first: &self.first[..=m],
                inbound,
                peer,
                ticks,
                sent,
            },
            Block {
                nodes: nodes_r,
                z: z_r,
                agent_ticks: agent_ticks_r,
                faults: faults_r,
                first: &self.first[m..],
                inbound: inbound_r,
                peer: peer_r,
                ticks: ticks_r,
                sent: sent_r,
            },
        )
    }
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Edge(#[from] node::EdgeBuildError),
    /// An agent faulted (e.g. an input beyond its bound) and the run stopped there; `summary`
    /// is of the steps run, with [`Summary::stopped`] saying where and why (none when it
    /// faulted before the first step).
    #[error("agent {agent} stopped the run at step {step} (t = {t_s:.4} s): {fault}")]
    Agent {
        agent: String,
        step: u64,
        t_s: f64,
        fault: Box<agent::AgentFault>,
        summary: Option<Box<Summary>>,
    },
    #[error("link {from} -> {to}: {message}")]
    Link {
        from: String,
        to: String,
        message: String,
    },
    #[error("observer: {0}")]
    Observer(crate::observe::ObserverError),
}

/// The run's metadata for observers.
pub fn meta(scenario: &Scenario) -> RunMeta {
    RunMeta {
        scenario: scenario.name.clone(),
        period_s: scenario.period_s,
        agents: scenario
            .agents
            .iter()
            .map(|a| {
                let (n, m) = a.model.dims();
                AgentMeta {
                    name: a.name.clone(),
                    model: a.model.kind().to_string(),
                    method: scenario.method.as_str().to_string(),
                    n,
                    m,
                    l: 2,
                }
            })
            .collect(),
        edges: scenario
            .edges
            .iter()
            .map(|e| EdgeMeta {
                a: e.a,
                b: e.b,
                z_star: e.z_star.to_vec(),
            })
            .collect(),
    }
}

/// The directed links of `scenario`: `links[e] = [a -> b, b -> a]`. The canonical "no delay" is
/// one control period. The network emulator process builds its links here too, so both move
/// packets through the same models with the same seeds.
///
/// A packet's energy is charged with the edge's network period, the slower end's period
/// (docs/algorithms.md 2.3): with a rate transition one packet carries a block of `n` control
/// steps of the faster end, and each packet of the slower end stands for its own period.
pub fn links(scenario: &Scenario) -> Result<Vec<[Link; 2]>, SimError> {
    let ts = scenario.period_s;
    let mut links = Vec::with_capacity(scenario.edges.len());
    for (e, pair) in scenario.network.links.iter().enumerate() {
        let ends = [scenario.edges[e].a, scenario.edges[e].b];
        let every = ends.map(|i| scenario.agents[i].every.max(1));
        let packet_period_s = ts * every[0].max(every[1]) as f64;
        let build = |dir: usize| {
            pair[dir]
                .build(ts, &scenario.base_dir)
                .map(|link| link.with_packet_period(packet_period_s))
                .map_err(|err| SimError::Link {
                    from: scenario.agents[ends[dir]].name.clone(),
                    to: scenario.agents[ends[1 - dir]].name.clone(),
                    message: err.to_string(),
                })
        };
        links.push([build(0)?, build(1)?]);
    }
    Ok(links)
}

/// The counters of agent `agent`'s end of edge `e` (None: it has no end there).
fn end_counters(nodes: &[Node], agent: usize, e: usize) -> Option<coop_network::EndCounters> {
    nodes[agent]
        .ends
        .iter()
        .find(|end| end.edge == e)
        .map(|end| end.counters())
}

/// Every directed link's [`LinkSample`] at step time `t`, to the observers. Link `2 e + d` of
/// edge e is the inbound link of the end in slot `1 - d`.
fn link_samples(
    scenario: &Scenario,
    nodes: &[Node],
    ends: &Ends,
    t: f64,
    observers: &mut [&mut dyn RunObserver],
) {
    let end = |agent: usize, e: usize| end_counters(nodes, agent, e);
    for (e, spec) in scenario.edges.iter().enumerate() {
        let agents = [spec.a, spec.b];
        for d in 0..2 {
            let (Some(sender), Some(receiver)) = (end(agents[d], e), end(agents[1 - d], e)) else {
                continue;
            };
            let sample = LinkSample {
                t_s: t,
                sender: &sender,
                receiver: &receiver,
                link: Some(ends.inbound[ends.edge[e][1 - d]].stats()),
            };
            for o in observers.iter_mut() {
                o.link(2 * e + d, &sample);
            }
        }
    }
}

/// The stepping loop of [`run`] over its nodes.
struct Stepping<'a> {
    scenario: &'a Scenario,
    steps: u64,
    ts: f64,
    nodes: &'a mut [Node],
    ends: &'a mut Ends,
    /// Each node's `z` at this step's measurement.
    z: &'a mut [crate::agent::V2],
    /// What the bookkeeping takes from each agent at this step.
    agent_ticks: &'a mut [AgentTick],
    /// How each node's pass failed: `None` until it fails. A pass writes a node's entry only
    /// when it fails, and the first step with a failure ends the run, so an entry never holds
    /// a fault of an earlier step. (Reset at every pass, each 104-byte entry was one more cache
    /// line per node and step.)
    faults: &'a mut [Option<Fault>],
    stats: &'a mut RunStats,
    pool: Option<&'a rayon::ThreadPool>,
    /// Some observer wants [`LinkSample`]s.
    want_links: bool,
}

impl Stepping<'_> {
    /// One pass over every node at step `k`, writing what the ends send into `sent`; returns
    /// whether a node failed.
    fn pass(&mut self, pass: &Pass<'_>, sent: &mut [Option<WavePacket>]) -> bool {
        let block = Block {
            nodes: &mut *self.nodes,
            z: &mut *self.z,
            agent_ticks: &mut *self.agent_ticks,
            faults: &mut *self.faults,
            first: &self.ends.first,
            inbound: &mut self.ends.inbound,
            peer: &self.ends.peer,
            ticks: &mut self.ends.ticks,
            sent,
        };
        match self.pool {
            Some(pool) => pool.install(|| block.pass(pass, true)),
            None => block.pass(pass, false),
        }
    }

    /// The bookkeeping of step `k` for every edge and every agent without observers
    /// ([`RunStats::step_all`]): on the pool when the run has one (its loop is on it), the same
    /// result as the loops of [`Stepping::run`] with observers. An edge's ends are read only
    /// for what the books need: the agents' `z` and, for r-PBC, the energy the ends put in (at
    /// many edges each end's tick was a cache miss).
    fn books(&mut self, k: u64, t: f64, potentials: &mut [f64]) {
        let parallel = self.pool.is_some();
        let (ends, z, ticks) = (&*self.ends, &*self.z, &*self.agent_ticks);
        let rpbc = self.scenario.method == coop_scenario::Method::RPbc;
        let edge_ends = |e: usize, a: usize, b: usize| {
            let end = |agent: usize, slot: usize| EndSample {
                z: z[agent],
                energy_in_j: if rpbc {
                    ends.ticks[ends.edge[e][slot]].energy_in_j
                } else {
                    0.0
                },
            };
            [end(a, 0), end(b, 1)]
        };
        let agent_step = |i: usize| {
            let a = &ticks[i];
            AgentStep {
                z: z[i],
                tau: &a.tau[..a.m],
                singular: a.singular,
                storage_j: a.storage_j,
                leader_potential_j: a.leader_potential_j,
            }
        };
        self.stats
            .step_all(k, t, potentials, parallel, edge_ends, agent_step);
    }

    /// Steps `0 ..= steps`; returns the agent that stopped the run, at which step, and its fault.
    fn run(
        &mut self,
        observers: &mut [&mut dyn RunObserver],
    ) -> Option<(usize, u64, agent::AgentFault)> {
        // The packets each end sent at this pass and at the previous one (by end).
        let mut sent: Vec<Option<WavePacket>> = vec![None; self.ends.peer.len()];
        let mut sent_before = sent.clone();
        // The agent that stopped the run, at which step, and its fault: the loop ends there and
        // the summary of the steps run is still made (names are cloned only then: the loop
        // allocates nothing).
        let mut stop: Option<(usize, u64, agent::AgentFault)> = None;
        // Whether the last pass's packets still go into the links (not after a failed
        // measurement: nothing was sent at that step).
        let mut send_last = true;
        // The books in one go (on the pool if any): only without observers (they take the
        // samples in order on this thread, and then the loop is not on the pool) and for a
        // step without a fault (a command fault stops the books at that agent).
        let fast_books = observers.is_empty() && !self.want_links;
        let edges = self.scenario.edges.len();
        let mut potentials = vec![0.0; if fast_books { edges } else { 0 }];
        'steps: for k in 0..=self.steps {
            let t = k as f64 * self.ts;
            std::mem::swap(&mut sent, &mut sent_before);
            let pass = Pass {
                k,
                t_s: t,
                ts: self.ts,
                sent_before: &sent_before,
            };
            let failed = self.pass(&pass, &mut sent);
            // A failed measurement stops the run before anything of the step is counted.
            let measure_failed = || {
                self.faults
                    .iter()
                    .position(|f| matches!(f, Some(Fault::Measure(_))))
            };
            if let Some(i) = failed.then(measure_failed).flatten() {
                if let Some(Fault::Measure(fault)) = self.faults[i].take() {
                    stop = Some((i, k, fault));
                }
                send_last = false;
                break 'steps;
            }
            self.stats.begin_step();
            if fast_books && !failed {
                self.books(k, t, &mut potentials);
                self.stats.end_step(true);
                if k == self.steps {
                    break;
                }
                continue;
            }
            for (e, spec) in self.scenario.edges.iter().enumerate() {
                let [xa, xb] = self.ends.edge[e];
                let (ta, tb) = (&self.ends.ticks[xa], &self.ends.ticks[xb]);
                let end = |agent: usize, tick: &EndTick| EndSample {
                    z: self.z[agent],
                    energy_in_j: tick.energy_in_j,
                };
                let (ledger_j, err) = self.stats.edge(e, k, t, &end(spec.a, ta), &end(spec.b, tb));
                let sample = EdgeSample {
                    t_s: t,
                    wave_a: &ta.wave,
                    wave_b: &tb.wave,
                    power_a_w: ta.power_w,
                    power_b_w: tb.power_w,
                    ledger_j,
                    error_m: err,
                };
                for o in observers.iter_mut() {
                    o.edge(e, &sample);
                }
            }
            for (i, n) in self.nodes.iter().enumerate() {
                if failed {
                    if let Some(Fault::Command(fault)) = self.faults[i].take() {
                        stop = Some((i, k, fault));
                        break 'steps;
                    }
                }
                let a = &self.agent_ticks[i];
                self.stats.agent(
                    i,
                    &AgentStep {
                        z: self.z[i],
                        tau: &a.tau[..a.m],
                        singular: a.singular,
                        storage_j: a.storage_j,
                        leader_potential_j: a.leader_potential_j,
                    },
                    false,
                );
                if observers.is_empty() {
                    continue;
                }
                let s = n.agent.signals();
                let sample = AgentSample {
                    t_s: t,
                    q: &s.q[..s.n],
                    q_dot: &s.q_dot[..s.n],
                    z: &s.z,
                    z_dot: &s.z_dot,
                    r: &s.y,
                    tau: &s.tau[..s.m],
                    tau_c: &s.coop,
                    energy_j: s.energy_j,
                    storage_j: s.storage_j,
                    outline: &s.outline[..s.outline_len],
                    singular: s.singular,
                };
                for o in observers.iter_mut() {
                    o.agent(i, &sample);
                }
            }
            if self.want_links {
                link_samples(self.scenario, self.nodes, self.ends, t, observers);
            }
            self.stats.end_step(true);
            if k == self.steps {
                break;
            }
        }
        // The last step's packets enter their links (their ledger counts them as sent).
        if send_last {
            let k_last = stop.as_ref().map_or(self.steps, |(_, k, _)| *k);
            let t_last = k_last as f64 * self.ts;
            for (link, &peer) in self.ends.inbound.iter_mut().zip(&self.ends.peer) {
                if let Some(p) = &sent[peer] {
                    link.send(p, t_last);
                }
            }
        }
        stop
    }
}

/// Runs `scenario` to the end, feeding every sample to `observers`.
///
/// Each control step is one pass over the nodes, every node on its own: its plant moves on by
/// one period, it measures, the packets its peers sent at the previous step enter its inbound
/// links and the links deliver what is due, its ends step (the packets they send are kept for
/// the next pass) and it commands its input. A node reads nothing another node writes
/// in the same pass (the peers' packets are those of the previous pass), so the pass runs on
/// several threads ([`SimOptions::threads`]) with the same floating-point operations as on one:
/// the result is bit-identical for every thread count. Per link the operations come in the
/// same order as in the agent processes of `coop run` (deliver at `t_k`, then send at `t_k`).
/// The bookkeeping and the observers then take the step's edges and agents in index order, on
/// the calling thread; without observers, the bookkeeping's per-edge and per-agent terms are
/// on the pool too, with their sums in index order.
pub fn run(
    scenario: &Scenario,
    options: &SimOptions,
    observers: &mut [&mut dyn RunObserver],
) -> Result<Summary, SimError> {
    let wall = Instant::now();
    let duration = options.duration_s.unwrap_or(scenario.duration_s);
    let ts = scenario.period_s;
    let steps = (duration / ts).round() as u64;
    // Every agent's edges, in edge order, from one pass over the edges.
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); scenario.agents.len()];
    for (e, spec) in scenario.edges.iter().enumerate() {
        incident[spec.a].push(e);
        incident[spec.b].push(e);
    }
    let mut nodes: Vec<Node> = build::agents(scenario)
        .into_iter()
        .enumerate()
        .map(|(i, a)| Node::on_edges(i, a, scenario, &incident[i]))
        .collect::<Result<_, _>>()?;
    drop(incident);
    // links[e] = [a -> b, b -> a]; the canonical "no delay" is one control period.
    let links = links(scenario)?;
    let mut ends = Ends::new(&nodes, links);
    let mut z: Vec<crate::agent::V2> = nodes.iter().map(|n| n.agent.z()).collect();
    let mut agent_ticks: Vec<AgentTick> = vec![AgentTick::default(); nodes.len()];
    let mut faults: Vec<Option<Fault>> = nodes.iter().map(|_| None).collect();
    let mut stats = RunStats::new(scenario)?;
    let meta = meta(scenario);
    for o in observers.iter_mut() {
        o.start(&meta).map_err(SimError::Observer)?;
    }
    // Energy and outline are for observers only (`Agent::set_observed`).
    let observed = !observers.is_empty();
    for (i, n) in nodes.iter_mut().enumerate() {
        n.agent.set_observed(observed);
        n.measure(0).map_err(|fault| SimError::Agent {
            agent: scenario.agents[i].name.clone(),
            step: 0,
            t_s: 0.0,
            fault: Box::new(fault),
            summary: None,
        })?;
    }
    let pool = pool(options.threads, nodes.len());
    let mut stepping = Stepping {
        scenario,
        steps,
        ts,
        nodes: &mut nodes,
        ends: &mut ends,
        z: &mut z,
        agent_ticks: &mut agent_ticks,
        faults: &mut faults,
        stats: &mut stats,
        pool: pool.as_ref(),
        want_links: observers.iter().any(|o| o.wants_links()),
    };
    let stop = match pool.as_ref() {
        // Without observers the whole loop runs on the pool (each step's pass then hands
        // nothing across threads from outside it, and nothing is allocated per step).
        Some(p) if observers.is_empty() => p.install(|| stepping.run(&mut [])),
        _ => stepping.run(observers),
    };
    for o in observers.iter_mut() {
        o.finish().map_err(SimError::Observer)?;
    }
    let end = |agent: usize, e: usize| end_counters(&nodes, agent, e);
    // links[e][d] carries packets towards slot 1 - d: it is that end's inbound link.
    let link_ledger = summary::link_ledger(
        scenario,
        |e, d| *ends.inbound[ends.edge[e][1 - d]].stats(),
        end,
    );
    // A stopped run ran steps 0 .. k - 1 whole (step k's commands were not all applied).
    let steps_run = stop.as_ref().map_or(steps, |(_, k, _)| *k);
    let mut summary = stats.summary(
        steps_run,
        |i| {
            let a = &nodes[i].agent;
            let s = a.signals();
            AgentEnd {
                model: a.kind(),
                method: a.method(),
                z: s.z,
                q: &s.q[..s.n],
            }
        },
        end,
        link_ledger,
        wall.elapsed().as_secs_f64(),
    );
    let names = |i: usize| scenario.agents[i].name.clone();
    summary.stopped = stop.as_ref().map(|(i, k, fault)| RunStop {
        agent: names(*i),
        step: *k,
        t_s: *k as f64 * ts,
        reason: fault.to_string(),
    });
    match stop {
        None => Ok(summary),
        Some((i, k, fault)) => Err(SimError::Agent {
            agent: names(i),
            step: k,
            t_s: k as f64 * ts,
            fault: Box::new(fault),
            summary: Some(Box::new(summary)),
        }),
    }
}
