//! `coop agent`: one agent as one process. It owns one [`Node`] and calls the same methods in the
//! same order as `coop sim` (measure, receive, exchange, command, advance), so that lock-step mode
//! is bit-identical to the simulator by construction. Packets arrive from the emulator on one rx
//! service per incoming link, leave on one tx service per outgoing link, and every step's output
//! goes to the recorder.
//!
//! The robot is the scenario's `backend` of the agent behind the `sim::agent::Agent` trait: the
//! simulated plant (integrated in step with this process's clock), a Panda over FCI (whose 1 kHz
//! state stream then paces the loop) or an Elisa-3 on the radio base station.
//!
//! An agent with a longer period than the scenario's (`period_s`, e.g. an Elisa-3 at 100 Hz)
//! sleeps to its own period in real time, at the control steps `k = every * k_own`; its plant
//! moves on through the steps in between with the held input. In lock-step it is ticked every
//! control step and its `Node` acts on its own steps only, holding everything in between,
//! exactly as in `coop sim` (bit-identical).

use super::control::{Control, Mode};
use super::error::DeployError;
use super::timing::{self, AgentStages};
use super::wire::{
    agent_process, AgentOut, EndOut, FaultOut, FaultSeen, Phase, TimingOut, WireWave,
};
use coop_engine::agent::MAX_N;
use coop_engine::node::Node;
use coop_hal::ClockSource;
use coop_rt::{CatchUp, Clock, MonotonicClock, PeriodicClock, RtRequest, VirtualClock};
use coop_scenario::BackendSpec;
use coop_transport::{Receiver, Sender, TransportError, TransportNode};
use std::time::{Duration, Instant};

/// How long an agent that stops on an error waits for the recorder to log it before it exits
/// (the recorder answers within its next 10 ms drain; a dead recorder never does).
pub const FAULT_SEEN_WAIT: Duration = Duration::from_secs(2);

/// No packet for this long on an end: the peer or the emulator is treated as silent (ns). The
/// first packet of a link is expected only after its largest delay plus a sender period
/// ([`AgentProcess::first_packet_ns`]): before that an end is waiting, not silent (with the
/// paper's 0.3-1 s delays every run used to report `silent_since_s = 0.05`).
pub const SILENCE_NS: u64 = 50_000_000;

/// A cycle that wakes this late (or ten periods late, if that is more) is a stall of the
/// process, reported as an event (ns).
pub const STALL_NS: u64 = 50_000_000;

/// What crossed the transport at one edge end: packets sent, and packets the emulator released
/// towards this end that the receive queue dropped (the emulator numbers what it releases on
/// each link, so a jump is a loss; a number that goes back is a restarted emulator).
#[derive(Clone, Copy, Debug, Default)]
struct EndTransport {
    next_release: u64,
    rx_dropped: u64,
}

impl EndTransport {
    fn received(&mut self, release_seq: u64) {
        if release_seq > self.next_release {
            self.rx_dropped += release_seq - self.next_release;
        }
        self.next_release = release_seq + 1;
    }
}

/// One agent's process state. `C` is the clock that stamps the step's stages and its packets:
/// `CLOCK_MONOTONIC` in real time; in lock-step a virtual clock that stays at 0, since virtual
/// time is the step index and nothing is timed. The clock is the only difference in `step`; the
/// pacing (ticks from the launcher, or absolute sleeps on the grid) lives in [`run`].
pub struct AgentProcess<C: Clock = MonotonicClock> {
    clock: C,
    node: Node,
    name: String,
    ts: f64,
    steps: u64,
    tx: Vec<Sender<WireWave>>,
    rx: Vec<Receiver<WireWave>>,
    out: Sender<AgentOut>,
    /// Why it stopped, to the recorder, and the recorder's answer ([`FaultOut`]).
    fault: Sender<FaultOut>,
    fault_seen: Receiver<FaultSeen>,
    sample: AgentOut,
    last_rx_ns: Vec<u64>,
    /// Per end: what crossed the transport, for the run's ledger ([`EndTransport`]).
    transport: Vec<EndTransport>,
    /// Per end: how long after the start its first packet can take (ns).
    first_packet_ns: Vec<u64>,
    timing: TimingOut,
    error: Option<TransportError>,
    /// Real time: where each step and each read packet's trip went (ns).
    stages: AgentStages,
    /// The step the plant is at (it advanced through every step before it).
    next_k: u64,
}

