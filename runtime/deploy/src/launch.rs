//! The launcher behind `coop run`: starts one `coop agent` per agent, one `coop netem` and one
//! `coop record` (re-executions of this binary), drives them (lock-step: tick by tick on virtual
//! time; real time: one shared start time), supervises them, and stops all of them at the end,
//! on Ctrl-C, or when one fails, saying which and why.

use super::control::Mode;
use super::error::{with_causes, DeployError};
use super::record::RecorderReport;
use super::signals;
use super::wire::{agent_process, Ack, Phase, Services, Tick, LAUNCHER, NETEM, RECORDER};
use coop_rt::MonotonicClock;
use coop_scenario::Scenario;
use coop_transport::{Receiver, Ringer, RunId, Sender, TransportError, TransportNode, Waiter};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};

mod error;
pub use error::{describe, LaunchError};
use std::time::{Duration, Instant};

/// What to do when an agent or the emulator dies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Restart {
    /// Leave it dead: its links go silent, the others run on; the run fails at the end.
    Never,
    /// Start it again; it rejoins from its initial state.
    OnFailure,
}

impl Restart {
    pub const NAMES: [&'static str; 2] = ["never", "on-failure"];
}

impl std::str::FromStr for Restart {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "never" => Ok(Restart::Never),
            "on-failure" => Ok(Restart::OnFailure),
            _ => Err(format!("{s:?}: use never or on-failure")),
        }
    }
}

/// Options of `coop run`.
#[derive(Clone, Debug)]
pub struct LaunchOptions {
    pub scenario_path: PathBuf,
    /// The bytes of the scenario as validated: every child runs these, not the file again.
    pub scenario_text: String,
    pub mode: Mode,
    pub duration_s: Option<f64>,
    /// The method instead of the file's (`--method`), passed to every child.
    pub method: Option<String>,
    pub record: Option<PathBuf>,
    /// Serve the live view (Foxglove WebSocket protocol) from the recorder process at this
    /// address (`coop run --live`).
    pub live: Option<std::net::SocketAddr>,
    /// Overrides every process's policy (the scenario's per agent, `never` for the emulator).
    pub restart: Option<Restart>,
    /// First CPU to pin agents to (agent i on cpu0 + i, modulo the CPUs); None: no pinning.
    pub cpu0: Option<usize>,
    /// SCHED_FIFO priority for agents (real time).
    pub fifo: Option<i32>,
    /// Status line on a terminal.
    pub status: bool,
    /// In a run across hosts: this launcher's host (index in the scenario's hosts); it starts
    /// only that host's processes and meets the other hosts' launchers over Zenoh.
    pub host: Option<usize>,
    /// Across hosts: how long to wait for the other hosts to come (default
    /// [`super::rendezvous::MEET_TIMEOUT`]).
    pub meet_timeout: Option<Duration>,
    /// The `coop` executable the agent, emulator and recorder processes run (`coop agent`,
    /// `coop netem`, `coop recorder`). None: this process's own executable, which is `coop`
    /// itself; a lab's own binary that launches a run names the installed `coop` here.
    pub child_exe: Option<PathBuf>,
}

/// One event of the run, for the report.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ProcessEvent {
    /// Seconds since the start of the run.
    pub t_s: f64,
    pub process: String,
    pub what: String,
}

/// The launcher's part of the run summary.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RunReport {
    pub run_id: String,
    pub mode: String,
    /// The host whose launcher wrote this report (a run across hosts; `coop join` merges the
    /// hosts' reports and leaves this empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host: Option<String>,
    /// The hosts whose reports `coop join` merged into this one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joined_hosts: Vec<String>,
    pub agents: Vec<super::record::AgentRunReport>,
    /// Agent publish → emulator read (ns), one event-driven iceoryx2 hop (real time).
    pub agent_to_netem_ns: Option<coop_rt::LatencySummary>,
    pub events: Vec<ProcessEvent>,
    /// Why the run failed, if it did.
    pub failure: Option<String>,
}

/// `--summary` JSON: the simulator's summary plus the run report.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RunSummary {
    #[serde(flatten)]
    pub summary: coop_engine::summary::Summary,
    pub run: RunReport,
}

struct Proc {
    name: String,
    args: Vec<String>,
    child: Option<Child>,
    /// An agent another host runs: never started here.
    elsewhere: bool,
    /// Whether its death ends the run (the recorder) or only silences it.
    essential: bool,
    /// What to do when it dies (real time; a non-essential process only).
    restart: Restart,
}

