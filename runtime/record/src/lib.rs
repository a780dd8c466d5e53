//! Recording a run to MCAP ([`McapRecorder`]) and reading it back ([`RecordedRun`]).
//!
//! Layout (all JSON messages with `jsonschema` schemas, so Foxglove opens the file as is):
//! - `/run/meta` (`coop.RunMeta`): one message at log time 0 with the scenario, agents and edges.
//! - `/agent/<name>` (`coop.AgentSample`): t, q, q_dot, z, z_dot, r, tau, tau_c, energy_j,
//!   storage_j, singular, at every control step; channel metadata `agent`, `model`, `method`.
//! - `/edge/<a>-<b>` (`coop.EdgeSample`): t, wave_a, wave_b, power_a_w, power_b_w, ledger_j,
//!   error_m, at every control step; channel metadata `a`, `b` (agent names).
//!
//! Log and publish time are the sample time in ns. Non-finite numbers are written as `null` and
//! read back as NaN. See [`recorder`] for what survives a crash, and [`recover()`] for turning
//! what survived into a complete file.

pub mod join;
mod json;
mod meta;
mod recorded_run;
pub mod recorder;
pub mod recover;
pub mod schema;

use std::path::PathBuf;

pub use meta::{RecordedAgent, RecordedEdge, RecordedMeta};
pub use recorded_run::{AgentRecord, AgentTrack, EdgeRecord, EdgeTrack, RecordedRun};
pub use recorder::{ExtraChannel, McapRecorder, RecordOptions};
pub use recover::{recover, Recovery};

/// What can go wrong while recording or reading a recording; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot create MCAP file {path}: {source}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("writing MCAP file {path}: {}", with_causes(.source))]
    Write {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error(transparent)]
    Output(#[from] coop_output::OutputError),
    #[error("closing MCAP file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("bad recorder options: {0}")]
    BadOptions(String),
    #[error("MCAP file {path}: bad run metadata: {reason}")]
    BadMeta { path: PathBuf, reason: String },
    #[error("MCAP file {path}: start() called twice")]
    AlreadyStarted { path: PathBuf },
    #[error("MCAP file {path}: already finished")]
    Finished { path: PathBuf },
    #[error("MCAP file {path}: a sample arrived before start()")]
    NotStarted { path: PathBuf },
    #[error("MCAP file {path}: sample for {kind} index {index}, but the run has {count}")]
    UnknownChannel {
        path: PathBuf,
        kind: &'static str,
        index: usize,
        count: usize,
    },
    #[error("MCAP file {path}: {topic}: sample time {t_s} s is not a finite time >= 0")]
    BadTime {
        path: PathBuf,
        topic: String,
        t_s: f64,
    },
    #[error("cannot read MCAP file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("MCAP file {path} is complete but damaged: {}", with_causes(.source))]
    Damaged {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("MCAP file {path}: message {sequence} on {topic} is not a valid {schema}: {source}")]
    Decode {
        path: PathBuf,
        topic: String,
        sequence: u32,
        schema: &'static str,
        source: serde_json::Error,
    },
}

/// An error and its causes, `a: b: c` (mcap's I/O error hides the OS's reason in its source).
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let more = c.to_string();
        // Some errors already print their source; say each reason once.
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        cause = c.source();
    }
    text
}