impl<C: Clock> AgentProcess<C> {
    /// Sets up agent `index` of the run `ctl` on the transport node `node_t`, stamping with
    /// `clock`. An error names the agent.
    pub fn new(
        ctl: &Control,
        node_t: &TransportNode,
        index: usize,
        clock: C,
    ) -> Result<Self, DeployError> {
        let name = match ctl.scenario.agents.get(index) {
            Some(a) => a.name.clone(),
            None => return Err(DeployError::NoSuchAgent { index }),
        };
        Self::set_up(ctl, node_t, index, clock, name.clone()).map_err(|e| e.in_agent(&name))
    }

    fn set_up(
        ctl: &Control,
        node_t: &TransportNode,
        index: usize,
        clock: C,
        name: String,
    ) -> Result<Self, DeployError> {
        let sc = &ctl.scenario;
        let mut agent = super::robot::agent(sc, index)?;
        if ctl.mode == Mode::LockStep && sc.agents[index].backend != BackendSpec::Sim {
            return Err(DeployError::LockStepOnRobot {
                agent: name,
                backend: sc.agents[index].backend.kind(),
            });
        }
        // Connected and reading state, not powered: the robot moves from the shared start on.
        agent
            .configure()
            .map_err(|fault| DeployError::fault(&name, fault))?;
        let mut node = Node::new(index, agent, sc)?;
        if node.ends.len() > super::wire::MAX_ENDS {
            return Err(DeployError::TooManyEnds {
                agent: name,
                ends: node.ends.len(),
                max: super::wire::MAX_ENDS,
            });
        }
        let svc = &ctl.services;
        let mut tx = Vec::new();
        let mut rx = Vec::new();
        for end in &node.ends {
            let peer = &sc.agents[end.peer].name;
            tx.push(svc.link_tx_sender_ringing(node_t, &name, peer)?);
            rx.push(svc.link_rx_receiver(node_t, peer, &name)?);
        }
        let out = svc.out_sender(node_t, &name)?;
        let fault = svc.fault_sender(node_t, &name)?;
        let fault_seen = svc.fault_seen_receiver(node_t, &name)?;
        // The incoming link of each end (links[e][d], d = 0 is a -> b, carries towards slot 1):
        // its first packet comes after its largest delay and one packet period.
        let links = coop_engine::links(sc)?;
        let first_packet_ns = node
            .ends
            .iter()
            .map(|end| {
                let link = &links[end.edge][1 - end.slot];
                ((link.max_delay_s() + link.packet_period_s()) * 1e9).ceil() as u64
            })
            .collect();
        // The simulator measures once before its loop; so do we.
        node.measure(0)
            .map_err(|fault| DeployError::fault(&name, fault))?;
        let ends = node.ends.len();
        Ok(Self {
            clock,
            node,
            name,
            ts: sc.period_s,
            steps: ctl.steps,
            tx,
            rx,
            out,
            fault,
            fault_seen,
            sample: AgentOut::default(),
            last_rx_ns: vec![0; ends],
            transport: vec![EndTransport::default(); ends],
            first_packet_ns,
            timing: TimingOut::default(),
            error: None,
            stages: AgentStages::new((sc.period_s * 1e9).round() as u64),
            next_k: 0,
        })
    }

    /// The injected clock's time (ns): `CLOCK_MONOTONIC` in real time, 0 in lock-step.
    fn stamp(&self) -> u64 {
        self.clock.now()
    }

    /// `fault` of this agent's law or robot, naming the agent.
    fn fault(&self, fault: coop_engine::agent::AgentFault) -> DeployError {
        DeployError::fault(&self.name, fault)
    }

