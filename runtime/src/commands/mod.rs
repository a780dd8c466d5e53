//! The `coop` subcommands, one file each. `main.rs` only parses arguments and dispatches.

pub mod check;
pub mod generate;
pub mod run;
pub mod sim;

/// A command's failure: bad input (exit code 2) or a failure while running (exit code 1).
#[derive(Debug)]
pub enum Failure {
    BadInput(anyhow::Error),
    Runtime(anyhow::Error),
}

impl From<crate::scenario::ScenarioError> for Failure {
    fn from(e: crate::scenario::ScenarioError) -> Self {
        Failure::BadInput(anyhow::Error::new(e))
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Runtime(e)
    }
}
