//! `coop record`: reads every agent's output samples, rebuilds the simulator's per-step edge
//! samples and summary from them (the same arithmetic in the same order as `sim::run`), and
//! writes the MCAP off the real-time path. Lock-step: one round per Record tick. Real time:
//! drains every 10 ms; a round k is written once every live agent has sent k (or has moved on).

use super::control::{Control, Mode};
use super::error::DeployError;
use super::wire::{AgentOut, EndOut, FaultOut, FaultSeen, Phase, RECORDER};
use coop_engine::agent::V2;
use coop_engine::observe::LinkSample;
use coop_engine::observe::{AgentSample, EdgeSample, RunObserver};
use coop_engine::stats::{AgentEnd, AgentStep, EndSample, RunStats};
use coop_engine::summary::{LinkSummary, Summary};
use coop_engine::{self, build};
use coop_live::{
    topics, Event, Layout, Level, LiveObserver, LiveOptions, LiveServer, SceneRecorder, TimingFrame,
};
use coop_record::{ExtraChannel, McapRecorder};
use coop_transport::Sender;
use coop_transport::{Receiver, TransportNode};
use std::collections::VecDeque;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// A saturated input is logged as over once its backend's limits have not changed it for this
/// long (s): a limiter that engages every few steps is one saturation, not hundreds.
const SATURATION_QUIET_S: f64 = 0.1;

/// Lock-step: how long a recorder waits for another host's samples of a step.
const REMOTE_STEP_WAIT: Duration = Duration::from_secs(5);

/// Per-agent timing and liveness, for the run summary.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct AgentRunReport {
    pub name: String,
    pub samples: u64,
    /// Time of the last sample received (s).
    pub last_sample_s: Option<f64>,
    /// First time any of its ends was silent (s): a dead peer or emulator.
    pub silent_since_s: Option<f64>,
    /// Ends silent in its last sample: 0 when every link carries packets again at the end (a
    /// restarted peer rejoined).
    #[serde(default)]
    pub ends_silent_at_end: u32,
    /// Its edge ends at its last sample, for the run's per-link ledger.
    #[serde(default)]
    pub ends: Vec<EndReport>,
    pub cycles: u64,
    pub deadline_misses: u64,
    pub skipped: u64,
    /// Cycles that woke far too late (the process was stopped or starved); each is an event.
    #[serde(default)]
    pub stalls: u64,
    /// Wake-up latency (ns): p50, p90, p99, p99.9, p99.99, max (real time only).
    pub wake_latency_ns: Option<[u64; 6]>,
    /// Compute time (ns): p50, p99, max.
    pub compute_ns: Option<[u64; 3]>,
    /// Emulator release → read by this agent (ns): p50, p99, max.
    pub netem_to_agent_ns: Option<[u64; 3]>,
}

/// One edge end of an agent at its last sample: its counters for the run's link ledger
/// (`coop_network::EndCounters`, under the names the run summary has always used).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct EndReport {
    pub edge: u32,
    /// 0: the agent is the edge's `a`, 1: its `b`.
    pub slot: u32,
    /// Packets handed to this end: used, late (stale, duplicate, superseded), rejected, and
    /// buffered at the end (`waiting`).
    pub received: u64,
    #[serde(default)]
    pub used: u64,
    pub late: u64,
    pub rejected: u64,
    #[serde(default)]
    pub waiting: u64,
    /// Packets this end sent on its outgoing link.
    #[serde(default)]
    pub sent: u64,
    /// Energy drawn from the channel (packet level), released at the port, sent in packets and
    /// emitted at the port (J).
    pub energy_used_j: f64,
    #[serde(default)]
    pub energy_released_j: f64,
    #[serde(default)]
    pub energy_sent_j: f64,
    #[serde(default)]
    pub energy_emitted_j: f64,
    /// Scaled coupling: loop samples with several solutions, and the profile piece taken
    /// (inner, outer, flat).
    #[serde(default)]
    pub loop_multiple: u64,
    #[serde(default)]
    pub loop_taken: [u64; 3],
    /// Packets released towards it that its receive queue dropped (it was stopped): lost.
    #[serde(default)]
    pub rx_dropped: u64,
}

