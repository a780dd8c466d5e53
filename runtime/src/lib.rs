//! # coop-runtime
//!
//! The `coop` command line and everything that runs: scenario files, the deterministic
//! simulator, recorders, and the real-time agent processes.

pub mod commands;
pub mod generate;
pub mod observe;
pub mod plot;
pub mod record;
pub mod scenario;
pub mod sim;
pub mod swarm;
