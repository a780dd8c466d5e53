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
enum Command {}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {};
    if let Err(error) = result {
        eprintln!("coop: {error:#}");
        std::process::exit(1);
    }
}
