//! `coop sim SCENARIO.toml`: run a scenario in the deterministic single-process simulator.
//!
//! Outputs: every output file (`--summary`, `--record`, each figure of `--plot`) is first
//! created as a partial file beside its target, before the run: a location that cannot be
//! written fails at once and nothing runs. After the run the summary is written first, then the
//! recording is finished, then the figures are drawn; each is renamed into place only when
//! whole, so an existing file of the same name is kept whole or replaced whole. A failed output
//! does not stop the others; the command then names every file not written and why, and exits 1.

use super::Failure;
use anyhow::Context;
use coop_engine::observe::{
    AgentSample, EdgeSample, LinkSample, ObserverError, RunMeta, RunObserver,
};
use coop_engine::{self, SimOptions};
use coop_live::{Layout, LiveServer, RecordingWithScene, SceneRecorder};
use coop_output::AtomicFile;
use coop_plot::PlotRecorder;
use coop_record::McapRecorder;
use std::path::PathBuf;

/// How fast `coop sim` runs.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Pace {
    /// As fast as it computes.
    #[default]
    Free,
    /// Each step's sample time held back to the wall clock: the speed of the robots.
    Realtime,
}

#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// Scenario file (TOML, see scenarios/README.md).
    pub scenario: PathBuf,
    /// Write the run summary as JSON.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Record every control step of every agent and edge into an MCAP file (Foxglove opens it).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Write PNG figures like the paper's Figures 4 and 5 into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Override the scenario's duration (s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Run with this method instead of the file's (`ida-pbc` or `r-pbc`); every agent needs the
    /// method's gain table.
    #[arg(long)]
    pub method: Option<String>,
    /// Allow a run of up to this many control steps (default 10^7, MAX_STEPS).
    #[arg(long, value_name = "N")]
    pub max_steps: Option<u64>,
    /// Serve a live view (Foxglove WebSocket protocol) while the run runs, on ADDR: PORT or
    /// IP:PORT, default 127.0.0.1:8765 (this machine only; give an address to serve others).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = coop_live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// `free` (default) or `realtime`: hold each step back to the wall clock, to watch it live.
    #[arg(long, value_enum, default_value_t = Pace::Free)]
    pub pace: Pace,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Threads stepping the agents (default: every core); runs of fewer than 256 agents use one.
    /// The results are the same to the bit for any number.
    #[arg(long, value_name = "N")]
    pub threads: Option<std::num::NonZeroUsize>,
}

