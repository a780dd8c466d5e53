//! Byte-exact codecs of the FCI wire protocol, versions 5 (Panda, libfranka 0.9.x) and 10
//! (FR3, libfranka 0.21.x).
//!
//! Every struct is packed and little-endian on the wire (docs/hardware.md A.1, docs/fci.md 2.1). The
//! codecs read and write each field at its documented byte offset with `from_le_bytes` /
//! `to_le_bytes`: no transmute of unaligned bytes, no `unsafe`. Decoding never panics: a short,
//! long or malformed message is a [`WireError`] naming the field and the bad value.

pub mod command;
pub mod errors;
pub mod gripper;
pub mod state;
pub mod status;
pub mod tcp;

pub use command::{ControlCommand, MotionCommand, RobotCommand};
pub use errors::{ErrorFlags, ERROR_COUNT, ERROR_NAMES};
pub use state::{ControllerModeState, MotionGeneratorState, RobotMode, RobotState};

/// FCI robot-server protocol version.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ProtocolVersion {
    /// Server version 5: Franka Emika Panda with system >= 4.2.1, libfranka 0.9.x.
    V5,
    /// Server version 10: Franka Research 3 as spoken by libfranka 0.18 .. 0.21.x.
    V10,
}

impl ProtocolVersion {
    /// The `u16` carried in Connect.
    pub const fn number(self) -> u16 {
        match self {
            ProtocolVersion::V5 => 5,
            ProtocolVersion::V10 => 10,
        }
    }

    /// The version for a Connect number, if this crate speaks it.
    pub const fn from_number(n: u16) -> Option<Self> {
        match n {
            5 => Some(ProtocolVersion::V5),
            10 => Some(ProtocolVersion::V10),
            _ => None,
        }
    }

    /// RobotState datagram size (bytes): 2373 (v5), 1377 (v10).
    pub const fn state_size(self) -> usize {
        match self {
            ProtocolVersion::V5 => state::V5_STATE_SIZE,
            ProtocolVersion::V10 => state::V10_STATE_SIZE,
        }
    }

    /// RobotCommand datagram size (bytes): 370 (v5), 371 (v10).
    pub const fn command_size(self) -> usize {
        match self {
            ProtocolVersion::V5 => command::V5_COMMAND_SIZE,
            ProtocolVersion::V10 => command::V10_COMMAND_SIZE,
        }
    }
}

impl std::fmt::Display for ProtocolVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FCI v{}", self.number())
    }
}

/// TCP command port of the robot (`kCommandPort`, docs/hardware.md A.0).
pub const COMMAND_PORT: u16 = 1337;

/// Largest datagram either version uses: a receive buffer of this size never truncates a state.
pub const MAX_STATE_SIZE: usize = state::V5_STATE_SIZE;

/// Why bytes did not decode.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("{what}: {len} bytes, {version} expects {expected}")]
    Size {
        what: &'static str,
        version: ProtocolVersion,
        len: usize,
        expected: usize,
    },
    #[error("{what}: {len} bytes is shorter than the {expected}-byte minimum")]
    TooShort {
        what: &'static str,
        len: usize,
        expected: usize,
    },
    #[error("{field}: byte value {value} is not a bool (0 or 1)")]
    NotBool { field: &'static str, value: u8 },
    #[error("{field}: {value} is not a known value in {version}")]
    UnknownEnum {
        field: &'static str,
        value: u32,
        version: ProtocolVersion,
    },
    #[error("TCP header: size field {size} is smaller than the 12-byte header")]
    HeaderSize { size: u32 },
    #[error("TCP header: command {command} is not a command of {version}")]
    UnknownCommand {
        command: u32,
        version: ProtocolVersion,
    },
    #[error("{what}: {command} does not exist in {version}")]
    NotInVersion {
        what: &'static str,
        command: &'static str,
        version: ProtocolVersion,
    },
    #[error("output buffer of {len} bytes is too small for {what} ({needed} bytes)")]
    BufferTooSmall {
        what: &'static str,
        len: usize,
        needed: usize,
    },
}

/// Little-endian reads at explicit offsets; callers check the length first.
pub(crate) mod le {
    pub fn u16_at(b: &[u8], off: usize) -> u16 {
        u16::from_le_bytes([b[off], b[off + 1]])
    }
    pub fn u32_at(b: &[u8], off: usize) -> u32 {
        let mut a = [0u8; 4];
        a.copy_from_slice(&b[off..off + 4]);
        u32::from_le_bytes(a)
    }
    pub fn u64_at(b: &[u8], off: usize) -> u64 {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[off..off + 8]);
        u64::from_le_bytes(a)
    }
    pub fn f64_at(b: &[u8], off: usize) -> f64 {
        f64::from_bits(u64_at(b, off))
    }
    pub fn f32_at(b: &[u8], off: usize) -> f32 {
        f32::from_bits(u32_at(b, off))
    }
    pub fn f64s_at<const N: usize>(b: &[u8], off: usize) -> [f64; N] {
        let mut out = [0.0; N];
        for (i, v) in out.iter_mut().enumerate() {
            *v = f64_at(b, off + 8 * i);
        }
        out
    }
    /// `N` f32 values widened to f64 (what libfranka 0.21 does with v10 states).
    pub fn f32s_at<const N: usize>(b: &[u8], off: usize) -> [f64; N] {
        let mut out = [0.0; N];
        for (i, v) in out.iter_mut().enumerate() {
            *v = f32_at(b, off + 4 * i) as f64;
        }
        out
    }
    pub fn bool_at(b: &[u8], off: usize, field: &'static str) -> Result<bool, super::WireError> {
        match b[off] {
            0 => Ok(false),
            1 => Ok(true),
            value => Err(super::WireError::NotBool { field, value }),
        }
    }

    pub fn put_u16(b: &mut [u8], off: usize, v: u16) {
        b[off..off + 2].copy_from_slice(&v.to_le_bytes());
    }
    pub fn put_u32(b: &mut [u8], off: usize, v: u32) {
        b[off..off + 4].copy_from_slice(&v.to_le_bytes());
    }
    pub fn put_u64(b: &mut [u8], off: usize, v: u64) {
        b[off..off + 8].copy_from_slice(&v.to_le_bytes());
    }
    pub fn put_f64(b: &mut [u8], off: usize, v: f64) {
        put_u64(b, off, v.to_bits());
    }
    pub fn put_f32(b: &mut [u8], off: usize, v: f32) {
        put_u32(b, off, v.to_bits());
    }
    pub fn put_f64s(b: &mut [u8], off: usize, v: &[f64]) {
        for (i, x) in v.iter().enumerate() {
            put_f64(b, off + 8 * i, *x);
        }
    }
    /// f64 values narrowed to f32 (the v10 state is f32 on the wire).
    pub fn put_f32s(b: &mut [u8], off: usize, v: &[f64]) {
        for (i, x) in v.iter().enumerate() {
            put_f32(b, off + 4 * i, *x as f32);
        }
    }
    pub fn put_bool(b: &mut [u8], off: usize, v: bool) {
        b[off] = v as u8;
    }
}
