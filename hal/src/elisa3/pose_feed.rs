//! External pose feed (camera / motion capture), one UDP datagram per robot pose, 40 bytes,
//! little-endian:
//!
//! ```text
//! offset size field
//!  0     4    magic "EPOS" (0x45 0x50 0x4f 0x53)
//!  4     1    version = 1
//!  5     1    reserved, 0
//!  6     2    robot address (u16, the Elisa-3's number, e.g. 3533)
//!  8     8    sequence number (u64), strictly increasing per robot; older or equal ones are dropped
//! 16     8    x of the axle midpoint (f64, m, world frame)
//! 24     8    y of the axle midpoint (f64, m)
//! 32     8    heading theta (f64, rad)
//! ```
//! The pose is taken as measured when the datagram arrives. Bad datagrams are refused with a
//! [`PoseFeedError`] naming the field and counted per kind in [`PoseFeedCounters`].

use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};

use super::linearisation::Pose2;

/// Length of one pose datagram.
pub const POSE_DATAGRAM_LEN: usize = 40;
/// Magic bytes.
pub const POSE_MAGIC: [u8; 4] = *b"EPOS";
/// Format version.
pub const POSE_VERSION: u8 = 1;

/// One decoded pose datagram.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseDatagram {
    pub address: u16,
    pub sequence: u64,
    pub pose: Pose2,
}

/// Why a pose datagram was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum PoseFeedError {
    #[error("pose datagram: length {got} bytes, expected {POSE_DATAGRAM_LEN}")]
    Length { got: usize },
    #[error("pose datagram: magic {got:02x?}, expected \"EPOS\"")]
    Magic { got: [u8; 4] },
    #[error("pose datagram: version {got}, expected {POSE_VERSION}")]
    Version { got: u8 },
    #[error("pose datagram: field {field} = {value} is not finite")]
    NotFinite { field: &'static str, value: f64 },
    #[error("pose datagram: robot address {address} is not served by this station")]
    UnknownRobot { address: u16 },
    #[error("pose datagram: robot {address} sequence {got} not after {last}")]
    Stale { address: u16, got: u64, last: u64 },
}

/// Refused datagrams, per kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PoseFeedCounters {
    pub accepted: u64,
    pub length: u64,
    pub magic: u64,
    pub version: u64,
    pub not_finite: u64,
    pub unknown_robot: u64,
    pub stale: u64,
}

impl PoseFeedCounters {
    fn count(&mut self, e: &PoseFeedError) {
        match e {
            PoseFeedError::Length { .. } => self.length += 1,
            PoseFeedError::Magic { .. } => self.magic += 1,
            PoseFeedError::Version { .. } => self.version += 1,
            PoseFeedError::NotFinite { .. } => self.not_finite += 1,
            PoseFeedError::UnknownRobot { .. } => self.unknown_robot += 1,
            PoseFeedError::Stale { .. } => self.stale += 1,
        }
    }
    /// All refused datagrams.
    pub fn refused(&self) -> u64 {
        self.length + self.magic + self.version + self.not_finite + self.unknown_robot + self.stale
    }
}

fn f64_at(b: &[u8], at: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    f64::from_le_bytes(a)
}

/// Decode one datagram (address and sequence checks against the station are the receiver's).
pub fn decode_pose_datagram(b: &[u8]) -> Result<PoseDatagram, PoseFeedError> {
    if b.len() != POSE_DATAGRAM_LEN {
        return Err(PoseFeedError::Length { got: b.len() });
    }
    let magic = [b[0], b[1], b[2], b[3]];
    if magic != POSE_MAGIC {
        return Err(PoseFeedError::Magic { got: magic });
    }
    if b[4] != POSE_VERSION {
        return Err(PoseFeedError::Version { got: b[4] });
    }
    let address = u16::from_le_bytes([b[6], b[7]]);
    let mut seq = [0u8; 8];
    seq.copy_from_slice(&b[8..16]);
    let sequence = u64::from_le_bytes(seq);
    let (x, y, th) = (f64_at(b, 16), f64_at(b, 24), f64_at(b, 32));
    for (field, value) in [("x", x), ("y", y), ("theta", th)] {
        if !value.is_finite() {
            return Err(PoseFeedError::NotFinite { field, value });
        }
    }
    Ok(PoseDatagram {
        address,
        sequence,
        pose: Pose2 {
            x_m: x,
            y_m: y,
            theta_rad: th,
        },
    })
}

/// Encode one datagram (for senders and tests).
pub fn encode_pose_datagram(d: &PoseDatagram) -> [u8; POSE_DATAGRAM_LEN] {
    let mut b = [0u8; POSE_DATAGRAM_LEN];
    b[0..4].copy_from_slice(&POSE_MAGIC);
    b[4] = POSE_VERSION;
    b[6..8].copy_from_slice(&d.address.to_le_bytes());
    b[8..16].copy_from_slice(&d.sequence.to_le_bytes());
    b[16..24].copy_from_slice(&d.pose.x_m.to_le_bytes());
    b[24..32].copy_from_slice(&d.pose.y_m.to_le_bytes());
    b[32..40].copy_from_slice(&d.pose.theta_rad.to_le_bytes());
    b
}

/// A non-blocking UDP receiver of pose datagrams.
pub struct PoseFeedReceiver {
    socket: UdpSocket,
    counters: PoseFeedCounters,
    last_error: Option<PoseFeedError>,
}

impl PoseFeedReceiver {
    pub fn bind(addr: SocketAddr) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_nonblocking(true)?;
        Ok(PoseFeedReceiver {
            socket,
            counters: PoseFeedCounters::default(),
            last_error: None,
        })
    }

    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Read every waiting datagram. `accept(datagram)` returns `Err` for an unknown robot or a
    /// stale sequence, which is counted like a malformed datagram. No allocation.
    pub fn drain(
        &mut self,
        mut accept: impl FnMut(&PoseDatagram) -> Result<(), PoseFeedError>,
    ) -> std::io::Result<()> {
        let mut buf = [0u8; 128];
        loop {
            let n = match self.socket.recv(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            match decode_pose_datagram(&buf[..n]).and_then(|d| accept(&d)) {
                Ok(()) => self.counters.accepted += 1,
                Err(e) => {
                    self.counters.count(&e);
                    self.last_error = Some(e);
                }
            }
        }
    }

    pub fn counters(&self) -> PoseFeedCounters {
        self.counters
    }

    /// The newest refusal, for messages.
    pub fn last_error(&self) -> Option<PoseFeedError> {
        self.last_error
    }
}