struct Launcher {
    exe: PathBuf,
    procs: Vec<Proc>,
    ticks: Sender<Tick>,
    acks: Receiver<Ack>,
    waiter: Waiter,
    ringers: Vec<Ringer>,
    start: Instant,
    events: Vec<ProcessEvent>,
    failure: Option<String>,
    /// The first child that died (its name, pid and status): the failure a run stops with.
    death: Option<(String, u32, ExitStatus)>,
    node: TransportNode,
}

impl Launcher {
    fn spawn(&mut self, i: usize) -> Result<(), LaunchError> {
        let p = &mut self.procs[i];
        let child = Command::new(&self.exe)
            .args(&p.args)
            .stdin(Stdio::null())
            .spawn()
            .map_err(|source| LaunchError::Spawn {
                process: p.name.clone(),
                source,
            })?;
        p.child = Some(child);
        Ok(())
    }

    fn event(&mut self, process: &str, what: String) {
        let t_s = self.start.elapsed().as_secs_f64();
        eprintln!("coop: {process}: {what} (t = {t_s:.3} s)");
        self.events.push(ProcessEvent {
            t_s,
            process: process.to_string(),
            what,
        });
    }

    /// Checks every child; reports deaths, restarts by policy. Returns whether an essential
    /// process died (the run cannot go on).
    fn supervise(&mut self) -> Result<bool, LaunchError> {
        let mut fatal = false;
        for i in 0..self.procs.len() {
            let Some(child) = self.procs[i].child.as_mut() else {
                continue;
            };
            let exited = match child.try_wait() {
                Ok(exited) => exited,
                Err(source) => {
                    return Err(LaunchError::Watch {
                        process: self.procs[i].name.clone(),
                        source,
                    })
                }
            };
            if let Some(status) = exited {
                let pid = child.id();
                self.procs[i].child = None;
                let name = self.procs[i].name.clone();
                let what = format!("pid {pid} {}", describe(status));
                let essential = self.procs[i].essential;
                self.event(&name, what.clone());
                self.node.cleanup_dead_nodes();
                if self.death.is_none() {
                    self.death = Some((name.clone(), pid, status));
                }
                if essential {
                    self.failure.get_or_insert(format!("{name} {what}"));
                    fatal = true;
                } else if self.procs[i].restart == Restart::OnFailure {
                    self.spawn(i)?;
                    self.event(&name, "restarted".to_string());
                } else {
                    self.failure.get_or_insert(format!("{name} {what}"));
                }
            }
        }
        Ok(fatal)
    }

    /// The first child's death as the run's error, if one died.
    fn died(&self) -> Option<LaunchError> {
        self.death
            .clone()
            .map(|(process, pid, status)| LaunchError::ChildExited {
                process,
                pid,
                status,
            })
    }

    fn send(&mut self, phase: Phase, k: u64) -> Result<(), TransportError> {
        self.ticks.send(Tick {
            k,
            phase: phase as u32,
            _pad: 0,
        })?;
        for r in &self.ringers {
            r.ring()?;
        }
        Ok(())
    }

    /// Waits until every process in `who` acked `phase` (for step `k`), within `timeout`.
    fn wait_acks(
        &mut self,
        phase: Phase,
        k: u64,
        who: &[u32],
        timeout: Duration,
    ) -> Result<(), DeployError> {
        let mut missing: BTreeSet<u32> = who.iter().copied().collect();
        let since = Instant::now();
        while !missing.is_empty() {
            while let Some(a) = self.acks.try_receive()? {
                if a.phase == phase as u32 && a.k == k {
                    missing.remove(&a.who);
                }
            }
            if missing.is_empty() {
                break;
            }
            if let Some(sig) = signals::stop_requested() {
                return Err(LaunchError::Stopped {
                    signal: signals::name(sig),
                }
                .into());
            }
            if since.elapsed() > timeout {
                let names: Vec<_> = missing
                    .iter()
                    .map(|w| self.procs[*w as usize].name.clone())
                    .collect();
                return Err(LaunchError::NoAnswer {
                    processes: names,
                    phase,
                    k,
                    ms: timeout.as_millis(),
                }
                .into());
            }
            // A stop signal interrupts the wait: the loop then sees the request.
            let _ = self.waiter.wait(Duration::from_millis(20));
            if self.supervise()? || (self.failure.is_some() && phase != Phase::Done) {
                if phase == Phase::Done {
                    continue;
                }
                if let Some(death) = self.died() {
                    return Err(death.into());
                }
            }
        }
        Ok(())
    }