impl EndReport {
    /// The report of end `(edge, slot)` with counters `c`.
    pub fn new(edge: u32, slot: u32, c: &coop_network::EndCounters) -> Self {
        Self {
            edge,
            slot,
            received: c.packets_received,
            used: c.packets_used,
            late: c.packets_late,
            rejected: c.packets_rejected,
            waiting: c.packets_waiting,
            sent: c.packets_sent,
            energy_used_j: c.energy_drawn_j,
            energy_released_j: c.energy_released_j,
            energy_sent_j: c.energy_sent_j,
            energy_emitted_j: c.energy_emitted_j,
            loop_multiple: c.loop_multiple,
            loop_taken: c.loop_taken,
            rx_dropped: c.packets_dropped,
        }
    }

    /// The counters it reports.
    pub fn counters(&self) -> coop_network::EndCounters {
        coop_network::EndCounters {
            packets_received: self.received,
            packets_used: self.used,
            packets_late: self.late,
            packets_rejected: self.rejected,
            packets_waiting: self.waiting,
            packets_dropped: self.rx_dropped,
            energy_drawn_j: self.energy_used_j,
            energy_released_j: self.energy_released_j,
            packets_sent: self.sent,
            energy_sent_j: self.energy_sent_j,
            energy_emitted_j: self.energy_emitted_j,
            loop_multiple: self.loop_multiple,
            loop_taken: self.loop_taken,
        }
    }
}

/// What the recorder hands the launcher.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RecorderReport {
    pub summary: Summary,
    pub agents: Vec<AgentRunReport>,
    /// Why the MCAP file could not be written whole (a full disk, ...): the run then fails,
    /// naming the file, while the summary is still written.
    #[serde(default)]
    pub recording_error: Option<String>,
    /// What happened to the agents while they ran: stalls (a stopped or starved process),
    /// ends going silent and coming back.
    #[serde(default)]
    pub events: Vec<super::launch::ProcessEvent>,
}

struct Aggregate {
    sc: coop_scenario::Scenario,
    /// The run's bookkeeping, the simulator's (same calls, same order).
    stats: RunStats,
    last: Vec<Option<AgentOut>>,
    reports: Vec<AgentRunReport>,
    mcap: Option<McapRecorder>,
    /// Real time: one MCAP channel per agent, `/timing/<agent>`, a message per control cycle.
    timing: Vec<ExtraChannel>,
    /// The run's events so far, and their MCAP channel `/events`.
    events: Vec<super::launch::ProcessEvent>,
    events_channel: Option<ExtraChannel>,
    /// The well-known scene messages in the MCAP (`/scene`, `/tf`, `/log`).
    scene: Option<SceneRecorder>,
    /// The live view's observer (`coop run --live`): it only copies and queues.
    live: Option<LiveObserver>,
    /// A JSON message being written (reused).
    json: Vec<u8>,
    /// Per agent: the time its backend last limited its input while that is logged as going
    /// on (None: not saturated).
    limited_at: Vec<Option<f64>>,
}

/// JSON Schema of the `/events` messages.
const EVENT_SCHEMA: &str = r#"{"type":"object","properties":{"t":{"type":"number","description":"run time (s)"},"process":{"type":"string"},"what":{"type":"string"}},"required":["t","process","what"]}"#;

/// One cycle's timing as the live view shows it and the MCAP's `/timing/<agent>` records it
/// (the agent's final sample carries the quantiles).
fn timing_frame(s: &AgentOut) -> TimingFrame {
    let x = &s.timing;
    let last = s.last != 0;
    TimingFrame {
        present: true,
        k: s.k,
        cycles: x.cycles,
        deadline_misses: x.deadline_misses,
        skipped: x.skipped,
        wake_latency_ns: x.wake_latency_ns,
        compute_ns: x.compute_ns,
        wake_q_ns: last.then_some(x.wake_q_ns),
        compute_q_ns: last.then_some(x.compute_q_ns),
    }
}

