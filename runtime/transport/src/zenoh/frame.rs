//! coop's frame on a Zenoh key: a fixed header naming the run and the link, then the payload.
//!
//! | bytes | field |
//! |---|---|
//! | 0..4 | magic `b"coop"` |
//! | 4..6 | frame version (u16, little-endian), [`FRAME_VERSION`] |
//! | 6..8 | kind (u16): 0 payload, 1 end of a step (lock-step), 2 control |
//! | 8..16 | run tag (u64): FNV-1a of the run id |
//! | 16..20 | link id (u32): the directed link (or control channel) the frame belongs to |
//! | 20..24 | payload length (u32), at most [`MAX_FRAME_PAYLOAD`] |
//! | 24..32 | step (u64): the step a marker closes, the sender's frame count otherwise |
//! | 32.. | payload |
//!
//! Decoding never panics; a frame that is short, of another version or kind, of another run
//! or for another link is rejected with its [`RejectReason`].

use crate::RunId;

/// Header bytes before the payload.
pub const FRAME_HEADER: usize = 32;
/// Largest payload of a frame (bytes): a wave packet with its stamps is 144, an agent's output
/// sample (for the recorders of the other hosts) about 1.4 kB.
pub const MAX_FRAME_PAYLOAD: usize = 2048;
/// This layout's version.
pub const FRAME_VERSION: u16 = 1;
const MAGIC: &[u8; 4] = b"coop";

/// What a frame carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// A payload (a wave packet).
    Payload = 0,
    /// The sender published everything of step `step` on this link (lock-step).
    EndOfStep = 1,
    /// A control message between launchers (its payload says which).
    Control = 2,
}

/// A frame as received: kind, step and a copy of the payload in a fixed buffer.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub kind: FrameKind,
    pub link: u32,
    pub step: u64,
    len: usize,
    bytes: [u8; MAX_FRAME_PAYLOAD],
}

impl Frame {
    /// The payload bytes.
    pub fn payload(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// Why a frame was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RejectReason {
    Short = 0,
    BadMagic = 1,
    BadVersion = 2,
    BadKind = 3,
    WrongRun = 4,
    WrongLink = 5,
    BadLength = 6,
}

impl RejectReason {
    /// Number of reasons (counter array size).
    pub const COUNT: usize = 7;
    pub const ALL: [RejectReason; Self::COUNT] = [
        RejectReason::Short,
        RejectReason::BadMagic,
        RejectReason::BadVersion,
        RejectReason::BadKind,
        RejectReason::WrongRun,
        RejectReason::WrongLink,
        RejectReason::BadLength,
    ];
    pub fn name(self) -> &'static str {
        match self {
            RejectReason::Short => "short",
            RejectReason::BadMagic => "bad magic",
            RejectReason::BadVersion => "bad version",
            RejectReason::BadKind => "bad kind",
            RejectReason::WrongRun => "another run",
            RejectReason::WrongLink => "another link",
            RejectReason::BadLength => "bad length",
        }
    }
}

/// The tag of a run in every frame: FNV-1a (64 bit) of its id.
pub fn run_tag(run: &RunId) -> u64 {
    tag_of(run.as_str().as_bytes())
}

/// FNV-1a, 64 bit.
pub fn tag_of(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Writes a frame into `out` (at least `FRAME_HEADER + payload.len()` bytes); returns its length.
pub fn encode(
    out: &mut [u8],
    kind: FrameKind,
    run_tag: u64,
    link: u32,
    step: u64,
    payload: &[u8],
) -> usize {
    assert!(payload.len() <= MAX_FRAME_PAYLOAD, "frame payload too long");
    out[0..4].copy_from_slice(MAGIC);
    out[4..6].copy_from_slice(&FRAME_VERSION.to_le_bytes());
    out[6..8].copy_from_slice(&(kind as u16).to_le_bytes());
    out[8..16].copy_from_slice(&run_tag.to_le_bytes());
    out[16..20].copy_from_slice(&link.to_le_bytes());
    out[20..24].copy_from_slice(&(payload.len() as u32).to_le_bytes());
    out[24..32].copy_from_slice(&step.to_le_bytes());
    out[FRAME_HEADER..FRAME_HEADER + payload.len()].copy_from_slice(payload);
    FRAME_HEADER + payload.len()
}

/// Reads a frame of run `run_tag` for link `link` (`u32::MAX`: any link).
pub fn decode(bytes: &[u8], run_tag: u64, link: u32) -> Result<Frame, RejectReason> {
    if bytes.len() < FRAME_HEADER {
        return Err(RejectReason::Short);
    }
    let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
    let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().expect("8 bytes"));
    if &bytes[0..4] != MAGIC {
        return Err(RejectReason::BadMagic);
    }
    if u16_at(4) != FRAME_VERSION {
        return Err(RejectReason::BadVersion);
    }
    let kind = match u16_at(6) {
        0 => FrameKind::Payload,
        1 => FrameKind::EndOfStep,
        2 => FrameKind::Control,
        _ => return Err(RejectReason::BadKind),
    };
    if u64_at(8) != run_tag {
        return Err(RejectReason::WrongRun);
    }
    let frame_link = u32_at(16);
    if link != u32::MAX && frame_link != link {
        return Err(RejectReason::WrongLink);
    }
    let len = u32_at(20) as usize;
    if len > MAX_FRAME_PAYLOAD || bytes.len() != FRAME_HEADER + len {
        return Err(RejectReason::BadLength);
    }
    let mut frame = Frame {
        kind,
        link: frame_link,
        step: u64_at(24),
        len,
        bytes: [0; MAX_FRAME_PAYLOAD],
    };
    frame.bytes[..len].copy_from_slice(&bytes[FRAME_HEADER..]);
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_round_trips_and_every_bad_header_is_named() {
        let mut buf = [0u8; FRAME_HEADER + MAX_FRAME_PAYLOAD];
        let n = encode(&mut buf, FrameKind::Payload, 7, 3, 42, &[9, 8, 7]);
        let f = decode(&buf[..n], 7, 3).unwrap();
        assert_eq!(
            (f.kind, f.link, f.step, f.payload()),
            (FrameKind::Payload, 3, 42, &[9u8, 8, 7][..])
        );
        assert_eq!(decode(&buf[..n], 8, 3).unwrap_err(), RejectReason::WrongRun);
        assert_eq!(
            decode(&buf[..n], 7, 4).unwrap_err(),
            RejectReason::WrongLink
        );
        assert_eq!(
            decode(&buf[..n - 1], 7, 3).unwrap_err(),
            RejectReason::BadLength
        );
        assert_eq!(decode(&buf[..10], 7, 3).unwrap_err(), RejectReason::Short);
        let mut bad = buf;
        bad[0] = b'x';
        assert_eq!(decode(&bad[..n], 7, 3).unwrap_err(), RejectReason::BadMagic);
        let mut bad = buf;
        bad[4] = 9;
        assert_eq!(
            decode(&bad[..n], 7, 3).unwrap_err(),
            RejectReason::BadVersion
        );
        let mut bad = buf;
        bad[6] = 9;
        assert_eq!(decode(&bad[..n], 7, 3).unwrap_err(), RejectReason::BadKind);
    }

    #[test]
    fn decoding_arbitrary_bytes_never_panics() {
        let mut x: u64 = 1;
        for len in 0..200 {
            let bytes: Vec<u8> = (0..len)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x as u8
                })
                .collect();
            let _ = decode(&bytes, 1, u32::MAX);
        }
    }
}
