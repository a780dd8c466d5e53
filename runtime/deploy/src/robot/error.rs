//! Why an agent's robot could not be built or opened.

use coop_hal::elisa3::station::StationError;
use coop_hal::elisa3::transport::StationLinkError;
use std::path::PathBuf;

/// Why the robot of an agent could not be built or opened. The agent is named by the caller
/// (the agent process, `coop::CooperativeAgent`).
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("--index {index}: the scenario has {agents} agents")]
    NoSuchIndex { index: usize, agents: usize },
    #[error("robot address 0 is reserved")]
    AddressZero,
    #[error(
        "backend {backend} cannot drive a {model} (the scenario check should have refused this)"
    )]
    Mismatch {
        backend: &'static str,
        model: &'static str,
    },
    #[error("the Elisa-3 USB base station")]
    UsbStation(#[source] StationLinkError),
    #[error("the emulated base station at {}", .path.display())]
    SocketStation {
        path: PathBuf,
        #[source]
        source: StationLinkError,
    },
    #[error("starting the Elisa-3 base station")]
    StartStation(#[source] StationError),
    #[error("Elisa-3 {address} on the base station")]
    Elisa3 {
        address: u16,
        #[source]
        source: StationError,
    },
}