impl Aggregate {
    /// One step of every agent: edges first, then agents, exactly as `sim::run` feeds observers.
    fn round(&mut self, k: u64, samples: &[Option<AgentOut>]) {
        // An agent with a longer period publishes (in real time) only on its own steps; in
        // between it holds everything, as its node does in `coop sim`: use its last sample.
        let held: Vec<Option<AgentOut>> = samples
            .iter()
            .enumerate()
            .map(|(i, s)| match s {
                None if !k.is_multiple_of(self.sc.agents[i].every.max(1)) => self.last[i],
                other => *other,
            })
            .collect();
        let original = samples;
        let samples = &held[..];
        let ts = self.sc.period_s;
        let t = k as f64 * ts;
        self.stats.begin_step();
        for (e, spec) in self.sc.edges.iter().enumerate() {
            let tick = |s: &AgentOut| *s.end_of(e).expect("agent is on its edge");
            let end = |s: &AgentOut, x: &EndOut| EndSample {
                z: V2::from(s.z_edge),
                energy_in_j: x.energy_in_j,
            };
            let (sa, sb) = match (&samples[spec.a], &samples[spec.b]) {
                (Some(sa), Some(sb)) => (sa, sb),
                (sa, sb) => {
                    // One end only (not started yet, or silent): no edge sample, but its
                    // energy into the channel is on the ledger all the same.
                    let one = |s: &Option<AgentOut>| s.as_ref().map(|s| end(s, &tick(s)));
                    self.stats
                        .edge_one_end(e, k, one(sa).as_ref(), one(sb).as_ref());
                    continue;
                }
            };
            let (ta, tb) = (tick(sa), tick(sb));
            let (ledger_j, err) = self.stats.edge(e, k, t, &end(sa, &ta), &end(sb, &tb));
            let sample = EdgeSample {
                t_s: t,
                wave_a: &ta.wave,
                wave_b: &tb.wave,
                power_a_w: ta.power_w,
                power_b_w: tb.power_w,
                ledger_j,
                error_m: err,
            };
            if let Some(m) = self.mcap.as_mut() {
                m.edge(e, &sample);
                if let Some(scene) = self.scene.as_mut() {
                    scene.edge(m, e, &sample);
                }
            }
            if let Some(live) = self.live.as_mut() {
                live.edge(e, &sample);
            }
        }
        let complete = samples.iter().all(Option::is_some);
        for (i, s) in samples.iter().enumerate() {
            let Some(s) = s else { continue };
            let (n, m) = (s.n as usize, s.m as usize);
            self.stats.agent(
                i,
                &AgentStep {
                    z: V2::from(s.z),
                    tau: &s.tau[..m],
                    singular: s.singular != 0,
                    storage_j: s.storage_j,
                    leader_potential_j: s.leader_potential_j,
                },
                original[i].is_none(),
            );
            let sample = AgentSample {
                t_s: t,
                q: &s.q[..n],
                q_dot: &s.q_dot[..n],
                z: &s.z,
                z_dot: &s.z_dot,
                r: &s.r,
                tau: &s.tau[..m],
                tau_c: &s.tau_c,
                energy_j: s.energy_j,
                storage_j: s.storage_j,
                outline: &s.outline[..s.outline_len as usize],
                singular: s.singular != 0,
            };
            if let Some(live) = self.live.as_mut() {
                live.agent(i, &sample);
                if original[i].is_some() {
                    live.timing(i, t, &timing_frame(s));
                }
            }
            if let Some(rec) = self.mcap.as_mut() {
                rec.agent(i, &sample);
                if let Some(scene) = self.scene.as_mut() {
                    scene.agent(rec, i, &sample);
                }
                // Timing only for cycles that ran (not for a held sample).
                if let (Some(ch), Some(_)) = (self.timing.get(i), &original[i]) {
                    coop_live::json::timing(&mut self.json, t, &timing_frame(s));
                    rec.write_json(*ch, t, &self.json);
                }
            }
            if original[i].is_none() {
                // Held between a slower agent's steps: nothing new to report.
                self.last[i] = Some(*s);
                continue;
            }
            self.note_events(i, s);
            let r = &mut self.reports[i];
            r.samples += 1;
            r.last_sample_s = Some(t);
            if r.silent_since_s.is_none() && s.ends().iter().any(|x| x.silent != 0) {
                r.silent_since_s = Some(t);
            }
            r.ends = s
                .ends()
                .iter()
                .map(|x| EndReport::new(x.edge, x.slot, &x.counters()))
                .collect();
            r.ends_silent_at_end = s.ends().iter().filter(|x| x.silent != 0).count() as u32;
            r.stalls = s.timing.stalls;
            r.cycles = s.timing.cycles;
            r.deadline_misses = s.timing.deadline_misses;
            r.skipped = s.timing.skipped;
            if s.last != 0 && s.timing.cycles > 0 {
                r.wake_latency_ns = Some(s.timing.wake_q_ns);
                r.compute_ns = Some(s.timing.compute_q_ns);
                r.netem_to_agent_ns = Some(s.timing.hop_rx_q_ns);
            }
            self.last[i] = Some(*s);
        }
        if self.live.is_some() || self.scene.is_some() {
            self.links(t, samples);
        }
        self.stats.end_step(complete);
    }

