//! `coop run SCENARIO.toml`: the scenario as processes over shared memory (see
//! [`coop_deploy`]); and the hidden child commands `coop agent`, `coop netem`, `coop record`.

use super::Failure;
use clap::builder::TypedValueParser as _;
use coop_deploy::control::{child_signals, Control, Mode};
use coop_deploy::launch::{self, LaunchOptions, Restart};
use coop_deploy::{agent, netem, record};
use coop_transport::RunId;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Scenario file (TOML, see scenarios/README.md).
    pub scenario: PathBuf,
    /// Virtual time, tick by tick on the launcher's clock: results identical to `coop sim`.
    #[arg(long)]
    pub lockstep: bool,
    /// Record every step of every agent and edge into an MCAP file.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Serve a live view (Foxglove WebSocket protocol) from the recorder process on ADDR: PORT
    /// or IP:PORT, default 127.0.0.1:8765 (this machine only; give an address to serve others).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = coop_live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// Override the scenario's duration (s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Run with this method instead of the file's (`ida-pbc` or `r-pbc`); every agent needs the
    /// method's gain table.
    #[arg(long)]
    pub method: Option<String>,
    /// Write the run summary (the simulator's, plus timing and process events) as JSON.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// What to do when an agent or the emulator dies (real time); overrides each agent's
    /// `restart` in the scenario (default there: never).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(Restart::NAMES).map(|s| s.parse::<Restart>().expect("a listed name")))]
    pub restart: Option<Restart>,
    /// Pin agent i to CPU (FIRST + i) modulo the CPU count (real time).
    #[arg(long, value_name = "FIRST")]
    pub pin: Option<usize>,
    /// SCHED_FIFO priority of the agents, with mlockall (real time; falls back with a warning).
    #[arg(long)]
    pub fifo: Option<i32>,
    /// Allow a run of up to this many control steps (default 10^7, MAX_STEPS).
    #[arg(long, value_name = "N")]
    pub max_steps: Option<u64>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// In a scenario with `[[hosts]]`: run only this host's part (its agents, emulator and
    /// recorder), meeting the other hosts' launchers over Zenoh. Without it, every host's part
    /// runs on this machine.
    #[arg(long, value_name = "NAME")]
    pub host: Option<String>,
    /// Across hosts: seconds to wait for the other hosts to come before giving up (default 60).
    #[arg(long, value_name = "SECONDS", value_parser = parse_timeout)]
    pub meet_timeout: Option<std::time::Duration>,
}

fn parse_timeout(s: &str) -> Result<std::time::Duration, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 3600.0 => {
            Ok(std::time::Duration::from_secs_f64(v))
        }
        _ => Err(format!("{s:?}: seconds, more than 0 and at most 3600")),
    }
}

/// Arguments every child process gets from the launcher.
#[derive(clap::Args, Debug, Clone)]
pub struct ChildArgs {
    /// The scenario file the launcher validated (names it in messages; relative paths in it
    /// start at its folder).
    #[arg(long)]
    pub scenario: PathBuf,
    /// The launcher's private copy of the bytes it validated, read instead of `--scenario`, so
    /// that a file changed after the start cannot make a child run another scenario.
    #[arg(long, requires = "scenario_sha256")]
    pub scenario_copy: Option<PathBuf>,
    /// SHA-256 of those bytes (hex); a child refuses a copy that does not match.
    #[arg(long)]
    pub scenario_sha256: Option<String>,
    /// In a run across hosts: the host this process belongs to.
    #[arg(long)]
    pub host: Option<String>,
    #[arg(long)]
    pub run_id: String,
    #[arg(long)]
    pub lockstep: bool,
    #[arg(long)]
    pub duration: Option<f64>,
    #[arg(long)]
    pub method: Option<String>,
}

#[derive(clap::Args, Debug)]
pub struct AgentArgs {
    #[command(flatten)]
    pub common: ChildArgs,
    /// Index of the agent in the scenario.
    #[arg(long)]
    pub index: usize,
    #[arg(long)]
    pub cpu: Option<usize>,
    #[arg(long)]
    pub fifo: Option<i32>,
}

