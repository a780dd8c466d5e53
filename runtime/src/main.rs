//! The `coop` command line. Each subcommand lives in its own module of the library; this file only
//! parses arguments and maps errors to exit codes (2 = bad input, 1 = failure at run time).

use clap::{Parser, Subcommand};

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
    /// Run a hardware emulator as a process, for end-to-end runs without the robots.
    #[command(subcommand)]
    Emulate(Emulate),
}

#[derive(Subcommand)]
enum Emulate {
    /// GCtronic radio base station with simulated Elisa-3 robots, on a Unix datagram socket.
    Elisa3(coop_runtime::emulate_elisa3::EmulateElisa3Args),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Emulate(Emulate::Elisa3(args)) => coop_runtime::emulate_elisa3::run(args),
    };
    if let Err(error) = result {
        eprintln!("coop: {error:#}");
        std::process::exit(1);
    }
}
