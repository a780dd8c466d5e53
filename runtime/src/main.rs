//! The `coop` command line. Each subcommand lives in its own module of the library
//! (`coop_runtime::commands`); this file only parses arguments and maps failures to exit codes:
//! 2 = bad input (a scenario file, an argument), 1 = failure while running.

use clap::{Parser, Subcommand};
use coop_runtime::commands::{self, Failure};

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
    /// Validate a scenario file without running it.
    Check(commands::check::CheckArgs),
    /// Write a scenario of many point-mass agents (ring, grid, random geometric graph).
    Generate(commands::generate::GenerateArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Sim(args) => commands::sim::run(args),
        Command::Check(args) => commands::check::run(args),
        Command::Generate(args) => commands::generate::run(args),
    };
    match result {
        Ok(()) => {}
        Err(Failure::BadInput(e)) => {
            eprintln!("coop: {e:#}");
            std::process::exit(2);
        }
        Err(Failure::Runtime(e)) => {
            eprintln!("coop: {e:#}");
            std::process::exit(1);
        }
    }
}
