//! `coop doctor [SCENARIO]`: is this machine fit for the run (the checks live in the
//! `coop-doctor` crate). This file turns the scenario and `coop run`'s `--pin` / `--fifo` into
//! the doctor's [`RunNeeds`], and gives it the loop to measure: the agents' own, from [`coop_rt`].

use super::Failure;
use coop_deploy::launch;
use coop_doctor::{
    AgentNeed, Elisa3Station, Host, LatencyFigures, LoopProbe, LoopSpec, Options, ProbeError,
    Probes, RobotNeed, RunNeeds,
};
use coop_rt::{CatchUp, LatencyStats, MonotonicClock, PeriodicClock, RtRequest};
use coop_scenario::{BackendSpec, Scenario};
use std::path::PathBuf;
use std::time::Duration;

#[derive(clap::Args, Debug)]
pub struct DoctorArgs {
    /// Scenario file to check the machine for (its agents, periods and robots); without it,
    /// one 1 kHz loop (on the last CPU at SCHED_FIFO 80 unless --pin / --fifo say otherwise).
    pub scenario: Option<PathBuf>,
    /// As `coop run --pin FIRST`: agent i on CPU FIRST + i (modulo the CPUs).
    #[arg(long, value_name = "FIRST")]
    pub pin: Option<usize>,
    /// As `coop run --fifo`: the agents' SCHED_FIFO priority, with mlockall.
    #[arg(long)]
    pub fifo: Option<i32>,
    /// Read /proc, /sys, /etc and /dev below this directory instead of /.
    #[arg(long, value_name = "DIR", default_value = "/")]
    pub root: PathBuf,
    /// Print the report as JSON (schema coop.doctor/1) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Length of the real-time loop (s); 0 skips it.
    #[arg(long, default_value_t = 10.0)]
    pub loop_seconds: f64,
    /// Length of each FCI session (s).
    #[arg(long, default_value_t = 2.0)]
    pub fci_seconds: f64,
    /// Run a zero-torque motion during the FCI session, as libfranka's communication test
    /// does (the joints must be unlocked; the arm floats under its gravity compensation).
    #[arg(long)]
    pub fci_motion: bool,
    /// Do not connect to the robots (no FCI session, no base-station exchange).
    #[arg(long)]
    pub no_connect: bool,
}

/// `/dev/shm` a run takes, measured with `du -b /dev/shm` during `coop run` (iceoryx2 0.10,
/// apparent sizes, which the segments fill as their sample pools cycle): 22.8 MB for 2 agents
/// and 1 edge, 230.7 MB for 20 and 20, 294.3 MB for 25 and 40, i.e. 11.1 MB per agent (its
/// 4096-deep output to the recorder), 0.4 MB per edge and 0.15 MB for the run. Rounded up.
const SHM_PER_AGENT: u64 = 12 << 20;
const SHM_PER_EDGE: u64 = 1 << 20;
const SHM_PER_RUN: u64 = 1 << 20;

/// What the run of `scenario` with `--pin` / `--fifo` asks of the machine.
pub fn needs(
    scenario: &Scenario,
    path: Option<&std::path::Path>,
    pin: Option<usize>,
    fifo: Option<i32>,
) -> RunNeeds {
    let cpus = launch::cpu_count();
    let agents = scenario
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| AgentNeed {
            name: a.name.clone(),
            period_s: scenario.period_s * a.every as f64,
            cpu: pin.map(|first| launch::agent_cpu(first, i, cpus)),
            fifo,
            robot: match &a.backend {
                BackendSpec::Sim => RobotNeed::Sim,
                BackendSpec::PandaFci { robot, protocol } => RobotNeed::PandaFci {
                    robot: *robot,
                    protocol: protocol.number(),
                },
                BackendSpec::Elisa3 {
                    station, address, ..
                } => RobotNeed::Elisa3 {
                    station: station
                        .as_ref()
                        .map_or(Elisa3Station::Usb, |p| Elisa3Station::Socket(p.clone())),
                    address: *address,
                },
            },
        })
        .collect();
    RunNeeds {
        scenario: Some(scenario.name.clone()),
        scenario_path: path.map(|p| p.display().to_string()),
        agents,
        shm_bytes: SHM_PER_RUN
            + SHM_PER_AGENT * scenario.agents.len() as u64
            + SHM_PER_EDGE * scenario.edges.len() as u64,
    }
}

