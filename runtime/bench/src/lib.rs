//! `coop bench`: latency and jitter measurements, each compared in the same invocation with the
//! standard tool or the raw transport it builds on.

pub mod control;
pub mod cyclictest;
pub mod error;
pub mod ipc;
pub mod ipc_links;
pub mod ipc_zenoh;
pub mod jitter;
pub mod netem;
pub mod netem_hosts;
pub mod output;
pub mod progress;
pub mod run_loop;
pub mod table;
pub mod veth;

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
    /// The real-time network emulator: release error under load, and its two hops against
    /// raw iceoryx2.
    Netem(netem::NetemArgs),
    /// The emulator process of `coop bench netem` (started by it).
    #[command(hide = true)]
    NetemPeer(netem::NetemPeerArgs),
    /// Where the time of a real-time `coop run` goes, per agent and stage.
    Loop(run_loop::LoopArgs),
}

/// Runs one benchmark.
pub fn run(args: BenchArgs) -> Result<(), BenchError> {
    match args.what {
        BenchCommand::Jitter(a) => jitter::run(&a).map(|_| ()),
        BenchCommand::Control(a) => control::run(&a).map(|_| ()),
        BenchCommand::Ipc(a) => ipc::run(&a).map(|_| ()),
        BenchCommand::IpcPeer(a) => ipc::peer(&a),
        BenchCommand::Netem(a) => netem::run(&a).map(|_| ()),
        BenchCommand::NetemPeer(a) => netem::peer(&a),
        BenchCommand::Loop(a) => run_loop::run(&a).map(|_| ()),
    }
}
