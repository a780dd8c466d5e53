//! # coop-runtime
//!
//! The `coop` command line and everything that runs: scenario files, the deterministic
//! simulator, and (later) the real-time agent processes.
