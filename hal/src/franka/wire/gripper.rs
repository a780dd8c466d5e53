//! The Franka Hand's protocol (gripper server version 3, TCP port 1338; libfranka-common
//! `include/research_interface/gripper/types.h`, docs/hardware.md A.0): packed little-endian
//! messages like the arm's, but with a 10-byte header `{command: u16, command_id: u32, size:
//! u32}` and u16 status codes; states over UDP.
//!
//! | command | request payload | response payload |
//! |---|---|---|
//! | 0 Connect | version u16, udp_port u16 | status u16, version u16 |
//! | 1 Homing | - | status u16 |
//! | 2 Grasp | width, epsilon inner, epsilon outer, speed, force (5 x f64) | status u16 |
//! | 3 Move | width, speed (2 x f64) | status u16 |
//! | 4 Stop | - | status u16 |
//!
//! Status: 0 Success, 1 Fail (libfranka throws "Command failed!"), 2 Unsuccessful (the call
//! returns false), 3 Aborted; Connect: 0 Success, 1 IncompatibleLibraryVersion.
//! GripperState (23 bytes): message_id u32, width f64 (m), max_width f64 (m), is_grasped bool,
//! temperature u16 (deg C).

use super::le;
use super::WireError;

/// Gripper server version libfranka 0.9 .. 0.21 speak.
pub const GRIPPER_VERSION: u16 = 3;
/// TCP port of the gripper server.
pub const GRIPPER_PORT: u16 = 1338;
/// Header length (bytes).
pub const GRIPPER_HEADER_SIZE: usize = 10;
/// Offset of the total-size field in the header.
pub const GRIPPER_SIZE_FIELD: usize = 6;
/// GripperState datagram size (bytes).
pub const GRIPPER_STATE_SIZE: usize = 23;

/// A gripper request.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GripperRequest {
    Connect {
        version: u16,
        udp_port: u16,
    },
    Homing,
    /// m, m, m, m/s, N
    Grasp {
        width: f64,
        epsilon_inner: f64,
        epsilon_outer: f64,
        speed: f64,
        force: f64,
    },
    /// m, m/s
    Move {
        width: f64,
        speed: f64,
    },
    Stop,
}

/// Status of a gripper command's response.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GripperStatus {
    Success = 0,
    Fail = 1,
    Unsuccessful = 2,
    Aborted = 3,
}

impl GripperRequest {
    /// Command number on the wire.
    pub fn command(&self) -> u16 {
        match self {
            GripperRequest::Connect { .. } => 0,
            GripperRequest::Homing => 1,
            GripperRequest::Grasp { .. } => 2,
            GripperRequest::Move { .. } => 3,
            GripperRequest::Stop => 4,
        }
    }

    fn payload_size(command: u16) -> Option<usize> {
        match command {
            0 => Some(4),
            1 | 4 => Some(0),
            2 => Some(40),
            3 => Some(16),
            _ => None,
        }
    }

    /// Decode one complete message (header + payload); returns the command id and the request.
    pub fn decode(message: &[u8]) -> Result<(u32, GripperRequest), WireError> {
        if message.len() < GRIPPER_HEADER_SIZE {
            return Err(WireError::TooShort {
                what: "gripper header",
                len: message.len(),
                expected: GRIPPER_HEADER_SIZE,
            });
        }
        let command = le::u16_at(message, 0);
        let id = le::u32_at(message, 2);
        let expected = Self::payload_size(command).ok_or(WireError::UnknownEnum {
            field: "gripper command",
            value: command as u32,
            version: super::ProtocolVersion::V10,
        })?;
        let p = &message[GRIPPER_HEADER_SIZE..];
        if p.len() != expected {
            return Err(WireError::TooShort {
                what: "gripper request payload",
                len: p.len(),
                expected,
            });
        }
        let r = match command {
            0 => GripperRequest::Connect {
                version: le::u16_at(p, 0),
                udp_port: le::u16_at(p, 2),
            },
            1 => GripperRequest::Homing,
            2 => GripperRequest::Grasp {
                width: le::f64_at(p, 0),
                epsilon_inner: le::f64_at(p, 8),
                epsilon_outer: le::f64_at(p, 16),
                speed: le::f64_at(p, 24),
                force: le::f64_at(p, 32),
            },
            3 => GripperRequest::Move {
                width: le::f64_at(p, 0),
                speed: le::f64_at(p, 8),
            },
            _ => GripperRequest::Stop,
        };
        Ok((id, r))
    }

