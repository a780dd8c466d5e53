//! `coop bench loop SCENARIO.toml`: where the time of a real `coop run` goes, per agent.
//!
//! Runs the scenario through the real launcher in real time (the same processes as `coop run`:
//! one per agent, the emulator, the recorder), with [`TIMING_DIR_ENV`] set so that every agent
//! and the emulator write their per-stage histograms after their loops (see
//! [`coop_deploy::timing`]). Per agent: the step's stages (wake-up, state read, receive,
//! control compute, publish, command, output, plant step, whole step) and the trip of the
//! packets it read (agent → emulator, emulator hold, release error, emulator → read, publish →
//! read), each with count, min, p50, p90, p99, p99.9, p99.99, max; plus how many packets were
//! read at the step the emulator meant, earlier, later.

use std::path::PathBuf;

use coop_deploy::control::Mode;
use coop_deploy::launch::{self, LaunchOptions, Restart};
use coop_deploy::timing::{self, AgentTimingReport, NetemTimingReport, NETEM_FILE, TIMING_DIR_ENV};
use coop_rt::MachineFacts;
use coop_transport::RunId;

use super::error::BenchError;
use super::{output, table};

/// Arguments of `coop bench loop`.
#[derive(Debug, Clone, clap::Args)]
pub struct LoopArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Seconds to run (overrides the scenario's duration).
    #[arg(long, default_value_t = 5.0)]
    pub duration: f64,
    /// Pin agent i to CPU (FIRST + i) modulo the CPU count.
    #[arg(long, value_name = "FIRST")]
    pub pin: Option<usize>,
    /// SCHED_FIFO priority of the agents, with mlockall.
    #[arg(long)]
    pub fifo: Option<i32>,
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The report of `coop bench loop --json` (schema "coop.bench.loop/1").
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LoopReport {
    pub schema: String,
    pub scenario: String,
    pub duration_s: f64,
    pub period_ns: u64,
    pub machine: MachineFacts,
    pub agents: Vec<AgentTimingReport>,
    pub netem: Option<NetemTimingReport>,
    /// Why the run failed, if it did (the timings of what ran are still reported).
    pub run_failure: Option<String>,
}

/// Schema tag of [`LoopReport`].
pub const LOOP_SCHEMA: &str = "coop.bench.loop/1";

fn read<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T, BenchError> {
    let err = |reason: String| BenchError::Run {
        what: format!("timing report {}", path.display()),
        reason,
    };
    let text = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    serde_json::from_slice(&text).map_err(|e| err(e.to_string()))
}

/// Runs `coop bench loop`.
pub fn run(args: &LoopArgs) -> Result<LoopReport, BenchError> {
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(BenchError::Argument {
            arg: "--duration",
            reason: format!("{} s: must be a positive number", args.duration),
        });
    }
    let bad = |reason: String| BenchError::Argument {
        arg: "SCENARIO",
        reason,
    };
    let text = std::fs::read_to_string(&args.scenario)
        .map_err(|e| bad(format!("{}: {e}", args.scenario.display())))?;
    let stem = args
        .scenario
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scenario");
    let scenario = coop_scenario::parse(&args.scenario.display().to_string(), &text, stem)
        .map_err(|e| bad(e.to_string()))?;
    let machine = MachineFacts::read();
    let dir = std::env::temp_dir().join(format!("coop-bench-loop-{}", RunId::fresh()));
    std::fs::create_dir_all(&dir).map_err(|e| BenchError::Output {
        path: dir.display().to_string(),
        reason: e.to_string(),
    })?;
    // The launcher's children inherit the environment: they write their reports into `dir`.
    // Set before any thread of ours starts.
    std::env::set_var(TIMING_DIR_ENV, &dir);
    let opts = LaunchOptions {
        scenario_path: args.scenario.clone(),
        scenario_text: text,
        mode: Mode::RealTime,
        duration_s: Some(args.duration),
        record: None,
        live: None,
        restart: Some(Restart::Never),
        method: None,
        cpu0: args.pin,
        fifo: args.fifo,
        status: false,
        host: None,
        meet_timeout: None,
        child_exe: None,
    };
    let launched = launch::run(&scenario, &opts);
    std::env::remove_var(TIMING_DIR_ENV);
    let collected = launched
        .map_err(|source| BenchError::Deploy {
            what: format!("coop run {}", args.scenario.display()),
            source: Box::new(source),
        })
        .and_then(|(_, failure)| {
            let mut agents = Vec::new();
            for a in &scenario.agents {
                agents.push(read::<AgentTimingReport>(
                    &dir.join(timing::agent_file(&a.name)),
                )?);
            }
            let netem = read::<NetemTimingReport>(&dir.join(NETEM_FILE)).ok();
            Ok((agents, netem, failure))
        });
    let _ = std::fs::remove_dir_all(&dir);
    let (agents, netem, run_failure) = collected?;
    let report = LoopReport {
        schema: LOOP_SCHEMA.into(),
        scenario: args.scenario.display().to_string(),
        duration_s: args.duration,
        period_ns: (scenario.period_s * 1e9).round() as u64,
        machine,
        agents,
        netem,
        run_failure,
    };
    print_report(&report);
    if let Some(path) = &args.json {
        output::write_json(path, &report)?;
    }
    Ok(report)
}

fn print_report(r: &LoopReport) {
    println!(
        "coop bench loop: {} in real time for {} s, period {:.1} us",
        r.scenario,
        r.duration_s,
        r.period_ns as f64 / 1000.0
    );
    for a in &r.agents {
        println!(
            "\nagent {}: {} cycles, {} deadline misses, {} grid points skipped; packets read at the meant step {}, earlier {}, later {}",
            a.name, a.cycles, a.deadline_misses, a.skipped, a.reads_on_time, a.reads_early, a.reads_late
        );
        table::print_rows_table(&a.stages.rows());
        println!();
        table::print_rows_table(&a.packets.rows());
    }
    if let Some(n) = &r.netem {
        println!(
            "\nemulator (release lead {:.1} us before a reading step)",
            n.lead_ns as f64 / 1000.0
        );
        table::print_rows_table(&[
            ("agent -> emulator", &n.agent_to_netem),
            ("hold", &n.hold),
            ("release error", &n.release_error),
        ]);
    }
    if let Some(f) = &r.run_failure {
        println!("\nthe run failed: {f}");
    }
}