    /// Closes the run, in the order that keeps robots and results safe: Stop first (every agent
    /// leaves its loop and brings its robot to a safe stop, the emulator writes its counters,
    /// the recorder finishes its file and its report, acking Finish), then the agents and the
    /// emulator are waited for, then the recorder's Finish ack, then everyone exits. A process
    /// that does not exit within a bounded wait is killed. Returns whether the recorder
    /// finished.
    fn shutdown(&mut self, recorder: u32) -> Option<()> {
        let _ = self.send(Phase::Stop, 0);
        let others: Vec<usize> = (0..self.procs.len())
            .filter(|i| *i != recorder as usize)
            .collect();
        self.reap(&others, Duration::from_secs(5));
        let mut ok = None;
        if self.procs[recorder as usize].child.is_some() {
            let since = Instant::now();
            while ok.is_none() && since.elapsed() < Duration::from_secs(10) {
                while let Ok(Some(a)) = self.acks.try_receive() {
                    if a.phase == Phase::Finish as u32 {
                        ok = Some(());
                    }
                }
                if ok.is_none() {
                    let _ = self.waiter.wait(Duration::from_millis(20));
                    if let Some(c) = self.procs[recorder as usize].child.as_mut() {
                        if let Ok(Some(_)) = c.try_wait() {
                            // It may have acked just before it exited.
                            while let Ok(Some(a)) = self.acks.try_receive() {
                                if a.phase == Phase::Finish as u32 {
                                    ok = Some(());
                                }
                            }
                            break;
                        }
                    }
                }
            }
        }
        let _ = self.send(Phase::Stop, 0);
        self.reap(&[recorder as usize], Duration::from_secs(5));
        ok
    }

    /// Waits up to `limit` for the processes `which` to exit, then kills those left.
    fn reap(&mut self, which: &[usize], limit: Duration) {
        let since = Instant::now();
        for &i in which {
            let p = &mut self.procs[i];
            if let Some(c) = p.child.as_mut() {
                loop {
                    match c.try_wait() {
                        Ok(Some(_)) | Err(_) => break,
                        Ok(None) if since.elapsed() > limit => {
                            eprintln!("coop: {} did not stop; killing it", p.name);
                            let _ = c.kill();
                            let _ = c.wait();
                            break;
                        }
                        Ok(None) => std::thread::sleep(Duration::from_millis(5)),
                    }
                }
                p.child = None;
            }
        }
    }
}

