//! `coop bench`: latency and jitter measurements, each compared in the same invocation with the
//! standard tool or the raw transport it builds on.

pub mod control;
pub mod cyclictest;
pub mod error;
pub mod ipc;
pub mod ipc_links;
pub mod jitter;
pub mod output;
pub mod progress;
pub mod table;

pub use error::BenchError;

/// `coop bench ...`
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchCommand,
}

/// The benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum BenchCommand {
    /// Wake-up latency of a periodic RT loop, side by side with cyclictest.
    Jitter(jitter::JitterArgs),
    /// Compute time of one control step per law and model, as ratios to a baseline kernel.
    Control(control::ControlArgs),
    /// One-way and round-trip latency: iceoryx2 (raw and coop transport), UDS, UDP.
    Ipc(ipc::IpcArgs),
    /// The echoing peer of `coop bench ipc` (started by it).
    #[command(hide = true)]
    IpcPeer(ipc::IpcPeerArgs),
}

/// Runs one benchmark.
pub fn run(args: BenchArgs) -> Result<(), BenchError> {
    match args.what {
        BenchCommand::Jitter(a) => jitter::run(&a).map(|_| ()),
        BenchCommand::Control(a) => control::run(&a).map(|_| ()),
        BenchCommand::Ipc(a) => ipc::run(&a).map(|_| ()),
        BenchCommand::IpcPeer(a) => ipc::peer(&a),
    }
}