#[derive(clap::Args, Debug)]
pub struct NetemArgs {
    #[command(flatten)]
    pub common: ChildArgs,
    /// Where to write the agent → emulator hop latency (JSON) at the end.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Where to write every directed link's counters and energies (JSON) at the end.
    #[arg(long)]
    pub links: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct RecordArgs {
    #[command(flatten)]
    pub common: ChildArgs,
    #[arg(long)]
    pub mcap: Option<PathBuf>,
    /// Serve the live view at this address.
    #[arg(long)]
    pub live: Option<std::net::SocketAddr>,
    /// Where to write the summary for the launcher (JSON).
    #[arg(long)]
    pub report: PathBuf,
}

fn control(c: &ChildArgs) -> Result<Control, Failure> {
    child_signals();
    // The launcher checked the step count against the bound the user gave it.
    let sc = match (&c.scenario_copy, &c.scenario_sha256) {
        (Some(copy), Some(want)) => {
            let text = super::read_scenario_text(copy)?;
            let got = coop_deploy::launch::sha256_hex(text.as_bytes());
            if &got != want {
                return Err(Failure::BadInput(anyhow::anyhow!(
                    "{}: its SHA-256 is {got}, the launcher validated {want}; refusing to run another scenario",
                    copy.display()
                )));
            }
            super::scenario_from_text(
                &c.scenario,
                &text,
                c.method.as_deref(),
                c.duration,
                Some(u64::MAX),
            )?
        }
        _ => {
            super::load_scenario_with(&c.scenario, c.method.as_deref(), c.duration, Some(u64::MAX))?
        }
    };
    let run = RunId::new(&c.run_id).map_err(|e| Failure::BadInput(e.into()))?;
    let mode = if c.lockstep {
        Mode::LockStep
    } else {
        Mode::RealTime
    };
    let host = match &c.host {
        Some(name) => Some(sc.host_index(name).ok_or_else(|| {
            Failure::BadInput(anyhow::anyhow!(
                "--host {name}: the scenario declares no such host"
            ))
        })?),
        None => None,
    };
    Ok(Control::new(sc, &run, mode, c.duration, host))
}

pub fn agent(a: AgentArgs) -> Result<(), Failure> {
    let ctl = control(&a.common)?;
    agent::run(ctl, a.index, a.cpu, a.fifo).map_err(|e| Failure::Runtime(anyhow::Error::from(e)))
}

pub fn netem(a: NetemArgs) -> Result<(), Failure> {
    let ctl = control(&a.common)?;
    netem::run(ctl, a.stats, a.links).map_err(|e| Failure::Runtime(anyhow::Error::from(e)))
}

pub fn record(a: RecordArgs) -> Result<(), Failure> {
    let ctl = control(&a.common)?;
    record::run(ctl, a.mcap, a.report, a.live).map_err(|e| Failure::Runtime(anyhow::Error::from(e)))
}

pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let text = super::read_scenario_text(&args.scenario)?;
    let scenario = super::scenario_from_text(
        &args.scenario,
        &text,
        args.method.as_deref(),
        args.duration,
        args.max_steps,
    )?;
    // What only `coop run` needs (coop check reports it too), as bad input before any process.
    scenario.check_runnable()?;
    let live = match &args.live {
        Some(addr) => Some(coop_live::parse_addr(addr).map_err(|e| Failure::BadInput(e.into()))?),
        None => None,
    };
    if scenario.spans_hosts() && args.host.is_none() {
        if live.is_some() {
            // Every host's recorder would serve on the one address.
            return Err(Failure::BadInput(anyhow::anyhow!(
                "--live with a scenario of [[hosts]] run all here: give --host NAME (each host's recorder serves its own live view)"
            )));
        }
        let s = super::run_hosts::run_every_host_here(args, &scenario)?;
        if !args.quiet {
            print!("{}", s.summary.table());
            println!(
                "hosts: {} (all on this machine)",
                s.run.joined_hosts.join(", ")
            );
            if let Some(path) = &args.record {
                println!("recorded {}", path.display());
            }
        }
        return Ok(());
    }
    let opts = LaunchOptions {
        scenario_path: args.scenario.clone(),
        scenario_text: text,
        mode: if args.lockstep {
            Mode::LockStep
        } else {
            Mode::RealTime
        },
        duration_s: args.duration,
        method: args.method.clone(),
        record: args.record.clone(),
        live,
        restart: args.restart,
        cpu0: args.pin,
        fifo: args.fifo,
        status: !args.quiet,
        host: match &args.host {
            Some(name) => Some(scenario.host_index(name).ok_or_else(|| {
                Failure::BadInput(anyhow::anyhow!(
                    "--host {name}: the scenario declares {}",
                    if scenario.hosts.is_empty() {
                        "no hosts".to_string()
                    } else {
                        format!(
                            "hosts {}",
                            scenario
                                .hosts
                                .iter()
                                .map(|h| h.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    }
                ))
            })?),
            None => None,
        },
        meet_timeout: args.meet_timeout,
        child_exe: None,
    };
    let mut outputs =
        super::outputs::RunOutputs::check(args.summary.as_deref(), args.record.as_deref())
            .map_err(|e| Failure::Runtime(anyhow::anyhow!(e)))?;
    let (summary, failure) =
        launch::run(&scenario, &opts).map_err(|e| Failure::Runtime(anyhow::Error::from(e)))?;
    outputs.write_summary(summary.as_ref());
    let recorded = outputs.recorded().map(|p| p.to_path_buf());
    if !args.quiet {
        if let Some(s) = &summary {
            print!("{}", s.summary.table());
            for a in &s.run.agents {
                if let Some(w) = a.wake_latency_ns {
                    println!(
                        "agent {}: {} cycles, {} deadline misses, wake-up p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} us",
                        a.name, a.cycles, a.deadline_misses,
                        w[0] as f64 * 1e-3, w[2] as f64 * 1e-3, w[3] as f64 * 1e-3, w[5] as f64 * 1e-3
                    );
                }
            }
            if let Some(h) = &s.run.agent_to_netem_ns {
                println!(
                    "agent -> netem hop: p50 {:.1} p99 {:.1} max {:.1} us",
                    h.p50_ns as f64 * 1e-3,
                    h.p99_ns as f64 * 1e-3,
                    h.max_ns as f64 * 1e-3
                );
            }
        }
        if let Some(path) = &recorded {
            println!("recorded {}", path.display());
        }
    }
    if let Some(signal) = coop_deploy::signals::stop_requested() {
        return Err(Failure::Stopped {
            signal,
            message: format!(
                "run stopped by {}{}",
                coop_deploy::signals::name(signal),
                if summary.is_some() {
                    "; robots stopped, summary and recording written"
                } else {
                    "; the recorder did not finish: no summary"
                }
            ),
        });
    }
    match (failure, outputs.failures()) {
        (Some(f), Some(o)) => Err(Failure::Runtime(anyhow::anyhow!("run failed: {f}\n{o}"))),
        (Some(f), None) => Err(Failure::Runtime(anyhow::anyhow!("run failed: {f}"))),
        (None, Some(o)) => Err(Failure::Runtime(anyhow::anyhow!(o))),
        (None, None) => Ok(()),
    }
}