/// Runs the scenario as processes; returns the summary (also on failure, when the recorder
/// wrote one) and the failure.
pub fn run(
    scenario: &Scenario,
    opts: &LaunchOptions,
) -> Result<(Option<RunSummary>, Option<String>), DeployError> {
    signals::install_launcher();
    let sha = sha256_hex(opts.scenario_text.as_bytes());
    // Across hosts the launchers first meet (and agree on the run id) over Zenoh.
    let mut across = match opts.host {
        Some(h) => {
            eprintln!(
                "coop: host {}: meeting the other hosts ({})",
                scenario.hosts[h].name,
                scenario
                    .hosts
                    .iter()
                    .filter(|x| x.name != scenario.hosts[h].name)
                    .map(|x| x.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            Some(super::rendezvous::meet(
                scenario,
                h,
                &sha,
                opts.meet_timeout.unwrap_or(super::rendezvous::MEET_TIMEOUT),
            )?)
        }
        None => None,
    };
    let run = across.as_ref().map_or_else(RunId::fresh, |a| a.run.clone());
    let here = |i: usize| opts.host.is_none_or(|h| scenario.agents[i].host == h);
    let n = scenario.agents.len();
    // Across hosts each host's shared memory is its own (as in every child's `Control`).
    let local_run = match opts.host {
        Some(h) => run.on_host(h).map_err(|source| LaunchError::RunOnHost {
            run: run.to_string(),
            host: h,
            source,
        })?,
        None => run.clone(),
    };
    let services = Services::new(&local_run, n);
    // Names that fit every process and service name, edges per agent, agents per run: the
    // scenario crate's rules (coop_scenario::runnable), checked at load.
    scenario.check_runnable()?;
    let node = TransportNode::named(LAUNCHER).create()?;
    if node.stale_cleaned() > 0 {
        eprintln!(
            "coop: removed shared memory of {} dead processes of an earlier run",
            node.stale_cleaned()
        );
    }
    let ticks = services.tick_sender(&node)?;
    let acks = services.ack_receiver(&node)?;
    let waiter = services.waiter(&node, LAUNCHER)?;
    let mut ringers = Vec::new();
    for a in &scenario.agents {
        ringers.push(services.ringer(&node, &agent_process(&a.name))?);
    }
    ringers.push(services.ringer(&node, NETEM)?);
    ringers.push(services.ringer(&node, RECORDER)?);

    // The run's private folder (mode 0700, a random name: no other user can read, replace or
    // pre-create what the processes exchange here), removed when the run ends.
    let private = crate::private_folder::private_folder(&format!("coop-{run}-"))
        .map_err(LaunchError::PrivateFolder)?;
    let tmp = private.path().to_path_buf();
    let report_path = tmp.join("recorder.json");
    let netem_stats = tmp.join("netem.json");
    let copy = tmp.join("scenario.toml");
    std::fs::write(&copy, opts.scenario_text.as_bytes())
        .map_err(|e| DeployError::file("writing", &copy, e))?;
    let scen = opts.scenario_path.display().to_string();
    let mut common = vec![
        "--scenario".to_string(),
        scen,
        "--scenario-copy".to_string(),
        copy.display().to_string(),
        "--scenario-sha256".to_string(),
        sha.clone(),
        "--run-id".to_string(),
        run.to_string(),
    ];
    if let Some(h) = opts.host {
        common.push("--host".into());
        common.push(scenario.hosts[h].name.clone());
    }
    if opts.mode == Mode::LockStep {
        common.push("--lockstep".into());
    }
    if let Some(d) = opts.duration_s {
        common.push("--duration".into());
        common.push(format!("{d}"));
    }
    if let Some(m) = &opts.method {
        common.push("--method".into());
        common.push(m.clone());
    }
    let cpus = cpu_count();
    let mut procs = Vec::new();
    for (i, a) in scenario.agents.iter().enumerate() {
        let mut args = vec!["agent".to_string(), "--index".into(), i.to_string()];
        args.extend(common.clone());
        if let Some(c0) = opts.cpu0 {
            args.push("--cpu".into());
            args.push(agent_cpu(c0, i, cpus).to_string());
        }
        if let Some(p) = opts.fifo {
            args.push("--fifo".into());
            args.push(p.to_string());
        }
        procs.push(Proc {
            name: format!("agent {}", a.name),
            args,
            child: None,
            elsewhere: !here(i),
            essential: false,
            restart: opts.restart.unwrap_or(if a.restart_on_failure {
                Restart::OnFailure
            } else {
                Restart::Never
            }),
        });
    }
    let netem_links = tmp.join("links.json");
    let mut args = vec!["netem".to_string(), "--stats".into()];
    args.push(netem_stats.display().to_string());
    args.push("--links".into());
    args.push(netem_links.display().to_string());
    args.extend(common.clone());
    procs.push(Proc {
        name: "netem".into(),
        args,
        child: None,
        elsewhere: false,
        essential: opts.mode == Mode::LockStep,
        restart: opts.restart.unwrap_or(Restart::Never),
    });
    let mut args = vec!["record".to_string(), "--report".into()];
    args.push(report_path.display().to_string());
    if let Some(r) = &opts.record {
        args.push("--mcap".into());
        args.push(r.display().to_string());
    }
    if let Some(addr) = &opts.live {
        args.push("--live".into());
        args.push(addr.to_string());
    }
    args.extend(common.clone());
    procs.push(Proc {
        name: "recorder".into(),
        args,
        child: None,
        elsewhere: false,
        essential: true,
        restart: Restart::Never,
    });
    let mut l = Launcher {
        exe: match &opts.child_exe {
            Some(exe) => exe.clone(),
            None => std::env::current_exe().map_err(LaunchError::CurrentExe)?,
        },
        procs,
        ticks,
        acks,
        waiter,
        ringers,
        start: Instant::now(),
        events: Vec::new(),
        failure: None,
        death: None,
        node,
    };
    if opts.mode == Mode::LockStep {
        // Virtual time has no room for a restarted process: any death ends the run.
        for p in l.procs.iter_mut() {
            p.essential = true;
        }
    }
    for i in 0..l.procs.len() {
        if !l.procs[i].elsewhere {
            l.spawn(i)?;
        }
    }
    let everyone: Vec<u32> = (0..l.procs.len() as u32)
        .filter(|i| !l.procs[*i as usize].elsewhere)
        .collect();
    let agents: Vec<u32> = (0..n as u32).filter(|i| here(*i as usize)).collect();
    let (netem, recorder) = (n as u32, n as u32 + 1);
    let steps = {
        let d = opts.duration_s.unwrap_or(scenario.duration_s);
        (d / scenario.period_s).round() as u64
    };
    let body = (|| -> Result<(), DeployError> {
        l.wait_acks(Phase::Ready, 0, &everyone, Duration::from_secs(20))?;
        l.start = Instant::now();
        let started = format!(
            "run {run} started with {} processes: {steps} control steps of {} s",
            l.procs.len(),
            scenario.period_s
        );
        l.event("launcher", started);
        match opts.mode {
            Mode::LockStep => {
                let t = Duration::from_secs(5);
                // One phase on this host: tick its processes, wait for their acks.
                let local = |l: &mut Launcher, phase: Phase, k: u64| -> Result<(), DeployError> {
                    let who: &[u32] = match phase {
                        Phase::Netem => &[netem],
                        Phase::Agents => &agents,
                        _ => &[recorder],
                    };
                    l.send(phase, k)?;
                    l.wait_acks(phase, k, who, t)
                };
                let phases = [Phase::Netem, Phase::Agents, Phase::Record];
                match across.as_mut() {
                    None => {
                        for k in 0..=steps {
                            for phase in phases {
                                local(&mut l, phase, k)?;
                            }
                        }
                    }
                    // The leading host ticks every host: its own processes, then the other
                    // launchers, and waits for all before the next phase.
                    Some(h) if h.leader => {
                        for k in 0..=steps {
                            for phase in phases {
                                h.send_tick(phase, k)?;
                                local(&mut l, phase, k)?;
                                h.wait_acks(phase, k, t)?;
                            }
                        }
                    }
                    // The others relay each of its ticks to their processes and ack it.
                    Some(h) => loop {
                        let (phase, k) = h.next_tick(Duration::from_secs(30))?;
                        local(&mut l, phase, k)?;
                        h.ack(phase, k)?;
                        if phase == Phase::Record && k >= steps {
                            break;
                        }
                    },
                }
            }
            Mode::RealTime => {
                let start = match across.as_mut() {
                    Some(h) => h.start_together(
                        opts.meet_timeout.unwrap_or(super::rendezvous::MEET_TIMEOUT),
                    )?,
                    None => MonotonicClock::read() + 100_000_000,
                };
                l.send(Phase::Start, start)?;
                l.event(
                    "launcher",
                    format!("loops start at {start} ns (CLOCK_MONOTONIC)"),
                );
                let run_s = steps as f64 * scenario.period_s;
                let limit = Duration::from_secs_f64(run_s + 10.0);
                let mut status =
                    super::status::Status::new(opts.status, scenario, &l.node, &services)?;
                let mut done: BTreeSet<u32> = BTreeSet::new();
                let since = Instant::now();
                loop {
                    while let Some(a) = l.acks.try_receive()? {
                        if a.phase == Phase::Done as u32 {
                            done.insert(a.who);
                        }
                        // A restarted process joins the running grid at the same start time.
                        if a.phase == Phase::Ready as u32 {
                            l.send(Phase::Start, start)?;
                        }
                    }
                    let alive: Vec<u32> = agents
                        .iter()
                        .copied()
                        .filter(|i| l.procs[*i as usize].child.is_some())
                        .collect();
                    if alive.iter().all(|i| done.contains(i)) {
                        break;
                    }
                    if let Some(sig) = signals::stop_requested() {
                        return Err(LaunchError::Stopped {
                            signal: signals::name(sig),
                        }
                        .into());
                    }
                    if since.elapsed() > limit {
                        return Err(LaunchError::NotFinished {
                            secs: limit.as_secs(),
                        }
                        .into());
                    }
                    let _ = l.waiter.wait(Duration::from_millis(10));
                    if l.supervise()? {
                        if let Some(death) = l.died() {
                            return Err(death.into());
                        }
                    }
                    if let Some(h) = across.as_mut() {
                        for what in h.presence() {
                            if what.contains("left the run") {
                                l.failure.get_or_insert(what.clone());
                            }
                            l.event("launcher", what);
                        }
                    }
                    status.update();
                }
                status.finish();
                // Packets to and from the other hosts are still on their way: wait for the
                // hosts still running before the emulator stops counting.
                if let Some(h) = across.as_mut() {
                    let late = h.finish_together(Duration::from_secs(5))?;
                    if !late.is_empty() {
                        l.event(
                            "launcher",
                            format!(
                                "host(s) {} did not finish within 5 s of this one",
                                late.join(", ")
                            ),
                        );
                    }
                }
            }
        }
        Ok(())
    })();
    if let Err(e) = &body {
        let msg = with_causes(e);
        if let Some(sig) = signals::stop_requested() {
            l.event(
                "launcher",
                format!(
                    "stopped by {}; robots to a safe stop, recording finished",
                    signals::name(sig)
                ),
            );
        }
        l.failure.get_or_insert(msg);
    }
    let finished = l.shutdown(recorder);
    let wall = l.start.elapsed().as_secs_f64();
    let summary = match finished {
        Some(()) => {
            let text = std::fs::read(&report_path)
                .map_err(|e| DeployError::file("reading", &report_path, e))?;
            let rep: RecorderReport =
                serde_json::from_slice(&text).map_err(|source| DeployError::Json {
                    what: format!("the recorder's report {}", report_path.display()),
                    source,
                })?;
            let hop = read_json(&netem_stats);
            let mut summary = rep.summary;
            summary.wall_time_s = wall;
            if let Some(e) = &rep.recording_error {
                let what = format!("recording failed: {e}");
                l.event("recorder", what.clone());
                l.failure.get_or_insert(what);
            }
            // The agents' events (stalls, silent ends) beside the processes', in time order.
            l.events.extend(rep.events.iter().cloned());
            l.events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
            // The per-link ledger: the emulator's link counters with the receiving agent's.
            if let Some(links) =
                read_json::<Vec<[Option<coop_network::LinkStats>; 2]>>(&netem_links)
            {
                summary.links = link_ledger(scenario, &links, &rep.agents);
            }
            Some(RunSummary {
                summary,
                run: RunReport {
                    run_id: run.to_string(),
                    mode: match opts.mode {
                        Mode::LockStep => "lock-step".into(),
                        Mode::RealTime => "real-time".into(),
                    },
                    host: opts.host.map(|h| scenario.hosts[h].name.clone()),
                    joined_hosts: Vec::new(),
                    agents: rep.agents,
                    agent_to_netem_ns: hop.filter(|h: &coop_rt::LatencySummary| h.count > 0),
                    events: l.events.clone(),
                    failure: l.failure.clone(),
                },
            })
        }
        None => None,
    };
    drop(private);
    Ok((summary, l.failure.clone()))
}

/// Each directed link's ledger, as `coop sim` makes it: the emulator's link counters
/// (`links[e][d]`, d = 0 is a -> b) with its sender's and receiver's ends (the last samples the
/// recorder saw). Across hosts a host's emulator has the links into its own agents only (`None`
/// for the others): `coop join` puts the hosts' ledgers together.
fn link_ledger(
    scenario: &coop_scenario::Scenario,
    links: &[[Option<coop_network::LinkStats>; 2]],
    agents: &[super::record::AgentRunReport],
) -> Vec<coop_engine::summary::LinkSummary> {
    let stats = |e: usize, d: usize| links.get(e).and_then(|pair| pair[d]);
    // The links this host's emulator emulated, by (from, to).
    let here: Vec<(&str, &str)> = scenario
        .edges
        .iter()
        .enumerate()
        .flat_map(|(e, spec)| {
            let names = [&scenario.agents[spec.a].name, &scenario.agents[spec.b].name];
            (0..2)
                .filter(move |d| stats(e, *d).is_some())
                .map(move |d| (names[d].as_str(), names[1 - d].as_str()))
        })
        .collect();
    let mut all = coop_engine::summary::link_ledger(
        scenario,
        |e, d| stats(e, d).unwrap_or_default(),
        |agent, e| {
            let end = agents
                .get(agent)?
                .ends
                .iter()
                .find(|x| x.edge as usize == e)?;
            Some(end.counters())
        },
    );
    all.retain(|l| here.contains(&(l.from.as_str(), l.to.as_str())));
    all
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

/// SHA-256 of `bytes`, lower-case hex: how a child checks it runs the bytes the launcher
/// validated.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// CPUs agents may be pinned to (core_affinity's count, at least 1).
pub fn cpu_count() -> usize {
    core_affinity::get_core_ids().map_or(1, |c| c.len()).max(1)
}

/// The CPU `--pin FIRST` puts agent `index` on: FIRST + index, modulo the CPUs.
pub fn agent_cpu(first: usize, index: usize, cpus: usize) -> usize {
    (first + index) % cpus.max(1)
}
