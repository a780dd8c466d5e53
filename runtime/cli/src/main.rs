//! The `coop` command line. Each subcommand lives in its own module of the library
//! (`coop_cli::commands`); this file only parses arguments and maps failures to exit codes:
//! 2 = bad input (a scenario file, an argument), 1 = failure while running.

use clap::{Parser, Subcommand};
use coop_cli::commands::{self, Failure};

#[derive(Parser)]
#[command(
    name = "coop",
    version,
    about = "Cooperative passivity-based control of heterogeneous robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario in the deterministic simulator.
    Sim(commands::sim::SimArgs),
    /// Vary a scenario's parameters (a grid or seeded random draws) and run every variant on every core.
    Sweep(commands::sweep::SweepArgs),
    /// Validate a scenario file without running it.
    Check(commands::check::CheckArgs),
    /// Write a scenario of many point-mass agents (ring, grid, random geometric graph).
    Generate(commands::generate::GenerateArgs),
    /// Run a scenario as processes over shared memory: one per agent, a network emulator and a
    /// recorder (lock-step or real time).
    Run(commands::run::RunArgs),
    /// Join the summaries and recordings of a run's hosts (`coop run --host`) into one.
    Join(commands::join::JoinArgs),
    #[command(hide = true)]
    Agent(commands::run::AgentArgs),
    #[command(hide = true)]
    Netem(commands::run::NetemArgs),
    #[command(hide = true)]
    Record(commands::run::RecordArgs),
    /// Rebuild a complete MCAP file from one that was never finished (a killed run), and say
    /// what was lost.
    Recover(commands::recover::RecoverArgs),
    /// Check this machine for a run: kernel, limits, CPUs, memory, the robots' links, a
    /// real-time loop (exit code 0 when nothing fails).
    Doctor(commands::doctor::DoctorArgs),
    /// Latency and jitter measurements (jitter, ipc, netem, loop).
    Bench(coop_bench::BenchArgs),
    /// Run a hardware emulator as a process, for end-to-end runs without the robots.
    #[command(subcommand)]
    Emulate(Emulate),
}

#[derive(Subcommand)]
enum Emulate {
    /// GCtronic radio base station with simulated Elisa-3 robots, on a Unix datagram socket.
    Elisa3(coop_cli::emulate_elisa3::EmulateElisa3Args),
    /// Franka Panda FCI server (protocol v5 / v10) backed by the simulated Panda.
    Panda(coop_cli::emulate_panda::EmulatePandaArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sim(args) => commands::sim::run(&args),
        Command::Sweep(args) => commands::sweep::run(&args),
        Command::Check(args) => commands::check::run(&args),
        Command::Doctor(args) => commands::doctor::run(&args),
        Command::Run(args) => commands::run::run(&args),
        Command::Join(args) => commands::join::run(&args),
        Command::Agent(args) => commands::run::agent(args),
        Command::Netem(args) => commands::run::netem(args),
        Command::Record(args) => commands::run::record(args),
        Command::Bench(args) => {
            coop_bench::run(args).map_err(|e| Failure::Runtime(anyhow::Error::from(e)))
        }
        Command::Emulate(Emulate::Elisa3(args)) => {
            coop_cli::emulate_elisa3::run(args).map_err(Failure::Runtime)
        }
        Command::Emulate(Emulate::Panda(args)) => coop_cli::emulate_panda::run(&args),
        Command::Generate(args) => commands::generate::run(&args),
        Command::Recover(args) => commands::recover::run(&args),
    };
    match result {
        Ok(()) => {}
        Err(f) => {
            match &f {
                // Each cause once: some errors of the libraries print their source too.
                Failure::BadInput(e) | Failure::Runtime(e) => {
                    eprintln!("coop: {}", coop_deploy::error::with_causes(e.as_ref()))
                }
                Failure::Stopped { message, .. } => eprintln!("coop: {message}"),
            }
            std::process::exit(f.exit_code());
        }
    }
}