    /// Every directed link's ledger so far, from its two ends' counters, to the live view and
    /// the recording's `/link/<from>-<to>` (the emulator's own counters, lost and in flight,
    /// come only at the end).
    fn links(&mut self, t: f64, samples: &[Option<AgentOut>]) {
        let counters = |agent: usize, e: usize| {
            samples[agent]
                .as_ref()
                .and_then(|s| s.end_of(e).map(EndOut::counters))
        };
        for (e, spec) in self.sc.edges.iter().enumerate() {
            let ends = [spec.a, spec.b];
            for d in 0..2 {
                let (Some(sender), Some(receiver)) =
                    (counters(ends[d], e), counters(ends[1 - d], e))
                else {
                    continue;
                };
                let sample = LinkSample {
                    t_s: t,
                    sender: &sender,
                    receiver: &receiver,
                    link: None,
                };
                if let Some(live) = self.live.as_mut() {
                    live.link(2 * e + d, &sample);
                }
                if let (Some(m), Some(scene)) = (self.mcap.as_mut(), self.scene.as_mut()) {
                    scene.link(m, 2 * e + d, &sample);
                }
            }
        }
    }

    /// Events in agent `i`'s new sample `s`: a stall (its loop woke far too late: the process
    /// was stopped or starved), an end going silent or hearing packets again, its robot's
    /// backend limiting its input (saturation) or braking on a stale command (watchdog).
    fn note_events(&mut self, i: usize, s: &AgentOut) {
        let before = self.last[i];
        let ts = self.sc.period_s;
        let mut new = Vec::new();
        if s.limited_steps > before.map_or(0, |b| b.limited_steps) {
            if self.limited_at[i].is_none() {
                new.push((
                    Level::Warning,
                    s.t_s,
                    format!(
                        "input saturated: the robot's torque limits change the command ({} limited step(s) so far)",
                        s.limited_steps
                    ),
                ));
            }
            self.limited_at[i] = Some(s.t_s);
        } else if let Some(at) = self.limited_at[i] {
            if s.t_s - at >= SATURATION_QUIET_S {
                new.push((
                    Level::Info,
                    s.t_s,
                    format!(
                        "input within the robot's limits again ({} limited step(s) so far)",
                        s.limited_steps
                    ),
                ));
                self.limited_at[i] = None;
            }
        }
        if s.watchdog_brakes > before.map_or(0, |b| b.watchdog_brakes) {
            new.push((
                Level::Warning,
                s.t_s,
                format!(
                    "watchdog: the command went stale and the brakes hold the robot ({} time(s) so far)",
                    s.watchdog_brakes
                ),
            ));
        }
        if s.timing.stalls > before.map_or(0, |b| b.timing.stalls) {
            new.push((
                Level::Warning,
                s.timing.last_stall_k as f64 * ts,
                format!(
                    "stalled: its loop woke {:.1} ms late at step {} (stopped or starved); {} stall(s) so far",
                    s.timing.last_stall_ns as f64 * 1e-6,
                    s.timing.last_stall_k,
                    s.timing.stalls
                ),
            ));
        }
        for x in s.ends() {
            let was = before
                .and_then(|b| b.end_of(x.edge as usize).copied())
                .map_or(0, |y| y.silent);
            if was != x.silent {
                let e = &self.sc.edges[x.edge as usize];
                let peer = &self.sc.agents[if x.slot == 0 { e.b } else { e.a }].name;
                let (level, what) = if x.silent != 0 {
                    (
                        Level::Warning,
                        format!(
                            "no packets from {peer} for {} ms",
                            super::agent::SILENCE_NS / 1_000_000
                        ),
                    )
                } else {
                    (Level::Info, format!("packets from {peer} again"))
                };
                new.push((level, s.t_s, what));
            }
        }
        for (level, t_s, what) in new {
            self.emit(i, level, t_s, what);
        }
    }

