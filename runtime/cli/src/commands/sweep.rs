//! `coop sweep SWEEP.toml`: a base scenario and the parameters to vary (a grid or seeded random
//! draws, see `coop_sweep::spec`), every run checked by the scenario loader and then run on every
//! core; writes one CSV row per run and the sweep file's plots. `--bench` also times the runs
//! against a single `coop sim` and a single-threaded pass, in the same invocation.

use super::Failure;
use anyhow::Context;
use coop_sweep::spec::{default_plot_file, PlotSpec};
use coop_sweep::{PreparedRun, RunOutcome, Status, SweepSpec};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Sweep file (TOML): `base`, `[[parameter]]`s, `draws`, `report`, `[[plot]]`s.
    pub sweep: PathBuf,
    /// Output folder for `runs.csv` and the figures (default: `sweep-<name>` here).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Another figure, `REPORT:PARAMETER` (e.g. `t_below_1cm_s:network.link.delay.delay_s`).
    #[arg(long = "plot", value_name = "REPORT:PARAMETER")]
    pub plots: Vec<String>,
    /// Also time the sweep: a single `coop sim` of each base and a single-threaded pass over the
    /// first runs, against the parallel sweep; prints runs per second per core.
    #[arg(long)]
    pub bench: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

fn bad(e: coop_sweep::SweepError) -> Failure {
    Failure::BadInput(anyhow::Error::new(e))
}

pub fn run(args: &SweepArgs) -> Result<(), Failure> {
    let mut spec = SweepSpec::load(&args.sweep).map_err(bad)?;
    for p in &args.plots {
        let Some((y, x)) = p.split_once(':') else {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "--plot {p}: expected REPORT:PARAMETER"
            )));
        };
        if !spec.parameters.iter().any(|q| q.path.as_str() == x) {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "--plot {p}: {x} is not a parameter of {}",
                args.sweep.display()
            )));
        }
        spec.plots.push(PlotSpec {
            x: x.to_string(),
            y: y.to_string(),
            file: default_plot_file(y, x),
            log_y: false,
        });
    }
    if args.threads == Some(0) {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--threads 0: needs at least one thread"
        )));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("sweep-{}", spec.name)));

    let load_avg_before = load_average();
    let prepared_at = Instant::now();
    let runs = coop_sweep::plan::prepare(&spec).map_err(bad)?;
    let prepare_s = prepared_at.elapsed().as_secs_f64();
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if !args.quiet {
        println!(
            "sweep {}: {} runs ({} per base x {} bases), checked in {:.2} s; {} threads",
            spec.name,
            runs.len(),
            runs.len() / spec.bases.len().max(1),
            spec.bases.len(),
            prepare_s,
            threads
        );
    }
    let baseline = if args.bench {
        Some(baseline(&spec, &runs, args.quiet)?)
    } else {
        None
    };

    let bar = (!args.quiet).then(|| {
        let bar = indicatif::ProgressBar::new(runs.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} runs  {elapsed} elapsed, {eta} left  {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    });
    let not_ok = AtomicUsize::new(0);
    let done = |_: &PreparedRun, o: &RunOutcome| {
        if matches!(o.status, Status::Diverged | Status::Failed) {
            let n = not_ok.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(b) = &bar {
                b.set_message(format!("{n} diverged or failed"));
            }
        }
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let started = Instant::now();
    let outcomes = coop_sweep::execute::run_all(&runs, Some(threads), &done)
        .map_err(|e| Failure::Runtime(anyhow::anyhow!("starting {threads} threads: {e}")))?;
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let table = coop_sweep::Table::build(&spec, &runs, &outcomes);

    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let csv = out.join("runs.csv");
    table
        .save_csv(&csv)
        .map_err(|e| Failure::Runtime(anyhow::Error::new(e)))?;
    let mut figures = Vec::with_capacity(spec.plots.len());
    for p in &spec.plots {
        let title = format!("{}: {} against {}", spec.name, p.y, p.x);
        figures.push(
            coop_sweep::plot::draw(&table, p, &title, &out)
                .map_err(|e| Failure::Runtime(anyhow::Error::new(e)))?,
        );
    }
    if !args.quiet {
        print!("{}", status_table(&spec, &runs, &outcomes));
        println!(
            "{} runs in {:.2} s wall on {} threads: {:.2} runs/s",
            runs.len(),
            wall_s,
            threads,
            runs.len() as f64 / wall_s
        );
        println!("table {}", csv.display());
        for f in &figures {
            println!("figure {}", f.display());
        }
    }
    if let Some(b) = baseline {
        print_bench(&b, runs.len(), wall_s, threads, load_avg_before);
    }
    Ok(())
}

/// Runs per base and status, and the median time below 1 cm of the converged runs.
fn status_table(spec: &SweepSpec, runs: &[PreparedRun], outcomes: &[RunOutcome]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<28} {:>9} {:>13} {:>9} {:>7} {:>16}",
        "base", "converged", "not-converged", "diverged", "failed", "median <1 cm (s)"
    );
    for b in 0..spec.bases.len() {
        let mine: Vec<&RunOutcome> = runs
            .iter()
            .zip(outcomes)
            .filter(|(r, _)| r.plan.base == b)
            .map(|(_, o)| o)
            .collect();
        let count = |st: Status| mine.iter().filter(|o| o.status == st).count();
        let mut t: Vec<f64> = mine
            .iter()
            .filter(|o| o.status == Status::Converged)
            .map(|o| o.values("t_below_1cm_s")[0].1)
            .filter(|v| v.is_finite())
            .collect();
        t.sort_by(f64::total_cmp);
        let median = if t.is_empty() {
            "-".to_string()
        } else {
            format!("{:.3}", t[t.len() / 2])
        };
        let name = runs
            .iter()
            .find(|r| r.plan.base == b)
            .map_or(String::new(), |r| r.base_name.clone());
        let _ = writeln!(
            s,
            "{:<28} {:>9} {:>13} {:>9} {:>7} {:>16}",
            name,
            count(Status::Converged),
            count(Status::NotConverged),
            count(Status::Diverged),
            count(Status::Failed),
            median
        );
    }
    s
}

