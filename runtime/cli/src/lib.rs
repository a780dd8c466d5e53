//! # coop-cli
//!
//! The `coop` command line. Each subcommand lives in its own module ([`commands`]); `main.rs`
//! only parses arguments and maps failures to exit codes.

pub mod commands;
pub mod emulate_elisa3;
pub mod emulate_panda;
pub mod pace;
pub mod progress;