    /// Agent `i` stopped on an error: its [`FaultOut`].
    fn fault(&mut self, i: usize, f: &FaultOut) {
        self.emit(i, Level::Error, f.t_s, format!("stopped: {}", f.what()));
    }

    /// An event of agent `i` to every place events go: the MCAP's `/events` and `/log`, the
    /// live view's `/log`, the run's report.
    fn emit(&mut self, i: usize, level: Level, t_s: f64, what: String) {
        let name = format!("agent {}", self.sc.agents[i].name);
        if let (Some(m), Some(ch)) = (self.mcap.as_mut(), self.events_channel) {
            let json = serde_json::json!({ "t": t_s, "process": name, "what": what });
            m.write_json(ch, t_s, json.to_string().as_bytes());
        }
        let event = Event {
            t_s,
            level,
            process: name.clone(),
            what: what.clone(),
        };
        if let (Some(m), Some(scene)) = (self.mcap.as_mut(), self.scene.as_mut()) {
            scene.event(m, &event);
        }
        if let Some(live) = self.live.as_mut() {
            live.event(event);
        }
        self.events.push(super::launch::ProcessEvent {
            t_s,
            process: name,
            what,
        });
    }

    /// The summary after `steps_done` steps (the launcher adds the link ledger: it needs the
    /// emulator's counters).
    fn summary(&self, steps_done: u64) -> Summary {
        let sc = &self.sc;
        let built = build::agents(sc);
        let last: Vec<AgentOut> = self.last.iter().map(|s| s.unwrap_or_default()).collect();
        self.stats.summary(
            steps_done,
            |i| AgentEnd {
                model: built[i].kind(),
                method: built[i].method(),
                z: last[i].z,
                q: &last[i].q[..built[i].dims().0],
            },
            |agent, e| last[agent].end_of(e).map(EndOut::counters),
            Vec::<LinkSummary>::new(),
            0.0,
        )
    }
}

/// This host's agents' fault channels: why one stopped, and the answer that lets it exit.
struct Faults(Vec<Option<(Receiver<FaultOut>, Sender<FaultSeen>)>>);

impl Faults {
    /// Logs every fault waiting and answers each.
    fn poll(&self, agg: &mut Aggregate) -> Result<(), DeployError> {
        for (i, f) in self.0.iter().enumerate() {
            let Some((rx, seen)) = f else { continue };
            while let Some(x) = rx.try_receive()? {
                agg.fault(i, &x);
                // Best effort: an agent gone meanwhile is no reason for the recorder to stop.
                let _ = seen.send(FaultSeen { k: x.k });
            }
        }
        Ok(())
    }
}

/// Groups real-time samples into rounds.
struct Rounds {
    queues: Vec<VecDeque<AgentOut>>,
    /// A round waits at most this many steps for a missing agent.
    patience: u64,
}

