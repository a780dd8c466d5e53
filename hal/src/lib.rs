//! # coop-hal
//!
//! The seam between a control law and a robot: [`RobotBackend`], a lifecycle whose states mean
//! something physical, and typed state and command structs. Backends: simulated plant, Franka
//! Panda over FCI, Elisa-3 over the GCtronic radio base station.

pub mod backend;
pub mod elisa3;
pub mod franka;
pub mod sim;
pub use backend::{
    BackendCounters, BackendError, ClockSource, JointCommand, JointState, Lifecycle, RobotBackend,
};
pub use sim::{SimulatedBackend, TorqueLimits};
