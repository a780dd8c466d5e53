//! The wire format of one wave (or coordinate) sample: a versioned, fixed-size `#[repr(C)]`
//! packet with an explicit little-endian encoding (docs/algorithms.md 2.1, 2.4).
//!
//! Layout (88 bytes, little-endian, no padding):
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | `version` | u16 (= [`PACKET_VERSION`]) |
//! | 2 | `dim` | u16 (1..=[`MAX_DIM`]) |
//! | 4 | `kind` | u16 ([`PayloadKind`]) |
//! | 6 | `reserved` | u16 (= 0) |
//! | 8 | `sender` | u32 (agent id) |
//! | 12 | `edge` | u32 (edge id) |
//! | 16 | `seq` | u64 (sender's network sample counter) |
//! | 24 | `t_send_s` | f64 (sender clock, s) |
//! | 32 | `wave` | [f64; 6] (entries beyond `dim` are 0) |
//! | 80 | `energy_sent_j` | f64 (sender's cumulative sent wave energy, J) |

/// Current wire version.
pub const PACKET_VERSION: u16 = 1;
/// Largest cooperative dimension a packet carries.
pub const MAX_DIM: usize = 6;
/// Encoded size in bytes.
pub const PACKET_SIZE: usize = 88;
/// Largest accepted |wave entry| (sqrt(W)); anything bigger is a corrupt or hostile packet.
pub const MAX_ABS_WAVE: f64 = 1e6;
/// Largest accepted cumulative energy (J).
pub const MAX_ENERGY_J: f64 = 1e12;
/// Largest accepted send time (s; about 31 years).
pub const MAX_TIME_S: f64 = 1e9;

/// What the `wave` field holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u16)]
pub enum PayloadKind {
    /// A scattering wave `s` (r-PBC).
    Wave = 1,
    /// The sender's cooperative coordinates `z_j` (IDA-PBC over the same links).
    Coordinates = 2,
}

/// One sample on a directed link. Plain data; build with [`WavePacket::new`] and check with
/// [`WavePacket::validate`] (which [`WavePacket::decode`] also applies).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct WavePacket {
    pub version: u16,
    pub dim: u16,
    pub kind: u16,
    pub reserved: u16,
    /// Sending agent id.
    pub sender: u32,
    /// Edge id.
    pub edge: u32,
    /// Sequence number: the sender's network sample counter.
    pub seq: u64,
    /// Send time on the sender's clock (s).
    pub t_send_s: f64,
    /// Wave `s` (sqrt(W)) or coordinates `z` (m); entries `>= dim` are zero.
    pub wave: [f64; MAX_DIM],
    /// Sender's cumulative sent wave energy `E_sent(seq) = Ts sum 1/2 |s_out|^2` (J), 2.4.
    pub energy_sent_j: f64,
}

const _: () = assert!(std::mem::size_of::<WavePacket>() == PACKET_SIZE);