    /// Step `k`: exactly the simulator's order for one node. RT-safe: no allocation.
    pub fn step(&mut self, k: u64, now_ns: u64) -> Result<(), DeployError> {
        let t = k as f64 * self.ts;
        // Real time after skipped grid points: the plant moved on meanwhile with the held input
        // (zero-order hold), as a physical one would. Never in lock-step (no gaps).
        while self.next_k < k {
            self.node.agent.advance(self.ts);
            self.next_k += 1;
        }
        self.next_k = k + 1;
        let t0 = self.stamp();
        self.node.measure(k).map_err(|fault| self.fault(fault))?;
        let z_edge = self.node.agent.z();
        let t1 = self.stamp();
        for (j, rx) in self.rx.iter().enumerate() {
            let edge = self.node.ends[j].edge;
            while let Some(w) = rx.try_receive()? {
                self.transport[j].received(w.release_seq);
                self.node.receive(edge, &w.packet);
                self.last_rx_ns[j] = now_ns;
                self.stages.record_packet(&w, self.clock.now(), k);
            }
        }
        let t2 = self.stamp();
        let sample = &mut self.sample;
        let tx = &self.tx;
        let error = &mut self.error;
        let transport = &mut self.transport;
        let clock = &self.clock;
        let mut publish_ns = 0u64;
        let mut j = 0;
        self.node.exchange(k, t, |end, tick, packet| {
            sample.end[j] = EndOut::new(end.edge as u32, end.slot as u32, tick, &end.counters());
            sample.end[j].rx_dropped = transport[j].rx_dropped;
            if let Some(p) = packet {
                let sent_ns = clock.now();
                if let Err(e) = tx[j].send(WireWave::sent(*p, sent_ns)) {
                    error.get_or_insert(e);
                }
                publish_ns += clock.now().saturating_sub(sent_ns);
            }
            j += 1;
        });
        if let Some(e) = self.error.take() {
            return Err(e.into());
        }
        let t3 = self.stamp();
        self.node.command(k, t).map_err(|fault| self.fault(fault))?;
        let t4 = self.stamp();
        // Path length, max |tau| and the rest of the summary's bookkeeping: the recorder's
        // coop_engine::stats::RunStats, from these samples.
        let s = self.node.agent.signals();
        let o = &mut self.sample;
        o.k = k;
        o.t_s = t;
        o.n = s.n as u32;
        o.m = s.m as u32;
        o.outline_len = s.outline_len as u32;
        o.ends = self.node.ends.len() as u32;
        o.singular = u32::from(s.singular);
        o.q = s.q;
        o.q_dot = s.q_dot;
        o.z = s.z;
        o.z_edge = [z_edge[0], z_edge[1]];
        o.z_dot = s.z_dot;
        o.r = s.y;
        o.tau = s.tau;
        o.tau_c = s.coop;
        o.energy_j = s.energy_j;
        o.storage_j = s.storage_j;
        o.leader_potential_j = self.node.leader_potential_j;
        let c = self.node.agent.backend_counters();
        o.limited_steps = c.limited_steps;
        o.watchdog_brakes = c.watchdog_brakes;
        o.outline = s.outline;
        // In lock-step `now_ns` is 0 and no end is ever silent.
        for (j, last) in self.last_rx_ns.iter().enumerate() {
            o.end[j].silent = u32::from(now_ns.saturating_sub(*last) > SILENCE_NS);
        }
        o.last = u32::from(k >= self.steps);
        o.timing = self.timing;
        self.out.send(*o)?;
        let t5 = self.stamp();
        if k < self.steps {
            self.node.agent.advance(self.ts);
        }
        let t6 = self.stamp();
        let s = &self.stages;
        s.state_read.record(t1 - t0);
        s.receive.record(t2 - t1);
        s.control.record((t3 - t2).saturating_sub(publish_ns));
        s.publish.record(publish_ns);
        s.command.record(t4 - t3);
        s.output.record(t5 - t4);
        s.plant.record(t6 - t5);
        Ok(())
    }
}

impl<C: Clock> AgentProcess<C> {
    /// Tells the recorder why this process stops ([`FaultOut`]: the error with its causes, at
    /// the step it was at) and waits, at most [`FAULT_SEEN_WAIT`], until the recorder has
    /// logged it. After the loop ended, never in a step; a transport that fails here leaves
    /// the error to the launcher alone.
    fn report_fault(&self, e: &DeployError) {
        let k = self.next_k.saturating_sub(1);
        let what = super::error::with_causes(e);
        if self
            .fault
            .send(FaultOut::new(k, k as f64 * self.ts, &what))
            .is_err()
        {
            return;
        }
        let since = Instant::now();
        while since.elapsed() < FAULT_SEEN_WAIT {
            match self.fault_seen.try_receive() {
                Ok(None) => std::thread::sleep(Duration::from_millis(2)),
                Ok(Some(_)) | Err(_) => return,
            }
        }
    }
}

