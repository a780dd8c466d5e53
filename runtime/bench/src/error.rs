//! Errors of `coop bench`: each names the file, tool or peer involved.

/// Failure of a benchmark run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("invalid argument {arg}: {reason}")]
    Argument { arg: &'static str, reason: String },
    #[error("cannot write {path}: {reason}")]
    Output { path: String, reason: String },
    #[error("cyclictest: {0}")]
    Cyclictest(String),
    #[error("benchmark peer ({transport}): {reason}")]
    Peer { transport: String, reason: String },
    #[error("{transport}: {reason}")]
    Link { transport: String, reason: String },
    #[error(transparent)]
    Transport(#[from] coop_transport::TransportError),
    #[error("{what}: {reason}")]
    Run { what: String, reason: String },
    /// A run or a process of the deployment (`what` names it) failed.
    #[error("{what}")]
    Deploy {
        what: String,
        #[source]
        source: Box<coop_deploy::DeployError>,
    },
    #[error("the measuring thread panicked")]
    ThreadPanicked,
}
