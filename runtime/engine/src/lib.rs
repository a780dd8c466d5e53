//! # coop-engine
//!
//! What every run of coop computes, whatever drives it: an [`agent::Agent`] (a cooperative law on
//! a robot backend), a [`node::Node`] (an agent with its network ends and leader term, stepped in
//! the order measure, receive, exchange, command), the deterministic simulator of `coop sim`
//! ([`simulate`]), the [`observe::RunObserver`] seam that recorders and plots implement, the
//! run's bookkeeping ([`stats::RunStats`], shared with the recorder of `coop run`) and the run
//! [`summary`]. The agent processes of `coop run` step the same nodes, which is why a
//! lock-step run equals `coop sim` to the bit.
//!
//! This crate never links a recorder, a plotter, a transport or a command-line parser.

pub mod agent;
pub mod build;
pub mod node;
pub mod observe;
pub mod simulate;
pub mod stats;
pub mod summary;

pub use simulate::{links, meta, run, SimError, SimOptions, PARALLEL_MIN_AGENTS};