/// The agents' loop: a thread set up by [`rt::apply`] as an agent's, paced by
/// [`PeriodicClock`] on `CLOCK_MONOTONIC`, wake-ups recorded in [`LatencyStats`].
pub struct AgentLoop;

impl LoopProbe for AgentLoop {
    fn measure(&self, spec: &LoopSpec, duration: Duration) -> Result<LatencyFigures, ProbeError> {
        let spec = *spec;
        let period_ns = spec.period.as_nanos() as u64;
        if period_ns == 0 {
            return Err(ProbeError("period 0".into()));
        }
        let cycles = (duration.as_nanos() as u64 / period_ns).max(1);
        std::thread::Builder::new()
            .name("coop-doctor-loop".into())
            .spawn(move || {
                let stats = LatencyStats::new(period_ns);
                let session = coop_rt::apply(&RtRequest {
                    cpu: spec.cpu,
                    fifo_priority: spec.fifo,
                    lock_memory: spec.fifo.is_some(),
                    ..RtRequest::default()
                });
                let mut pacer = PeriodicClock::new(MonotonicClock, spec.period, CatchUp::Skip);
                let mut ran = 0;
                while ran < cycles {
                    let tick = pacer.wait();
                    stats.record(tick.latency_ns);
                    ran += 1 + tick.skipped_after;
                }
                let s = stats.snapshot().summary();
                let r = session.report;
                LatencyFigures {
                    cycles: s.count,
                    p50_ns: s.p50_ns,
                    p99_ns: s.p99_ns,
                    p99_9_ns: s.p99_9_ns,
                    max_ns: s.max_ns,
                    over_period: s.over_period,
                    pinned: r.pinned_cpu.is_some(),
                    fifo: r.fifo_priority.is_some(),
                    locked: r.memory_locked,
                }
            })
            .map_err(|e| ProbeError(format!("cannot start the loop thread: {e}")))?
            .join()
            .map_err(|_| ProbeError("the loop thread panicked".into()))
    }
}

fn seconds(arg: &str, v: f64) -> Result<Duration, Failure> {
    if (0.0..=3600.0).contains(&v) {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(Failure::BadInput(anyhow::anyhow!(
            "{arg} {v}: must be between 0 and 3600 seconds"
        )))
    }
}

pub fn run(args: &DoctorArgs) -> Result<(), Failure> {
    if let Some(p) = args.fifo {
        if !(1..=99).contains(&p) {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "--fifo {p}: SCHED_FIFO priorities are 1 to 99"
            )));
        }
    }
    if !args.root.is_dir() {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--root {}: not a directory",
            args.root.display()
        )));
    }
    let needs = match &args.scenario {
        Some(path) => {
            let scenario = super::load_scenario(path, None, None)?;
            needs(&scenario, Some(path), args.pin, args.fifo)
        }
        // The machine alone: the loop a robot run would ask for, on the last CPU at FIFO 80
        // unless told otherwise, and room for the smallest cooperative run (2 agents, 1 edge).
        None => RunNeeds {
            shm_bytes: SHM_PER_RUN + 2 * SHM_PER_AGENT + SHM_PER_EDGE,
            ..RunNeeds::machine_only(
                Some(args.pin.unwrap_or(launch::cpu_count() - 1)),
                Some(args.fifo.unwrap_or(80)),
            )
        },
    };
    let opts = Options {
        loop_duration: seconds("--loop-seconds", args.loop_seconds)?,
        fci_duration: seconds("--fci-seconds", args.fci_seconds)?.max(Duration::from_millis(10)),
        fci_motion: args.fci_motion,
        connect: !args.no_connect,
    };
    let report = coop_doctor::examine(
        &Host::at(&args.root),
        &needs,
        &opts,
        &Probes::system(&AgentLoop),
    );
    if args.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.table());
    }
    if report.summary.ok {
        Ok(())
    } else {
        Err(Failure::Runtime(anyhow::anyhow!(
            "doctor: {} check(s) failed",
            report.summary.fail
        )))
    }
}
