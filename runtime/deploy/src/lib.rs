//! The deployment shape of `coop run`: one OS process per agent ([`agent`]), a network-emulator
//! process ([`netem`]) between them, a recorder ([`record`]) and the launcher that starts and
//! supervises them ([`launch`]). They talk only through iceoryx2 shared memory (the
//! [`coop_transport`] channels; payloads and service settings in [`wire`]).
//!
//! Lock-step: the launcher sends, for every step k, a Netem tick (the emulator offers the waves
//! of step k-1 to its links and releases those due at k), an Agents tick (every agent runs step
//! k: measure, receive, exchange, command, advance: the simulator's `Node` calls in its order)
//! and a Record tick (the recorder turns the step's outputs into the simulator's samples), each
//! acknowledged before the next. Hence the same floating-point operations as `coop sim`.
//!
//! Real time: the launcher sends one start time; every agent runs a `PeriodicClock` on
//! `CLOCK_MONOTONIC` from it, the emulator wakes on arrivals and release instants and lets each
//! packet go in time for the agent step the simulator would deliver it at ([`release`]), the
//! recorder drains every 10 ms. [`timing`] breaks a step and a packet's trip into stages.
//!
//! Across hosts ([`hosts`]): each host runs this shape for its own agents; links between hosts
//! and the agents' samples go over Zenoh, the launchers meet and pace each other
//! ([`rendezvous`]), and every recorder sees every agent ([`samples_across`]).

pub mod agent;
pub mod control;
pub mod error;
pub mod hosts;
pub mod join;
pub mod launch;
pub mod netem;
pub mod private_folder;
pub mod record;
pub mod release;
pub mod rendezvous;
pub mod robot;
pub mod samples_across;
pub mod signals;
pub mod status;
pub mod timing;

pub mod wire;

pub use error::DeployError;
