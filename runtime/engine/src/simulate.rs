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

/// One end's network state as the simulator keeps it.
struct Port {
    /// The link carrying packets towards this end: `links[e][1 - slot]`.
    inbound: Link,
    /// The other end of the edge: its node and its index in that node's ends.
    peer: usize,
    peer_end: usize,
}

/// What the simulator keeps per node besides the node: its ends' inbound links (in the node's
/// end order), what its ends did at their last step, its `z` at this step's measurement (for
/// the edge statistics), and how its pass failed.
struct NodeRun {
    ports: Vec<Port>,
    ticks: Vec<EndTick>,
    z: crate::agent::V2,
    fault: Option<Fault>,
}

/// Moves each directed link to the node it delivers to. Returns the nodes' runs and, per edge,
/// where its ends are: `edge_ports[e][slot] = (node, index in its ends)`.
fn node_runs(nodes: &[Node], links: Vec<[Link; 2]>) -> (Vec<NodeRun>, Vec<[(usize, usize); 2]>) {
    let mut edge_ports = vec![[(usize::MAX, usize::MAX); 2]; links.len()];
    for (i, n) in nodes.iter().enumerate() {
        for (j, end) in n.ends.iter().enumerate() {
            edge_ports[end.edge][end.slot] = (i, j);
        }
    }
    let mut links: Vec<[Option<Link>; 2]> =
        links.into_iter().map(|[a, b]| [Some(a), Some(b)]).collect();
    let runs = nodes
        .iter()
        .map(|n| NodeRun {
            ports: n
                .ends
                .iter()
                .map(|end| Port {
                    inbound: links[end.edge][1 - end.slot]
                        .take()
                        .expect("one inbound link per edge end"),
                    peer: end.peer,
                    peer_end: edge_ports[end.edge][1 - end.slot].1,
                })
                .collect(),
            ticks: vec![EndTick::default(); n.ends.len()],
            z: n.agent.z(),
            fault: None,
        })
        .collect();
    (runs, edge_ports)
}

/// One control step of one node ([`run`]).
struct Pass<'a> {
    k: u64,
    t_s: f64,
    ts: f64,
    /// What every node's ends sent at the previous step.
    sent_before: &'a [Vec<Option<WavePacket>>],
}