impl Rounds {
    /// Emits every round that is ready (or, when `flush`, every round left).
    fn emit(&mut self, agg: &mut Aggregate, flush: bool) {
        let n = self.queues.len();
        let mut round: Vec<Option<AgentOut>> = vec![None; n];
        loop {
            let Some(k) = self
                .queues
                .iter()
                .filter_map(|q| q.front().map(|s| s.k))
                .min()
            else {
                return;
            };
            let newest = self
                .queues
                .iter()
                .filter_map(|q| q.back().map(|s| s.k))
                .max()
                .unwrap_or(k);
            let all_here = self
                .queues
                .iter()
                .all(|q| q.front().is_some_and(|s| s.k >= k));
            if !(all_here || flush || newest >= k + self.patience) {
                return;
            }
            for (i, q) in self.queues.iter_mut().enumerate() {
                round[i] = match q.front() {
                    Some(s) if s.k == k => q.pop_front(),
                    _ => None,
                };
            }
            agg.round(k, &round);
        }
    }
}

/// Runs the recorder until Finish; writes the report to `report` and closes `mcap`. With
/// `live`, it also serves the live view there (port 0: any free port; the address is printed).
pub fn run(
    ctl: Control,
    mcap: Option<PathBuf>,
    report: PathBuf,
    live: Option<SocketAddr>,
) -> Result<(), DeployError> {
    let sc = ctl.scenario.clone();
    let node_t = TransportNode::named(RECORDER).create()?;
    // Across hosts: this host's agents over iceoryx2, the others' samples over Zenoh.
    let mut across = match ctl.host {
        Some(h) => Some(super::samples_across::SampleExchange::open(
            &sc, h, &ctl.run,
        )?),
        None => None,
    };
    let outs: Vec<Option<Receiver<AgentOut>>> = sc
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| match ctl.is_here(i) {
            true => ctl.services.out_receiver(&node_t, &a.name).map(Some),
            false => Ok(None),
        })
        .collect::<Result<_, _>>()?;
    let faults = Faults(
        sc.agents
            .iter()
            .enumerate()
            .map(|(i, a)| match ctl.is_here(i) {
                true => Ok(Some((
                    ctl.services.fault_receiver(&node_t, &a.name)?,
                    ctl.services.fault_seen_sender(&node_t, &a.name)?,
                ))),
                false => Ok(None),
            })
            .collect::<Result<_, DeployError>>()?,
    );
    let names: Vec<String> = sc.agents.iter().map(|a| a.name.clone()).collect();
    let mut recorder = match &mcap {
        Some(p) => Some(McapRecorder::create(p)?),
        None => None,
    };
    let mut timing = Vec::new();
    let mut events_channel = None;
    let meta = coop_engine::meta(&sc);
    let mut scene = recorder
        .as_ref()
        .map(|_| SceneRecorder::new(Layout::of(&sc)));
    // The live view: served off the recorder's thread, fed by an observer that never waits.
    let mut server = match live {
        Some(addr) => {
            let s = LiveServer::start(
                addr,
                Layout::of(&sc),
                ctl.mode == Mode::RealTime,
                LiveOptions::default(),
            )?;
            eprintln!(
                "coop record: live view on {} (Foxglove: Open connection, Foxglove WebSocket)",
                s.url()
            );
            Some(s)
        }
        None => None,
    };
    let mut live = server.as_ref().map(LiveServer::observer);
    if let Some(l) = live.as_mut() {
        // Only queues the run's start event: it cannot fail.
        let _ = l.start(&meta);
    }
    if let Some(r) = recorder.as_mut() {
        r.start_run(&meta)?;
        if let Some(s) = scene.as_mut() {
            s.start(r, &meta)?;
        }
        if ctl.mode == Mode::RealTime {
            events_channel = Some(r.add_json_channel("/events", "coop.RunEvent", EVENT_SCHEMA)?);
            for a in &sc.agents {
                timing.push(r.add_json_channel(
                    &topics::timing(&a.name),
                    topics::TIMING_SCHEMA_NAME,
                    topics::TIMING_SCHEMA,
                )?);
            }
        }
    }
    let mut agg = Aggregate {
        stats: RunStats::new(&sc)?,
        last: vec![None; sc.agents.len()],
        reports: sc
            .agents
            .iter()
            .map(|a| AgentRunReport {
                name: a.name.clone(),
                ..AgentRunReport::default()
            })
            .collect(),
        mcap: recorder,
        timing,
        events: Vec::new(),
        events_channel,
        scene,
        live,
        json: Vec::with_capacity(512),
        limited_at: vec![None; sc.agents.len()],
        sc: sc.clone(),
    };
    if let (Some(x), Mode::LockStep) = (&across, ctl.mode) {
        x.wait_for_receivers(std::time::Duration::from_secs(15), &names)?;
    }
    let port = ctl.port(&node_t, RECORDER, sc.agents.len() as u32 + 1)?;
    port.ack(Phase::Ready, 0)?;
    let mut rounds = Rounds {
        queues: vec![VecDeque::new(); sc.agents.len()],
        patience: ((0.2 / sc.period_s).ceil() as u64).max(2),
    };
    let mut drain = |rounds: &mut Rounds, step: Option<u64>| -> Result<(), DeployError> {
        for (i, r) in outs.iter().enumerate() {
            let Some(r) = r else { continue };
            while let Some(s) = r.try_receive()? {
                if let Some(x) = across.as_mut() {
                    x.publish(i, &s)?;
                }
                rounds.queues[i].push_back(s);
            }
        }
        if let Some(x) = across.as_mut() {
            match step {
                Some(k) => x.wait_for_step(k, &mut rounds.queues, REMOTE_STEP_WAIT, &names)?,
                None => x.drain_into(&mut rounds.queues)?,
            }
        }
        Ok(())
    };
    let mut max_k = 0;
    loop {
        let tick = match ctl.mode {
            Mode::LockStep => Some(port.next_tick_polling(|| faults.poll(&mut agg))?),
            Mode::RealTime => {
                port.waiter.wait(Duration::from_millis(10))?;
                faults.poll(&mut agg)?;
                port.try_tick()?
            }
        };
        match tick {
            Some((Phase::Record, k)) => {
                drain(&mut rounds, Some(k))?;
                rounds.emit(&mut agg, true);
                max_k = k;
                port.ack(Phase::Record, k)?;
            }
            Some((Phase::Finish, _)) | Some((Phase::Stop, _)) => {
                faults.poll(&mut agg)?;
                drain(&mut rounds, None)?;
                // Across hosts the other hosts' final samples may still be on their way.
                if let Some(x) = across.as_mut() {
                    x.wait_for_last(&mut rounds.queues, REMOTE_STEP_WAIT)?;
                }
                for q in &rounds.queues {
                    if let Some(s) = q.back() {
                        max_k = max_k.max(s.k);
                    }
                }
                rounds.emit(&mut agg, true);
                for s in agg.last.iter().flatten() {
                    max_k = max_k.max(s.k);
                }
                let summary = agg.summary(max_k);
                // A recording that failed does not stop the summary: both are reported.
                if let Some(l) = agg.live.as_mut() {
                    let _ = l.finish();
                }
                let recording_error = match agg.mcap.take() {
                    Some(mut m) => {
                        if let Some(s) = agg.scene.as_mut() {
                            s.finish(&mut m);
                        }
                        m.finish().err().map(|e| e.to_string())
                    }
                    None => None,
                };
                let rep = RecorderReport {
                    summary,
                    agents: agg.reports.clone(),
                    recording_error,
                    events: agg.events.clone(),
                };
                let json = serde_json::to_vec_pretty(&rep).map_err(|source| DeployError::Json {
                    what: "the recorder's report".to_string(),
                    source,
                })?;
                std::fs::write(&report, json)
                    .map_err(|e| DeployError::file("writing", &report, e))?;
                port.ack(Phase::Finish, max_k)?;
                // The live view's last messages go out while the launcher stops the others.
                if let Some(s) = server.take() {
                    s.finish();
                }
                // Wait for Stop (bounded by the launcher-silence limit).
                loop {
                    if let (Phase::Stop, _) = port.next_tick()? {
                        return Ok(());
                    }
                }
            }
            Some(_) => {}
            None => {
                drain(&mut rounds, None)?;
                rounds.emit(&mut agg, false);
            }
        }
    }
}
