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
    /// Latency and jitter measurements (jitter, ipc).
    Bench(coop_runtime::bench::BenchArgs),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Bench(args) => coop_runtime::bench::run(args).map_err(anyhow::Error::from),
    };
    if let Err(error) = result {
        eprintln!("coop: {error:#}");
        std::process::exit(1);
    }
}
