//! # coop-runtime
//!
//! The `coop` command line and everything that runs: scenario files, the deterministic
//! simulator, recorders, and the real-time agent processes.

pub mod emulate_panda;
pub mod observe;