    /// Encode header + payload into `out` (cleared first).
    pub fn encode(&self, command_id: u32, out: &mut Vec<u8>) {
        let payload = Self::payload_size(self.command()).unwrap_or(0);
        out.clear();
        out.resize(GRIPPER_HEADER_SIZE + payload, 0);
        le::put_u16(out, 0, self.command());
        le::put_u32(out, 2, command_id);
        le::put_u32(
            out,
            GRIPPER_SIZE_FIELD,
            (GRIPPER_HEADER_SIZE + payload) as u32,
        );
        let p = &mut out[GRIPPER_HEADER_SIZE..];
        match *self {
            GripperRequest::Connect { version, udp_port } => {
                le::put_u16(p, 0, version);
                le::put_u16(p, 2, udp_port);
            }
            GripperRequest::Grasp {
                width,
                epsilon_inner,
                epsilon_outer,
                speed,
                force,
            } => le::put_f64s(p, 0, &[width, epsilon_inner, epsilon_outer, speed, force]),
            GripperRequest::Move { width, speed } => le::put_f64s(p, 0, &[width, speed]),
            GripperRequest::Homing | GripperRequest::Stop => {}
        }
    }
}

/// Encode a response: header, status, and for Connect the server version.
pub fn encode_response(
    command: u16,
    command_id: u32,
    status: u16,
    connect_version: Option<u16>,
    out: &mut Vec<u8>,
) {
    let payload = if connect_version.is_some() { 4 } else { 2 };
    out.clear();
    out.resize(GRIPPER_HEADER_SIZE + payload, 0);
    le::put_u16(out, 0, command);
    le::put_u32(out, 2, command_id);
    le::put_u32(
        out,
        GRIPPER_SIZE_FIELD,
        (GRIPPER_HEADER_SIZE + payload) as u32,
    );
    le::put_u16(out, GRIPPER_HEADER_SIZE, status);
    if let Some(v) = connect_version {
        le::put_u16(out, GRIPPER_HEADER_SIZE + 2, v);
    }
}

/// Decode a response: `(command, command_id, status, connect version)`.
pub fn decode_response(message: &[u8]) -> Result<(u16, u32, u16, Option<u16>), WireError> {
    if message.len() < GRIPPER_HEADER_SIZE + 2 {
        return Err(WireError::TooShort {
            what: "gripper response",
            len: message.len(),
            expected: GRIPPER_HEADER_SIZE + 2,
        });
    }
    let command = le::u16_at(message, 0);
    let version = (command == 0 && message.len() >= GRIPPER_HEADER_SIZE + 4)
        .then(|| le::u16_at(message, GRIPPER_HEADER_SIZE + 2));
    Ok((
        command,
        le::u32_at(message, 2),
        le::u16_at(message, GRIPPER_HEADER_SIZE),
        version,
    ))
}

/// The gripper's state datagram.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GripperState {
    pub message_id: u32,
    /// m
    pub width: f64,
    /// m
    pub max_width: f64,
    pub is_grasped: bool,
    /// deg C
    pub temperature: u16,
}

impl GripperState {
    /// Encode into exactly [`GRIPPER_STATE_SIZE`] bytes.
    pub fn encode(&self, out: &mut [u8; GRIPPER_STATE_SIZE]) {
        le::put_u32(out, 0, self.message_id);
        le::put_f64(out, 4, self.width);
        le::put_f64(out, 12, self.max_width);
        le::put_bool(out, 20, self.is_grasped);
        le::put_u16(out, 21, self.temperature);
    }

    /// Decode one datagram of exactly [`GRIPPER_STATE_SIZE`] bytes.
    pub fn decode(b: &[u8]) -> Result<Self, WireError> {
        if b.len() != GRIPPER_STATE_SIZE {
            return Err(WireError::TooShort {
                what: "GripperState",
                len: b.len(),
                expected: GRIPPER_STATE_SIZE,
            });
        }
        Ok(GripperState {
            message_id: le::u32_at(b, 0),
            width: le::f64_at(b, 4),
            max_width: le::f64_at(b, 12),
            is_grasped: le::bool_at(b, 20, "GripperState.is_grasped")?,
            temperature: le::u16_at(b, 21),
        })
    }
}
