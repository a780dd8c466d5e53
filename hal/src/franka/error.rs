//! Errors of the FCI client, each naming its cause.

use std::net::SocketAddr;

use super::motion::MotionTargetError;
use super::torque_guard::GuardError;
use super::wire::WireError;

/// Why a call to the robot failed.
#[derive(Debug, thiserror::Error)]
pub enum FrankaError {
    #[error("connection to FCI at {addr} refused: FCI not enabled in Desk, no server there, or another client holds it")]
    ConnectionRefused { addr: SocketAddr },
    #[error("network error while {context}: {source}")]
    Network {
        context: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("incompatible FCI version: the server speaks version {server}, the client speaks version {library}")]
    IncompatibleVersion { server: u16, library: u16 },
    #[error("UDP receive: no robot state for {waited_ms} ms (is a firewall dropping UDP, or did the robot stop streaming?)")]
    UdpTimeout { waited_ms: u64 },
    #[error("the robot closed the TCP connection")]
    ConnectionClosed,
    #[error("no {command} response within {waited_ms} ms")]
    ResponseTimeout {
        command: &'static str,
        waited_ms: u64,
    },
    #[error("protocol error: {0}")]
    Protocol(#[from] WireError),
    #[error("protocol error: {0}")]
    Unexpected(&'static str),
    #[error("{command} command rejected by the robot: {status} (robot mode {mode})")]
    CommandRejected {
        command: &'static str,
        status: &'static str,
        mode: &'static str,
    },
    #[error("motion aborted by reflex: {reasons}; Move status {status}; control_command_success_rate {success_rate:.3}")]
    Reflex {
        reasons: String,
        status: &'static str,
        success_rate: f64,
    },
    #[error("Move ended with {status}: {detail}")]
    MotionAborted {
        status: &'static str,
        detail: &'static str,
    },
    #[error("command refused before it reached the wire: {0}")]
    Guard(#[from] GuardError),
    #[error("motion target refused before it reached the wire: {0}")]
    Motion(#[from] MotionTargetError),
    #[error("controller missed its {budget_us} us deadline {consecutive} cycles in a row; motion stopped")]
    DeadlineMissed { consecutive: u32, budget_us: u64 },
    #[error("{0}")]
    WrongState(&'static str),
    #[error("cannot set real-time (SCHED_FIFO) priority for the control thread: {source}; run with privileges or use RealtimeConfig::Ignore")]
    Realtime {
        #[source]
        source: std::io::Error,
    },
}

impl FrankaError {
    pub(crate) fn net(context: &'static str) -> impl FnOnce(std::io::Error) -> FrankaError {
        move |source| FrankaError::Network { context, source }
    }
}
