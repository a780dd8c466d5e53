//! The deterministic single-process simulator behind `coop sim`.
//!
//! Every agent runs at the scenario's control period with a zero-order hold of its input and an
//! RK4 integration of its plant (eq. 1a) in `substeps` equal steps per period. The network
//! between the agents uses the same edge, link and reconstruction code as the agent processes.
//! The same file gives bit-identical results on every run: no clocks, no threads, no hash maps,
//! and every random draw comes from the scenario's seed.

use crate::agent;
use crate::build;
use crate::node::{self, EndTick, Node};
use crate::observe::{
    AgentMeta, AgentSample, EdgeMeta, EdgeSample, LinkSample, RunMeta, RunObserver,
};
use crate::stats::{AgentEnd, AgentStep, EndSample, RunStats};
use crate::summary::{self, RunStop, Summary};
use coop_network::Link;
use coop_scenario::Scenario;
use std::time::Instant;

/// Options of one run.
#[derive(Clone, Debug, Default)]
pub struct SimOptions {
    /// Override of the scenario's duration (s).
    pub duration_s: Option<f64>,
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

/// Every directed link's [`LinkSample`] at step time `t`, to the observers.
fn link_samples(
    scenario: &Scenario,
    nodes: &[Node],
    links: &[[Link; 2]],
    t: f64,
    observers: &mut [&mut dyn RunObserver],
) {
    let end = |agent: usize, e: usize| {
        nodes[agent]
            .ends
            .iter()
            .find(|end| end.edge == e)
            .map(|end| end.counters())
    };
    for (e, spec) in scenario.edges.iter().enumerate() {
        let ends = [spec.a, spec.b];
        for d in 0..2 {
            let (Some(sender), Some(receiver)) = (end(ends[d], e), end(ends[1 - d], e)) else {
                continue;
            };
            let sample = LinkSample {
                t_s: t,
                sender: &sender,
                receiver: &receiver,
                link: Some(links[e][d].stats()),
            };
            for o in observers.iter_mut() {
                o.link(2 * e + d, &sample);
            }
        }
    }
}

/// Runs `scenario` to the end, feeding every sample to `observers`.
pub fn run(
    scenario: &Scenario,
    options: &SimOptions,
    observers: &mut [&mut dyn RunObserver],
) -> Result<Summary, SimError> {
    let wall = Instant::now();
    let duration = options.duration_s.unwrap_or(scenario.duration_s);
    let ts = scenario.period_s;
    let steps = (duration / ts).round() as u64;
    let mut nodes: Vec<Node> = build::agents(scenario)
        .into_iter()
        .enumerate()
        .map(|(i, a)| Node::new(i, a, scenario))
        .collect::<Result<_, _>>()?;
    // links[e] = [a -> b, b -> a]; the canonical "no delay" is one control period.
    let mut links = links(scenario)?;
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
    let want_links = observers.iter().any(|o| o.wants_links());
    let mut ticks: Vec<[EndTick; 2]> = vec![[EndTick::default(); 2]; scenario.edges.len()];
    // The agent that stopped the run, at which step, and its fault: the loop ends there and the
    // summary of the steps run is still made (names are cloned only then: the loop allocates
    // nothing).
    let mut stop: Option<(usize, u64, agent::AgentFault)> = None;

    'steps: for k in 0..=steps {
        let t = k as f64 * ts;
        for (i, n) in nodes.iter_mut().enumerate() {
            if let Err(fault) = n.measure(k) {
                stop = Some((i, k, fault));
                break 'steps;
            }
        }
        for (e, spec) in scenario.edges.iter().enumerate() {
            let ends = [spec.a, spec.b];
            for slot in 0..2 {
                // links[e][1 - slot] carries packets towards `slot`.
                let node = &mut nodes[ends[slot]];
                links[e][1 - slot].deliver_due(t, |p| node.receive(e, p));
            }
        }
        for n in nodes.iter_mut() {
            n.exchange(k, t, |end, tick, packet| {
                ticks[end.edge][end.slot] = *tick;
                if let Some(p) = packet {
                    links[end.edge][end.slot].send(p, t);
                }
            });
        }
        stats.begin_step();
        for (e, spec) in scenario.edges.iter().enumerate() {
            let [ta, tb] = ticks[e];
            let end = |agent: usize, tick: &EndTick| EndSample {
                z: nodes[agent].agent.z(),
                energy_in_j: tick.energy_in_j,
            };
            let (ledger_j, err) = stats.edge(e, k, t, &end(spec.a, &ta), &end(spec.b, &tb));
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
        for (i, n) in nodes.iter_mut().enumerate() {
            if let Err(fault) = n.command(k, t) {
                stop = Some((i, k, fault));
                break 'steps;
            }
            let s = n.agent.signals();
            stats.agent(
                i,
                &AgentStep {
                    z: n.agent.z(),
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
        if want_links {
            link_samples(scenario, &nodes, &links, t, observers);
        }
        stats.end_step(true);
        if k == steps {
            break;
        }
        for n in nodes.iter_mut() {
            n.agent.advance(ts);
        }
    }
    for o in observers.iter_mut() {
        o.finish().map_err(SimError::Observer)?;
    }
    let end = |agent: usize, e: usize| {
        nodes[agent]
            .ends
            .iter()
            .find(|end| end.edge == e)
            .map(|end| end.counters())
    };
    let link_ledger = summary::link_ledger(scenario, |e, d| *links[e][d].stats(), end);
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