/// What a run costs alone: `coop sim` of each base as a process, and the first runs of the sweep
/// one after another on this thread.
struct Baseline {
    /// Per base: (file, wall time of `coop sim --quiet FILE` in s).
    coop_sim: Vec<(PathBuf, f64)>,
    sequential_runs: usize,
    sequential_s: f64,
}

/// Runs of the sweep timed one at a time (at least one per base).
const SEQUENTIAL_RUNS: usize = 10;

fn baseline(spec: &SweepSpec, runs: &[PreparedRun], quiet: bool) -> Result<Baseline, Failure> {
    let exe = std::env::current_exe().context("finding the coop executable")?;
    let mut coop_sim = Vec::with_capacity(spec.bases.len());
    for base in &spec.bases {
        let t = Instant::now();
        let status = std::process::Command::new(&exe)
            .arg("sim")
            .arg("--quiet")
            .arg(base)
            .status()
            .with_context(|| format!("starting {} sim {}", exe.display(), base.display()))?;
        let s = t.elapsed().as_secs_f64();
        if !status.success() {
            return Err(Failure::Runtime(anyhow::anyhow!(
                "coop sim {} failed ({status})",
                base.display()
            )));
        }
        coop_sim.push((base.clone(), s));
    }
    let n = SEQUENTIAL_RUNS.max(spec.bases.len()).min(runs.len());
    if !quiet {
        println!("bench: {n} runs one at a time on one thread ...");
    }
    let t = Instant::now();
    for r in &runs[..n] {
        std::hint::black_box(coop_sweep::execute::run_one(r));
    }
    Ok(Baseline {
        coop_sim,
        sequential_runs: n,
        sequential_s: t.elapsed().as_secs_f64(),
    })
}

fn print_bench(b: &Baseline, runs: usize, wall_s: f64, threads: usize, load_before: String) {
    let per_run_seq = b.sequential_s / b.sequential_runs.max(1) as f64;
    let coop_sim_mean = b.coop_sim.iter().map(|(_, s)| s).sum::<f64>() / b.coop_sim.len() as f64;
    let rate = runs as f64 / wall_s;
    println!(
        "bench sweep ({threads} threads, {} cores available):",
        cores()
    );
    for (f, s) in &b.coop_sim {
        println!("  coop sim {} (one process): {s:.3} s", f.display());
    }
    println!(
        "  one thread, {} runs in process: {:.3} s per run = {:.2} runs/s",
        b.sequential_runs,
        per_run_seq,
        1.0 / per_run_seq
    );
    println!(
        "  sweep: {runs} runs in {wall_s:.2} s = {rate:.2} runs/s = {:.2} runs/s per thread",
        rate / threads as f64
    );
    println!(
        "  scaling against one thread in process: {:.3} of linear ({threads} x {:.2} runs/s)",
        rate * per_run_seq / threads as f64,
        1.0 / per_run_seq
    );
    println!(
        "  scaling against one coop sim process:  {:.3} of linear ({threads} x {:.2} runs/s)",
        rate * coop_sim_mean / threads as f64,
        1.0 / coop_sim_mean
    );
    println!(
        "  load average before: {load_before}; after: {}",
        load_average()
    );
}

fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// `/proc/loadavg`'s first three fields: how busy the machine was around the measurement.
fn load_average() -> String {
    std::fs::read_to_string(Path::new("/proc/loadavg"))
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}