/// Why a packet was rejected. Every rejection is counted by the receiver; none becomes energy.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum PacketError {
    #[error("packet size {got} bytes, expected {PACKET_SIZE}")]
    WrongSize { got: usize },
    #[error("packet version {got}, expected {PACKET_VERSION}")]
    WrongVersion { got: u16 },
    #[error("packet dim {got} outside 1..={MAX_DIM}")]
    BadDimension { got: u16 },
    #[error("packet dim {got}, this edge has {expected}")]
    DimensionMismatch { got: u16, expected: usize },
    #[error("packet kind {got} is not a known payload kind")]
    UnknownKind { got: u16 },
    #[error("packet kind {got:?}, this edge expects {expected:?}")]
    KindMismatch {
        got: PayloadKind,
        expected: PayloadKind,
    },
    #[error("packet reserved field is {got}, expected 0")]
    ReservedNonZero { got: u16 },
    #[error("packet field {field} is not finite ({value})")]
    NonFinite { field: &'static str, value: f64 },
    #[error("packet field {field} = {value} is out of range")]
    OutOfRange { field: &'static str, value: f64 },
    #[error("packet wave[{index}] = {value} beyond dim is not zero")]
    NonZeroPadding { index: usize, value: f64 },
    #[error("packet edge {got}, this edge is {expected}")]
    WrongEdge { got: u32, expected: u32 },
}

impl PacketError {
    /// A small stable index per reason, for counters (`0..PacketError::COUNT`).
    pub fn code(&self) -> usize {
        match self {
            PacketError::WrongSize { .. } => 0,
            PacketError::WrongVersion { .. } => 1,
            PacketError::BadDimension { .. } => 2,
            PacketError::DimensionMismatch { .. } => 3,
            PacketError::UnknownKind { .. } => 4,
            PacketError::KindMismatch { .. } => 5,
            PacketError::ReservedNonZero { .. } => 6,
            PacketError::NonFinite { .. } => 7,
            PacketError::OutOfRange { .. } => 8,
            PacketError::NonZeroPadding { .. } => 9,
            PacketError::WrongEdge { .. } => 10,
        }
    }
    /// Number of distinct [`PacketError::code`]s.
    pub const COUNT: usize = 11;
}

impl PayloadKind {
    fn from_u16(v: u16) -> Option<Self> {
        match v {
            1 => Some(PayloadKind::Wave),
            2 => Some(PayloadKind::Coordinates),
            _ => None,
        }
    }
}

impl WavePacket {
    /// A packet of `kind` carrying `payload` (its length is the dimension, at most [`MAX_DIM`]).
    ///
    /// # Panics
    /// If `payload.len()` is 0 or above [`MAX_DIM`]: a programming error, not input.
    #[inline]
    pub fn new(
        kind: PayloadKind,
        sender: u32,
        edge: u32,
        seq: u64,
        t_send_s: f64,
        payload: &[f64],
        energy_sent_j: f64,
    ) -> Self {
        assert!((1..=MAX_DIM).contains(&payload.len()), "packet dim");
        let mut wave = [0.0; MAX_DIM];
        wave[..payload.len()].copy_from_slice(payload);
        Self {
            version: PACKET_VERSION,
            dim: payload.len() as u16,
            kind: kind as u16,
            reserved: 0,
            sender,
            edge,
            seq,
            t_send_s,
            wave,
            energy_sent_j,
        }
    }

    /// The payload entries `0..dim` (empty if `dim` is out of range).
    pub fn payload(&self) -> &[f64] {
        let dim = (self.dim as usize).min(MAX_DIM);
        &self.wave[..dim]
    }

    /// The payload kind, if known.
    pub fn payload_kind(&self) -> Option<PayloadKind> {
        PayloadKind::from_u16(self.kind)
    }

    /// Whether every check of [`validate_on_edge`](Self::validate_on_edge) passes, in one
    /// branch-free pass (`&`, not `&&`): every packet a receiver takes is checked, so the checks
    /// are on the path of every edge end at every step (5 % of a 1000-agent simulation's profile
    /// as a chain of early returns). The named checks run only when this says no, to find the
    /// reason, so a rejected packet gets the same [`PacketError`] as before.
    #[inline]
    fn well_formed_on_edge(&self, dim: usize, kind: PayloadKind, edge: u32) -> bool {
        let mut ok = (self.version == PACKET_VERSION)
            & (1..=MAX_DIM).contains(&dim)
            & (self.dim as usize == dim)
            & (self.kind == kind as u16)
            & (self.reserved == 0)
            & (self.edge == edge)
            // A range check is false for NaN, so it also rejects what is not finite.
            & (0.0..=MAX_TIME_S).contains(&self.t_send_s)
            & (0.0..=MAX_ENERGY_J).contains(&self.energy_sent_j);
        for (index, &value) in self.wave.iter().enumerate() {
            ok &= if index < dim {
                (-MAX_ABS_WAVE..=MAX_ABS_WAVE).contains(&value)
            } else {
                value == 0.0
            };
        }
        ok
    }

    /// Check every field for well-formedness; what [`WavePacket::decode`] applies.
    pub fn validate(&self) -> Result<(), PacketError> {
        if self.version != PACKET_VERSION {
            return Err(PacketError::WrongVersion { got: self.version });
        }
        if self.dim == 0 || self.dim as usize > MAX_DIM {
            return Err(PacketError::BadDimension { got: self.dim });
        }
        if self.payload_kind().is_none() {
            return Err(PacketError::UnknownKind { got: self.kind });
        }
        if self.reserved != 0 {
            return Err(PacketError::ReservedNonZero { got: self.reserved });
        }
        check_range("t_send_s", self.t_send_s, 0.0, MAX_TIME_S)?;
        check_range("energy_sent_j", self.energy_sent_j, 0.0, MAX_ENERGY_J)?;
        for (index, &value) in self.wave.iter().enumerate() {
            if index < self.dim as usize {
                check_range("wave", value, -MAX_ABS_WAVE, MAX_ABS_WAVE)?;
            } else if value != 0.0 {
                return Err(PacketError::NonZeroPadding { index, value });
            }
        }
        Ok(())
    }

    /// Validate and also require `dim == expected_dim` and `kind == expected_kind`.
    pub fn validate_for(
        &self,
        expected_dim: usize,
        expected_kind: PayloadKind,
    ) -> Result<(), PacketError> {
        self.validate()?;
        if self.dim as usize != expected_dim {
            return Err(PacketError::DimensionMismatch {
                got: self.dim,
                expected: expected_dim,
            });
        }
        let kind = self.payload_kind().unwrap_or(expected_kind);
        if kind != expected_kind {
            return Err(PacketError::KindMismatch {
                got: kind,
                expected: expected_kind,
            });
        }
        Ok(())
    }

    /// [`validate_for`](Self::validate_for) and also require `edge == expected_edge`: what an
    /// edge end applies to every packet it receives.
    #[inline]
    pub fn validate_on_edge(
        &self,
        expected_dim: usize,
        expected_kind: PayloadKind,
        expected_edge: u32,
    ) -> Result<(), PacketError> {
        if self.well_formed_on_edge(expected_dim, expected_kind, expected_edge) {
            return Ok(());
        }
        self.why_not_on_edge(expected_dim, expected_kind, expected_edge)
    }

    /// The first failed check of [`validate_on_edge`](Self::validate_on_edge), in its order.
    #[cold]
    #[inline(never)]
    fn why_not_on_edge(
        &self,
        expected_dim: usize,
        expected_kind: PayloadKind,
        expected_edge: u32,
    ) -> Result<(), PacketError> {
        self.validate_for(expected_dim, expected_kind)?;
        if self.edge != expected_edge {
            return Err(PacketError::WrongEdge {
                got: self.edge,
                expected: expected_edge,
            });
        }
        Ok(())
    }

    /// The 88-byte little-endian encoding.
    pub fn encode(&self) -> [u8; PACKET_SIZE] {
        let mut out = [0u8; PACKET_SIZE];
        out[0..2].copy_from_slice(&self.version.to_le_bytes());
        out[2..4].copy_from_slice(&self.dim.to_le_bytes());
        out[4..6].copy_from_slice(&self.kind.to_le_bytes());
        out[6..8].copy_from_slice(&self.reserved.to_le_bytes());
        out[8..12].copy_from_slice(&self.sender.to_le_bytes());
        out[12..16].copy_from_slice(&self.edge.to_le_bytes());
        out[16..24].copy_from_slice(&self.seq.to_le_bytes());
        out[24..32].copy_from_slice(&self.t_send_s.to_le_bytes());
        for (k, w) in self.wave.iter().enumerate() {
            out[32 + 8 * k..40 + 8 * k].copy_from_slice(&w.to_le_bytes());
        }
        out[80..88].copy_from_slice(&self.energy_sent_j.to_le_bytes());
        out
    }

    /// Decode and validate; never panics on any input.
    pub fn decode(bytes: &[u8]) -> Result<Self, PacketError> {
        let bytes: &[u8; PACKET_SIZE] = bytes
            .try_into()
            .map_err(|_| PacketError::WrongSize { got: bytes.len() })?;
        let u16_at = |o: usize| u16::from_le_bytes([bytes[o], bytes[o + 1]]);
        let u32_at =
            |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
        let u64_at = |o: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[o..o + 8]);
            u64::from_le_bytes(b)
        };
        let f64_at = |o: usize| f64::from_bits(u64_at(o));
        let mut wave = [0.0; MAX_DIM];
        for (k, w) in wave.iter_mut().enumerate() {
            *w = f64_at(32 + 8 * k);
        }
        let packet = Self {
            version: u16_at(0),
            dim: u16_at(2),
            kind: u16_at(4),
            reserved: u16_at(6),
            sender: u32_at(8),
            edge: u32_at(12),
            seq: u64_at(16),
            t_send_s: f64_at(24),
            wave,
            energy_sent_j: f64_at(80),
        };
        packet.validate()?;
        Ok(packet)
    }
}

