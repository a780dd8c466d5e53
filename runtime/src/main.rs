//! The `coop` command line. Each subcommand lives in its own module of the library; this file only
//! parses arguments and maps errors to exit codes (2 = bad input, 1 = failure at run time).

use clap::{Parser, Subcommand};
use coop_runtime::emulate_panda;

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
    /// Emulate a robot over its real wire protocol.
    #[command(subcommand)]
    Emulate(Emulate),
}

#[derive(Subcommand)]
enum Emulate {
    /// Franka Panda FCI server (protocol v5 / v10) backed by the simulated Panda.
    Panda(emulate_panda::EmulatePandaArgs),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Emulate(Emulate::Panda(args)) => emulate_panda::run(&args),
    };
    if let Err(error) = result {
        eprintln!("coop: {error:#}");
        std::process::exit(1);
    }
}