pub fn run(args: &SimArgs) -> Result<(), Failure> {
    let scenario = super::load_scenario_with(
        &args.scenario,
        args.method.as_deref(),
        args.duration,
        args.max_steps,
    )?;
    let duration = args.duration.unwrap_or(scenario.duration_s);
    // Every output file exists (as a partial file) before the run, or nothing runs.
    let mut unwritable: Vec<String> = Vec::new();
    let summary_out = args.summary.as_ref().and_then(|path| {
        AtomicFile::create(path)
            .map_err(|e| unwritable.push(e.to_string()))
            .ok()
    });
    let mut recorder = args.record.as_ref().and_then(|path| {
        McapRecorder::create(path)
            .map(|mut r| {
                // A failed recording of a repeatable run is removed, not left filling a disk.
                r.keep_partial_on_failure(false);
                // The well-known scene messages beside the JSON ones (Foxglove's 3D panel).
                RecordingWithScene {
                    recorder: r,
                    scene: SceneRecorder::new(Layout::of(&scenario)),
                }
            })
            .map_err(|e| unwritable.push(e.to_string()))
            .ok()
    });
    let mut plotter = args.plot.as_ref().and_then(|dir| {
        let mut p = PlotRecorder::new(dir, duration);
        p.prepare()
            .map(|()| p)
            .map_err(|e| unwritable.push(e.to_string()))
            .ok()
    });
    if !unwritable.is_empty() {
        return Err(Failure::Runtime(anyhow::anyhow!(
            "nothing was run, {} output(s) cannot be written:\n  {}",
            unwritable.len(),
            unwritable.join("\n  ")
        )));
    }
    // The live view, before the run: an address that cannot be served fails at once.
    let live = match &args.live {
        Some(addr) => {
            let addr = coop_live::parse_addr(addr).map_err(|e| Failure::BadInput(e.into()))?;
            let server = LiveServer::start(
                addr,
                Layout::of(&scenario),
                false,
                coop_live::LiveOptions::default(),
            )
            .map_err(|e| Failure::Runtime(e.into()))?;
            // Always printed (also with --quiet): a client needs the address, a port 0 above all.
            eprintln!(
                "coop sim: live view on {} (Foxglove: Open connection, Foxglove WebSocket)",
                server.url()
            );
            Some(server)
        }
        None => None,
    };
    let mut live_observer = live.as_ref().map(LiveServer::observer);
    let mut pace = (args.pace == Pace::Realtime).then(crate::pace::RealTimePace::default);
    let mut progress = (!args.quiet).then(|| crate::progress::ProgressObserver::new(duration));
    let mut observers: Vec<&mut dyn RunObserver> = Vec::new();
    if let Some(p) = progress.as_mut() {
        observers.push(p);
    }
    if let Some(p) = pace.as_mut() {
        observers.push(p);
    }
    if let Some(l) = live_observer.as_mut() {
        observers.push(l);
    }
    // The recorder and the plotter are finished here, after the summary, not by the engine.
    let mut deferred_recorder = recorder.as_mut().map(Deferred);
    let mut deferred_plotter = plotter.as_mut().map(Deferred);
    if let Some(r) = deferred_recorder.as_mut() {
        observers.push(r);
    }
    if let Some(p) = deferred_plotter.as_mut() {
        observers.push(p);
    }
    let options = SimOptions {
        duration_s: args.duration,
        threads: args.threads.map(std::num::NonZeroUsize::get),
    };
    if !args.quiet {
        // The run's size, up front (the loader bounded it).
        eprintln!(
            "coop sim: {} control steps of {} s, {} agents",
            scenario.steps(args.duration),
            scenario.period_s,
            scenario.agents.len()
        );
    }
    let result = coop_engine::run(&scenario, &options, &mut observers);
    drop(observers);
    // A fault that stopped the run is an event of the live view and of the recording.
    if let Err(coop_engine::SimError::Agent {
        agent,
        step,
        t_s,
        fault,
        ..
    }) = &result
    {
        let event = coop_live::Event {
            t_s: *t_s,
            level: coop_live::Level::Error,
            process: format!("agent {agent}"),
            what: format!("stopped the run at step {step}: {fault}"),
        };
        if let Some(r) = recorder.as_mut() {
            r.scene.event(&mut r.recorder, &event);
        }
        if let Some(l) = live_observer.as_mut() {
            l.event(event);
        }
    }
    if let Some(server) = live {
        let stats = server.finish();
        if !args.quiet && stats.frames_dropped + stats.events_dropped > 0 {
            eprintln!(
                "coop sim: the live view dropped {} of {} frames and {} events (its queue was full)",
                stats.frames_dropped,
                stats.frames_queued + stats.frames_dropped,
                stats.events_dropped
            );
        }
    }
    // A run an agent stopped still has a summary (of the steps run, saying where and why),
    // written like any other before the command fails.
    let (result, stopped) = match result {
        Err(coop_engine::SimError::Agent {
            agent,
            step,
            t_s,
            fault,
            summary: Some(summary),
        }) => (
            Ok(*summary),
            Some(anyhow::anyhow!(
                "agent {agent} stopped the run at step {step} (t = {t_s:.4} s): {fault}"
            )),
        ),
        other => (other, None),
    };

    let mut failed: Vec<String> = Vec::new();
    if let (Ok(summary), Some(out)) = (&result, summary_out) {
        let json = serde_json::to_string_pretty(summary).context("serialising the summary")?;
        let mut out = out;
        if let Err(e) = out
            .write_bytes(format!("{json}\n").as_bytes())
            .and_then(|()| out.commit())
        {
            failed.push(e.to_string());
        }
    }
    // A run that failed still leaves its recording and figures up to the failure.
    let recorded = recorder.as_mut().map(|r| match r.finish_file() {
        Ok(()) => true,
        Err(coop_record::RecordError::Output(e)) => {
            failed.push(e.to_string());
            false
        }
        Err(e) => {
            failed.push(format!("{e} ({} not written)", r.recorder.path().display()));
            false
        }
    });
    let plotted = plotter.as_mut().map(|p| match p.write_figures() {
        Ok(_) => true,
        Err(e) => {
            failed.push(e.to_string());
            false
        }
    });
    let summary = result.map_err(|e| {
        Failure::Runtime(anyhow::Error::new(e).context(format!("{}", args.scenario.display())))
    })?;
    if !args.quiet {
        print!("{}", summary.table());
        if let (Some(path), Some(true)) = (&args.record, recorded) {
            println!("recorded {}", path.display());
        }
        if let (Some(dir), Some(true)) = (&args.plot, plotted) {
            println!("figures in {}", dir.display());
        }
    }
    if !failed.is_empty() {
        let outputs = anyhow::anyhow!(
            "{} output(s) not written:\n  {}",
            failed.len(),
            failed.join("\n  ")
        );
        return Err(Failure::Runtime(match stopped {
            Some(e) => e.context(outputs.to_string()),
            None => outputs,
        }));
    }
    match stopped {
        None => Ok(()),
        Some(e) => Err(Failure::Runtime(e.context(format!(
            "{}{}",
            args.scenario.display(),
            args.summary
                .as_ref()
                .map_or(String::new(), |p| format!(" (summary in {})", p.display()))
        )))),
    }
}

/// Passes samples on to an observer but leaves its `finish` to the command, which finishes
/// outputs in its own order (summary first) and keeps going when one fails.
struct Deferred<'a, O: RunObserver>(&'a mut O);

impl<O: RunObserver> RunObserver for Deferred<'_, O> {
    fn start(&mut self, meta: &RunMeta) -> Result<(), ObserverError> {
        self.0.start(meta)
    }
    fn agent(&mut self, index: usize, sample: &AgentSample<'_>) {
        self.0.agent(index, sample);
    }
    fn edge(&mut self, index: usize, sample: &EdgeSample<'_>) {
        self.0.edge(index, sample);
    }
    fn wants_links(&self) -> bool {
        self.0.wants_links()
    }
    fn link(&mut self, index: usize, sample: &LinkSample<'_>) {
        self.0.link(index, sample);
    }
    fn finish(&mut self) -> Result<(), ObserverError> {
        Ok(())
    }
}