impl Pass<'_> {
    fn node(&self, node: &mut Node, run: &mut NodeRun, out: &mut [Option<WavePacket>]) {
        let (k, t) = (self.k, self.t_s);
        run.fault = None;
        out.fill(None);
        if k > 0 {
            // What the peers sent at step k - 1 enters the links at its send time, after the
            // links delivered at k - 1 (as an agent process sends after it received).
            let t_before = (k - 1) as f64 * self.ts;
            for port in run.ports.iter_mut() {
                if let Some(p) = &self.sent_before[port.peer][port.peer_end] {
                    port.inbound.send(p, t_before);
                }
            }
            node.agent.advance(self.ts);
        }
        if let Err(fault) = node.measure(k) {
            run.fault = Some(Fault::Measure(fault));
            return;
        }
        run.z = node.agent.z();
        for (port, end) in run.ports.iter_mut().zip(node.ends.iter_mut()) {
            port.inbound.deliver_due(t, |p| end.receive(p));
        }
        let mut j = 0;
        let ticks = &mut run.ticks;
        node.exchange(k, t, |_, tick, packet| {
            ticks[j] = *tick;
            out[j] = packet.copied();
            j += 1;
        });
        if let Err(fault) = node.command(k, t) {
            run.fault = Some(Fault::Command(fault));
        }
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
/// edge e is the inbound link of the end at `edge_ports[e][1 - d]`.
fn link_samples(
    scenario: &Scenario,
    nodes: &[Node],
    runs: &[NodeRun],
    edge_ports: &[[(usize, usize); 2]],
    t: f64,
    observers: &mut [&mut dyn RunObserver],
) {
    let end = |agent: usize, e: usize| end_counters(nodes, agent, e);
    for (e, spec) in scenario.edges.iter().enumerate() {
        let ends = [spec.a, spec.b];
        for d in 0..2 {
            let (Some(sender), Some(receiver)) = (end(ends[d], e), end(ends[1 - d], e)) else {
                continue;
            };
            let (i, j) = edge_ports[e][1 - d];
            let sample = LinkSample {
                t_s: t,
                sender: &sender,
                receiver: &receiver,
                link: Some(runs[i].ports[j].inbound.stats()),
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
    runs: &'a mut [NodeRun],
    edge_ports: &'a [[(usize, usize); 2]],
    stats: &'a mut RunStats,
    pool: Option<&'a rayon::ThreadPool>,
    /// Some observer wants [`LinkSample`]s.
    want_links: bool,
}

impl Stepping<'_> {
    /// Steps `0 ..= steps`; returns the agent that stopped the run, at which step, and its fault.
    fn run(
        &mut self,
        observers: &mut [&mut dyn RunObserver],
    ) -> Option<(usize, u64, agent::AgentFault)> {
        // The packets each node's ends sent at this pass and at the previous one (per node, per end).
        let mut sent: Vec<Vec<Option<WavePacket>>> = self
            .nodes
            .iter()
            .map(|n| vec![None; n.ends.len()])
            .collect();
        let mut sent_before = sent.clone();
        // The agent that stopped the run, at which step, and its fault: the loop ends there and
        // the summary of the steps run is still made (names are cloned only then: the loop
        // allocates nothing).
        let mut stop: Option<(usize, u64, agent::AgentFault)> = None;
        // Whether the last pass's packets still go into the links (not after a failed
        // measurement: nothing was sent at that step).
        let mut send_last = true;
        'steps: for k in 0..=self.steps {
            let t = k as f64 * self.ts;
            std::mem::swap(&mut sent, &mut sent_before);
            let pass = Pass {
                k,
                t_s: t,
                ts: self.ts,
                sent_before: &sent_before,
            };
            match self.pool {
                Some(pool) => pool.install(|| {
                    use rayon::prelude::*;
                    self.nodes
                        .par_iter_mut()
                        .zip(self.runs.par_iter_mut())
                        .zip(sent.par_iter_mut())
                        .with_min_len(AGENTS_PER_TASK)
                        .for_each(|((node, run), out)| pass.node(node, run, out));
                }),
                None => {
                    for ((node, run), out) in self
                        .nodes
                        .iter_mut()
                        .zip(self.runs.iter_mut())
                        .zip(sent.iter_mut())
                    {
                        pass.node(node, run, out);
                    }
                }
            }
            // A failed measurement stops the run before anything of the step is counted.
            if let Some(i) = self
                .runs
                .iter()
                .position(|r| matches!(r.fault, Some(Fault::Measure(_))))
            {
                if let Some(Fault::Measure(fault)) = self.runs[i].fault.take() {
                    stop = Some((i, k, fault));
                }
                send_last = false;
                break 'steps;
            }
            self.stats.begin_step();
            for (e, spec) in self.scenario.edges.iter().enumerate() {
                let [(ia, ja), (ib, jb)] = self.edge_ports[e];
                let (ta, tb) = (&self.runs[ia].ticks[ja], &self.runs[ib].ticks[jb]);
                let end = |agent: usize, tick: &EndTick| EndSample {
                    z: self.runs[agent].z,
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
                if let Some(Fault::Command(fault)) = self.runs[i].fault.take() {
                    stop = Some((i, k, fault));
                    break 'steps;
                }
                let s = n.agent.signals();
                self.stats.agent(
                    i,
                    &AgentStep {
                        z: self.runs[i].z,
                        tau: &s.tau[..s.m],
                        singular: s.singular,
                        storage_j: s.storage_j,
                        leader_potential_j: n.leader_potential_j,
                    },
                    false,
                );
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
                link_samples(
                    self.scenario,
                    self.nodes,
                    self.runs,
                    self.edge_ports,
                    t,
                    observers,
                );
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
            for run in self.runs.iter_mut() {
                for port in run.ports.iter_mut() {
                    if let Some(p) = &sent[port.peer][port.peer_end] {
                        port.inbound.send(p, t_last);
                    }
                }
            }
        }
        stop
    }
}

/// Runs `scenario` to the end, feeding every sample to `observers`.
///
/// Each control step is one pass over the nodes, every node on its own: the packets its peers
/// sent at the previous step enter its inbound links, its plant moves on by one period, it
/// measures, its inbound links deliver what is due, its ends step (the packets they send are
/// kept for the next pass) and it commands its input. A node reads nothing another node writes
/// in the same pass (the peers' packets are those of the previous pass), so the pass runs on
/// several threads ([`SimOptions::threads`]) with the same floating-point operations as on one:
/// the result is bit-identical for every thread count. Per link the operations come in the
/// same order as in the agent processes of `coop run` (deliver at `t_k`, then send at `t_k`).
/// The bookkeeping and the observers then take the step's edges and agents in index order, on
/// the calling thread.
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
    let (mut runs, edge_ports) = node_runs(&nodes, links);
    let mut stats = RunStats::new(scenario)?;
    let meta = meta(scenario);
    for o in observers.iter_mut() {
        o.start(&meta).map_err(SimError::Observer)?;
    }
    for (i, n) in nodes.iter_mut().enumerate() {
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
        runs: &mut runs,
        edge_ports: &edge_ports,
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
        |e, d| {
            let (i, j) = edge_ports[e][1 - d];
            *runs[i].ports[j].inbound.stats()
        },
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
