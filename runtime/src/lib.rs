//! # coop-runtime
//!
//! The `coop` command line and everything that runs: scenario files, the deterministic
//! simulator, recorders, and the real-time agent processes.

pub mod bench;
pub mod commands;
pub mod emulate_elisa3;
pub mod emulate_panda;
pub mod generate;
pub mod observe;
pub mod plot;
pub mod process;
pub mod record;
pub mod rt;
pub mod scenario;
pub mod sim;
pub mod transport;
