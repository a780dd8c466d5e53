//! # coop-runtime
//!
//! The `coop` command line and everything that runs: scenario files, the deterministic
//! simulator, recorders, and the real-time agent processes.

pub mod bench;
pub mod observe;
pub mod rt;
pub mod transport;
