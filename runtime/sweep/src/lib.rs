//! # coop-sweep
//!
//! Parameter sweeps over coop's engine: a base scenario (or several, e.g. the IDA-PBC and the
//! r-PBC arm of a comparison) and the parameters to vary, each addressed by its field path in the
//! scenario ([`path`]), with values from a grid or seeded random draws ([`spec`], [`plan`]).
//! Every run's scenario is checked by the normal loader before anything runs ([`document`]);
//! the runs go through `coop_engine::run`, the call `coop sim` makes, on every core
//! ([`execute`]); each ends as converged, not converged, diverged or failed ([`report`]) and
//! becomes one row of the sweep's table ([`table`], CSV), from which [`plot`] draws any report
//! against any parameter.
//!
//! `coop sweep SWEEP.toml` and the Python package's `coop.sweep` build on this crate.

// A SweepError carries a ScenarioError (128 bytes) with the run's description; it is returned
// once per sweep, before or after the runs, never on a hot path, so it is not boxed.
#![allow(clippy::result_large_err)]

pub mod document;
pub mod execute;
pub mod path;
pub mod plan;
pub mod plot;
pub mod report;
pub mod spec;
pub mod table;

use std::path::PathBuf;

pub use document::ScenarioDocument;
pub use path::FieldPath;
pub use plan::{PreparedRun, RunPlan};
pub use report::{RunOutcome, Status, REPORTS};
pub use spec::SweepSpec;
pub use table::{Column, Table};

/// What can go wrong with a sweep before or after its runs (a run's own failure is a row of the
/// table, not an error). Each names the sweep file.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file itself.
    #[error("{file}{}: {}{message}", line.map(|l| format!(":{l}")).unwrap_or_default(), if field.is_empty() { String::new() } else { format!("{field}: ") })]
    Spec {
        file: String,
        line: Option<usize>,
        field: String,
        message: String,
    },
    /// A base scenario, unchanged, does not load.
    #[error("{sweep}: base scenario: {error}")]
    Base {
        sweep: String,
        error: coop_scenario::ScenarioError,
    },
    /// A run's values make a scenario the loader refuses.
    #[error("{sweep}: run {run} ({values}) of {base}: {}{message}", parameter.as_ref().map(|p| format!("parameter {p}: ")).unwrap_or_default())]
    Run {
        sweep: String,
        run: usize,
        base: String,
        values: String,
        /// The varied parameter the loader's error is about, when it is one of them.
        parameter: Option<String>,
        message: String,
    },
    #[error("writing {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("drawing {path}: {reason}")]
    Plot { path: PathBuf, reason: String },
    #[error("starting the worker threads: {0}")]
    Threads(String),
}

/// A finished sweep: every run, its outcome (same order) and the table.
#[derive(Debug)]
pub struct SweepResult {
    pub runs: Vec<PreparedRun>,
    pub outcomes: Vec<RunOutcome>,
    pub table: Table,
}

/// Prepares (checks) and runs every run of `spec`, `threads` at a time (`None`: every core),
/// calling `done` after each run.
pub fn run(
    spec: &SweepSpec,
    threads: Option<usize>,
    done: &(dyn Fn(&PreparedRun, &RunOutcome) + Sync),
) -> Result<SweepResult, SweepError> {
    let runs = plan::prepare(spec)?;
    let outcomes =
        execute::run_all(&runs, threads, done).map_err(|e| SweepError::Threads(e.to_string()))?;
    let table = Table::build(spec, &runs, &outcomes);
    Ok(SweepResult {
        runs,
        outcomes,
        table,
    })
}