/// Runs agent `index` of the run described by `ctl` until the launcher says stop.
pub fn run(
    ctl: Control,
    index: usize,
    cpu: Option<usize>,
    fifo: Option<i32>,
) -> Result<(), DeployError> {
    let name = ctl
        .scenario
        .agents
        .get(index)
        .map(|a| a.name.clone())
        .ok_or(DeployError::NoSuchAgent { index })?;
    let node_t = TransportNode::named(&agent_process(&name))
        .create()
        .map_err(|e| DeployError::from(e).in_agent(&name))?;
    match ctl.mode {
        // Virtual time is the step index: a clock that never moves, ticks from the launcher.
        Mode::LockStep => serve(
            &ctl,
            &node_t,
            index,
            &name,
            VirtualClock::free_running(0),
            lock_step,
        ),
        Mode::RealTime => serve(&ctl, &node_t, index, &name, MonotonicClock, |me, port| {
            real_time(me, port, cpu, fifo)
        }),
    }
}

/// Sets agent `index` up with `clock`, says ready, runs `pace` until it returns, and on every way
/// out brings the robot to a safe stop (a simulated one holds still).
fn serve<C: Clock>(
    ctl: &Control,
    node_t: &TransportNode,
    index: usize,
    name: &str,
    clock: C,
    pace: impl FnOnce(&mut AgentProcess<C>, &super::control::Port) -> Result<(), DeployError>,
) -> Result<(), DeployError> {
    let mut me = AgentProcess::new(ctl, node_t, index, clock)?;
    let port = ctl
        .port(node_t, &agent_process(name), index as u32)
        .map_err(|e| DeployError::from(e).in_agent(name))?;
    port.ack(Phase::Ready, 0)
        .map_err(|e| DeployError::from(e).in_agent(name))?;
    let result = pace(&mut me, &port);
    let stopped = me.node.agent.stop();
    // The robot is safe; now the recorder may learn why (its /log and events).
    if let Err(e) = &result {
        me.report_fault(e);
    }
    result?;
    stopped.map_err(|fault| DeployError::Stopping {
        agent: name.to_string(),
        fault: Box::new(fault),
    })
}

/// Lock-step pacing: one step per tick of the launcher, until it says stop.
fn lock_step<C: Clock>(
    me: &mut AgentProcess<C>,
    port: &super::control::Port,
) -> Result<(), DeployError> {
    loop {
        match port.next_tick()? {
            (Phase::Agents, k) => {
                me.step(k, 0)?;
                port.ack(Phase::Agents, k)?;
            }
            (Phase::Stop, _) => return Ok(()),
            _ => {}
        }
    }
}

