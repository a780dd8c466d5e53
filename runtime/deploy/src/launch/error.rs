//! Why the launcher could not start, drive or finish a run. Each names the process (or
//! processes) concerned.

use crate::wire::Phase;
use coop_transport::TransportError;
use std::os::unix::process::ExitStatusExt;
use std::process::ExitStatus;

/// Failure of the launcher of a run.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error("starting {process}")]
    Spawn {
        process: String,
        #[source]
        source: std::io::Error,
    },
    /// The OS could not tell whether a child is still running.
    #[error("watching {process}")]
    Watch {
        process: String,
        #[source]
        source: std::io::Error,
    },
    /// A child process ended while the run needed it.
    #[error("{process} pid {pid} {}", describe(*.status))]
    ChildExited {
        process: String,
        pid: u32,
        status: ExitStatus,
    },
    /// `signal` is its name, e.g. `SIGTERM`.
    #[error("stopped by {signal}")]
    Stopped { signal: &'static str },
    #[error("{} did not answer {phase:?} for step {k} within {ms} ms", .processes.join(", "))]
    NoAnswer {
        processes: Vec<String>,
        phase: Phase,
        k: u64,
        ms: u128,
    },
    #[error("agents did not finish within {secs} s")]
    NotFinished { secs: u64 },
    #[error("run id {run} on host {host}")]
    RunOnHost {
        run: String,
        host: usize,
        #[source]
        source: TransportError,
    },
    #[error("creating the run's private folder")]
    PrivateFolder(#[source] std::io::Error),
    #[error("finding the coop binary")]
    CurrentExe(#[source] std::io::Error),
}

/// How a child ended, as the run's events say it.
pub fn describe(status: ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exited with code {c}"),
        (_, Some(9)) => "killed by signal 9 (SIGKILL)".to_string(),
        (_, Some(s)) => format!("killed by signal {s}"),
        _ => format!("{status}"),
    }
}
