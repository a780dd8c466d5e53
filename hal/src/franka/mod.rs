//! Franka Panda / FR3 over the Franka Control Interface (FCI).
//!
//! * [`wire`]: byte-exact codecs of protocol versions 5 (Panda, libfranka 0.9.x) and 10 (FR3,
//!   libfranka 0.21.x).
//! * [`limits`], [`torque_guard`]: libfranka's filter and rate-limiter defaults, coop's checks.
//! * [`client`]: a libfranka-style client ([`Robot`]): torque control and every motion
//!   generator ([`motion`]), with its deadline [`watchdog`].
//! * [`backend`]: [`PandaFci`], the client as a [`crate::RobotBackend`].
//! * [`emulator`]: an FCI server backed by a simulated arm, for tests and `coop emulate panda`.
//!
//! Commanded torques exclude gravity (libfranka semantics): see [`backend`]. Decisions (why not
//! the `franka-rs` crate), what was verified against the real libfranka 0.21.3 and where the
//! notes disagree with its source: `NOTES.md` in this directory.

pub mod backend;
pub mod client;
pub mod emulator;
pub mod error;
pub mod limits;
pub mod motion;
pub mod realtime;
mod tcp_channel;
pub mod torque_guard;
pub mod watchdog;
pub mod wire;

pub use backend::PandaFci;
pub use client::{ConnectOptions, ControlSummary, Robot, Torques};
pub use error::FrankaError;
pub use motion::{ControllerChoice, GeneratorMode, MotionStep, MotionTarget};
pub use wire::{ProtocolVersion, RobotCommand, RobotState};