/// Real-time pacing: absolute sleeps on the agent's own grid from the shared start (or the
/// robot's state stream, for a Panda), until the last step or the launcher's stop.
fn real_time(
    me: &mut AgentProcess<MonotonicClock>,
    port: &super::control::Port,
    cpu: Option<usize>,
    fifo: Option<i32>,
) -> Result<(), DeployError> {
    let start = loop {
        match port.next_tick()? {
            (Phase::Start, start) => break start,
            (Phase::Stop, _) => return Ok(()),
            _ => {}
        }
    };
    let _rt = coop_rt::apply(&RtRequest {
        cpu,
        fifo_priority: fifo,
        lock_memory: fifo.is_some(),
        ..RtRequest::default()
    });
    // The Panda's 1 kHz stream paces its loop (its read waits for the next state);
    // every other agent sleeps to its own grid.
    let paced_by_robot = matches!(me.node.agent.clock(), ClockSource::Backend { .. });
    // The agent's own period: `every` control periods (an Elisa-3 at 100 Hz sleeps
    // 10 ms); its steps are the control steps k = every * k_own.
    let every = me.node.every;
    let period_ns = (me.ts * every as f64 * 1e9).round() as u64;
    // A process (re)started after the shared start joins the grid at the next point:
    // a restarted agent rejoins with a fresh plant at the run's current step.
    let now = MonotonicClock::read();
    let k0 = if now > start {
        (now - start) / period_ns + 1
    } else {
        0
    };
    me.next_k = k0 * every;
    let mut clock = PeriodicClock::starting_at(
        MonotonicClock,
        Duration::from_nanos(period_ns),
        CatchUp::Skip,
        start + k0 * period_ns - period_ns,
    );
    for j in 0..me.last_rx_ns.len() {
        me.last_rx_ns[j] = start.max(now) + me.first_packet_ns[j];
    }
    // Power the robot (a simulated one is already running) only now, just before the
    // first step: a robot's watchdog counts from here (the Elisa-3 station's 50 ms,
    // the Panda's missed-command limit), and the set-up above may take that long.
    if !paced_by_robot {
        MonotonicClock.sleep_until((start + k0 * period_ns).saturating_sub(period_ns));
    }
    me.node.agent.start().map_err(|fault| me.fault(fault))?;
    let stall_ns = STALL_NS.max(10 * period_ns);
    let mut robot_cycles = 0u64;
    let mut robot_skipped = 0u64;
    let mut last_k_own: Option<u64> = None;
    let mut last_woke = MonotonicClock::read();
    loop {
        let tick = if paced_by_robot {
            // Latency here is the cycle's lateness against the robot's period.
            let woke = MonotonicClock::read();
            let deadline = last_woke + period_ns;
            last_woke = woke;
            robot_cycles += 1;
            coop_rt::Tick {
                index: robot_cycles,
                deadline: deadline.min(woke),
                woke,
                latency_ns: woke.saturating_sub(deadline),
                skipped_after: 0,
            }
        } else {
            clock.wait()
        };
        let k_own = if paced_by_robot {
            // The robot's clock paces the loop, this host's clock places it on the
            // grid: a slow start (the FCI handshake takes a few hundred ms) or a robot
            // clock that runs slow never leaves this agent's steps behind the others'
            // (the recorder and the other ends see its packets at their grid times).
            let on_grid = (tick.woke.saturating_sub(start) + period_ns / 2) / period_ns;
            let k_own = match last_k_own {
                Some(prev) => {
                    let k_own = on_grid.max(prev + 1);
                    robot_skipped += k_own - prev - 1;
                    k_own
                }
                None => on_grid.max(k0),
            };
            last_k_own = Some(k_own);
            k_own
        } else {
            k0 + tick.index - 1
        };
        let k = (k_own * every).min(me.steps);
        me.stages.wake.record(tick.latency_ns);
        me.timing.cycles += 1;
        me.timing.wake_latency_ns = tick.latency_ns;
        me.timing.skipped = clock.counters().skipped + robot_skipped;
        if k >= me.steps {
            let w = me.stages.wake.snapshot().summary();
            let c = me.stages.step.snapshot().summary();
            me.timing.wake_q_ns = [
                w.p50_ns,
                w.p90_ns,
                w.p99_ns,
                w.p99_9_ns,
                w.p99_99_ns,
                w.max_ns,
            ];
            me.timing.compute_q_ns = [c.p50_ns, c.p99_ns, c.max_ns];
            let h = me.stages.netem_to_agent.snapshot().summary();
            me.timing.hop_rx_q_ns = [h.p50_ns, h.p99_ns, h.max_ns];
        }
        me.step(k, tick.woke)?;
        let done = MonotonicClock.now();
        let used = done.saturating_sub(tick.deadline);
        me.timing.compute_ns = done.saturating_sub(tick.woke);
        me.stages.step.record(me.timing.compute_ns);
        // Paced by the robot, the step includes the wait for its next state; a miss is
        // then a cycle that began more than a period late (a robot sample went by).
        let missed = if paced_by_robot {
            tick.latency_ns > period_ns
        } else {
            used > period_ns
        };
        if missed {
            me.timing.deadline_misses += 1;
        }
        // A cycle that began far too late: the process was stopped (SIGSTOP, a
        // debugger, a frozen cgroup) or starved. The recorder reports it as an event.
        if tick.latency_ns >= stall_ns {
            me.timing.stalls += 1;
            me.timing.last_stall_k = k;
            me.timing.last_stall_ns = tick.latency_ns;
        }
        if k >= me.steps {
            break;
        }
        // Stopped early (Ctrl-C, SIGTERM of the launcher or of this process): leave
        // the loop; `run` brings the robot to a safe stop.
        if let Some((Phase::Stop, _)) = port.try_tick()? {
            return Ok(());
        }
    }
    if let Some(dir) = timing::timing_dir() {
        let t = &me.timing;
        let report = me
            .stages
            .report(&me.name, period_ns, t.deadline_misses, t.skipped);
        timing::write_report(&dir, &timing::agent_file(&me.name), &report)?;
    }
    port.ack(Phase::Done, me.steps)?;
    loop {
        if let (Phase::Stop, _) = port.next_tick()? {
            return Ok(());
        }
    }
}

const _: () = assert!(MAX_N >= 8);