fn check_range(field: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), PacketError> {
    if !value.is_finite() {
        return Err(PacketError::NonFinite { field, value });
    }
    if value < lo || value > hi {
        return Err(PacketError::OutOfRange { field, value });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample() -> WavePacket {
        WavePacket::new(PayloadKind::Wave, 3, 7, 42, 1.25, &[0.5, -2.0], 3.5)
    }

    #[test]
    fn round_trip() {
        let p = sample();
        assert_eq!(WavePacket::decode(&p.encode()), Ok(p));
    }

    #[test]
    fn rejects_each_bad_field() {
        let good = sample();
        let mut bad = good;
        bad.version = 9;
        assert_eq!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::WrongVersion { got: 9 })
        );
        let mut bad = good;
        bad.dim = 7;
        assert_eq!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::BadDimension { got: 7 })
        );
        let mut bad = good;
        bad.kind = 0;
        assert_eq!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::UnknownKind { got: 0 })
        );
        let mut bad = good;
        bad.wave[1] = f64::NAN;
        assert!(matches!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::NonFinite { field: "wave", .. })
        ));
        let mut bad = good;
        bad.wave[0] = 1e300;
        assert!(matches!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::OutOfRange { field: "wave", .. })
        ));
        let mut bad = good;
        bad.wave[4] = 1.0;
        assert!(matches!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::NonZeroPadding { index: 4, .. })
        ));
        let mut bad = good;
        bad.energy_sent_j = -1.0;
        assert!(matches!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::OutOfRange {
                field: "energy_sent_j",
                ..
            })
        ));
        let mut bad = good;
        bad.t_send_s = f64::INFINITY;
        assert!(matches!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::NonFinite {
                field: "t_send_s",
                ..
            })
        ));
        let mut bad = good;
        bad.reserved = 1;
        assert_eq!(
            WavePacket::decode(&bad.encode()),
            Err(PacketError::ReservedNonZero { got: 1 })
        );
        assert_eq!(
            WavePacket::decode(&good.encode()[..87]),
            Err(PacketError::WrongSize { got: 87 })
        );
        assert_eq!(
            good.validate_for(3, PayloadKind::Wave),
            Err(PacketError::DimensionMismatch {
                got: 2,
                expected: 3
            })
        );
        assert_eq!(
            good.validate_for(2, PayloadKind::Coordinates),
            Err(PacketError::KindMismatch {
                got: PayloadKind::Wave,
                expected: PayloadKind::Coordinates
            })
        );
    }

    #[test]
    fn fuzz_seeds_stay_meaningful() {
        let ok =
            WavePacket::decode(include_bytes!("../fuzz/seeds/decode_packet/valid-2d.bin")).unwrap();
        assert_eq!((ok.dim, ok.seq, ok.payload()), (2, 5, &[0.3, -0.2][..]));
        let z = WavePacket::decode(include_bytes!(
            "../fuzz/seeds/decode_packet/valid-6d-coords.bin"
        ))
        .unwrap();
        assert_eq!(z.payload_kind(), Some(PayloadKind::Coordinates));
        assert_eq!(
            WavePacket::decode(include_bytes!(
                "../fuzz/seeds/decode_packet/bad-version.bin"
            )),
            Err(PacketError::WrongVersion { got: 2 })
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn decode_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..120)) {
            let _ = WavePacket::decode(&bytes);
        }

        /// The branch-free check and the named checks agree on every packet: the same `Ok`, the
        /// same first error.
        #[test]
        fn the_fast_check_agrees_with_the_named_checks(
            version in 0u16..=2,
            dim in 0u16..=7,
            kind in 0u16..=3,
            edge in 0u32..=2,
            filled in 0usize..=6,
            expected_dim in 0usize..=7,
            expected_edge in 0u32..=2,
            wave_kind in any::<bool>(),
        ) {
            // Mostly plausible headers and payloads, so that both outcomes are common.
            let mut p = WavePacket::new(PayloadKind::Wave, 0, edge, 0, 1.5, &[0.0], 0.25);
            p.version = version;
            p.dim = dim;
            p.kind = kind;
            for k in 0..filled {
                p.wave[k] = 0.5 - k as f64;
            }
            let want = if wave_kind { PayloadKind::Wave } else { PayloadKind::Coordinates };
            // Compared as text: a NaN field in an error is not equal to itself.
            let both = |q: &WavePacket| {
                (
                    format!("{:?}", q.validate_on_edge(expected_dim, want, expected_edge)),
                    format!("{:?}", q.why_not_on_edge(expected_dim, want, expected_edge)),
                )
            };
            let (fast, named) = both(&p);
                prop_assert_eq!(fast, named);
            // And with a field out of range or not finite.
            for bad in [f64::NAN, -1.0, 2e12] {
                let mut q = p;
                q.energy_sent_j = bad;
                let (fast, named) = both(&q);
                prop_assert_eq!(fast, named);
                let mut q = p;
                q.wave[filled.min(MAX_DIM - 1)] = bad;
                let (fast, named) = both(&q);
                prop_assert_eq!(fast, named);
            }
        }

        #[test]
        fn decoded_packets_are_valid(mut bytes in proptest::collection::vec(any::<u8>(), PACKET_SIZE..=PACKET_SIZE), dim in 1u16..=6) {
            // Force a plausible header so the body checks are exercised too.
            bytes[0..2].copy_from_slice(&PACKET_VERSION.to_le_bytes());
            bytes[2..4].copy_from_slice(&dim.to_le_bytes());
            bytes[4..6].copy_from_slice(&1u16.to_le_bytes());
            bytes[6..8].copy_from_slice(&0u16.to_le_bytes());
            if let Ok(p) = WavePacket::decode(&bytes) {
                prop_assert!(p.validate().is_ok());
                prop_assert!(p.payload().iter().all(|w| w.is_finite() && w.abs() <= MAX_ABS_WAVE));
            }
        }
    }
}
