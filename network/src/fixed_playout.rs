//! Fixed playout delay: each sample is used at `t_send + delay_s` (the receiver's clock must
//! match the sender's: true in the simulator and the network emulator). A time-varying transport
//! delay below `delay_s` then looks like the constant delay `delay_s` to the scattering
//! transformation, which is lossless and needs no reconstruction (docs/algorithms.md 1.3); only
//! lost packets and delays beyond `delay_s` leave gaps.
//!
//! Each sample is used at most once and only if newer than every sample used before, so the
//! passivity arguments of zero fill and the energy budget hold unchanged.

use crate::playout::Sample;

/// Tolerance when comparing a due time with the clock (s), as in [`crate::link`].
const DUE_TOLERANCE_S: f64 = 1e-9;

/// A ring of arrived samples indexed by sequence number (allocated once).
#[derive(Clone, Debug)]
pub struct FixedPlayout {
    delay_s: f64,
    ring: Vec<Option<Sample>>,
    mask: u64,
    /// Next sequence number that may still be used.
    cursor: Option<u64>,
    newest: Option<u64>,
    last_seq: Option<u64>,
    /// Samples in the ring (for the ledger: buffered, neither used nor dropped).
    held: u64,
}

impl FixedPlayout {
    /// Playout delay `delay_s` (s) for a sender with network period `sender_period_s` (s): the
    /// ring holds twice the samples in flight over `delay_s`, rounded up to a power of two.
    pub fn new(delay_s: f64, sender_period_s: f64) -> Self {
        let cap = Self::slots(delay_s, sender_period_s) as usize;
        Self {
            delay_s,
            ring: vec![None; cap],
            mask: cap as u64 - 1,
            cursor: None,
            newest: None,
            last_seq: None,
            held: 0,
        }
    }

    /// Samples buffered now: arrived, neither used nor dropped yet.
    pub fn waiting(&self) -> u64 {
        self.held
    }

    /// Bytes of one slot of the ring.
    pub const SLOT_BYTES: usize = std::mem::size_of::<Option<Sample>>();

    /// Slots of the ring [`Self::new`] allocates: twice the samples in flight over `delay_s`,
    /// plus 16, rounded up to a power of two (in f64, so that the caller can bound it first).
    pub fn slots(delay_s: f64, sender_period_s: f64) -> f64 {
        let samples = (2.0 * delay_s / sender_period_s).ceil().max(0.0) + 16.0;
        if samples < (1u64 << 52) as f64 {
            (samples as u64).next_power_of_two() as f64
        } else {
            samples
        }
    }

    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// Slots of this ring.
    pub fn slots_allocated(&self) -> usize {
        self.ring.len()
    }

    /// Sequence number of the last sample handed out.
    pub fn last_seq(&self) -> Option<u64> {
        self.last_seq
    }

    /// Offer an arrived sample; returns how many samples became unusable (0 or 1).
    pub fn offer(&mut self, sample: Sample) -> u64 {
        if self.last_seq.is_some_and(|last| sample.seq <= last) {
            return 1; // stale
        }
        let cap = self.mask + 1;
        if self.newest.is_some_and(|n| sample.seq + cap <= n) {
            return 1; // far too old for the ring
        }
        if self.last_seq.is_none() {
            self.cursor = Some(self.cursor.map_or(sample.seq, |c| c.min(sample.seq)));
        }
        let slot = &mut self.ring[(sample.seq & self.mask) as usize];
        let dropped = match slot {
            Some(held) if held.seq >= sample.seq => return 1, // duplicate or older
            Some(_) => 1,                                     // overwrites a much older one
            None => {
                self.held += 1;
                0
            }
        };
        *slot = Some(sample);
        self.newest = Some(self.newest.map_or(sample.seq, |n| n.max(sample.seq)));
        dropped
    }

    /// The newest sample due by `t_now_s`, if any, and how many older due ones were dropped.
    pub fn take(&mut self, t_now_s: f64) -> (Option<Sample>, u64) {
        let (Some(mut seq), Some(newest)) = (self.cursor, self.newest) else {
            return (None, 0);
        };
        let mut best: Option<Sample> = None;
        let mut dropped = 0;
        while seq <= newest {
            let idx = (seq & self.mask) as usize;
            match self.ring[idx] {
                Some(s) if s.seq == seq => {
                    if s.t_send_s + self.delay_s > t_now_s + DUE_TOLERANCE_S {
                        break; // later samples were sent later: none is due
                    }
                    if best.is_some() {
                        dropped += 1;
                    }
                    best = Some(s);
                    self.ring[idx] = None;
                    self.held -= 1;
                }
                _ => {} // lost or not yet arrived
            }
            seq += 1;
        }
        if let Some(s) = best {
            self.last_seq = Some(s.seq);
            self.cursor = Some(s.seq + 1);
        }
        (best, dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packet::MAX_DIM;

    fn s(seq: u64, t: f64) -> Sample {
        Sample {
            seq,
            t_send_s: t,
            wave: [seq as f64; MAX_DIM],
            energy_sent_j: seq as f64,
        }
    }

    #[test]
    fn plays_each_sample_at_send_time_plus_delay() {
        let ts = 0.01;
        let mut p = FixedPlayout::new(0.05, ts);
        // Jittery arrivals: all arrive before their playout time, in scrambled order.
        for seq in [2u64, 0, 1, 4, 3, 5] {
            assert_eq!(p.offer(s(seq, seq as f64 * ts)), 0);
        }
        assert_eq!(p.waiting(), 6);
        for k in 0..5 {
            assert_eq!(p.take(k as f64 * ts).0, None, "tick {k}");
        }
        for seq in 0..6u64 {
            let t = (seq + 5) as f64 * ts;
            assert_eq!(p.take(t), (Some(s(seq, seq as f64 * ts)), 0));
        }
        // Stale and duplicate refused; a late packet (beyond the playout delay) is used at
        // once, and older due ones are dropped.
        assert_eq!(p.offer(s(5, 0.05)), 1);
        assert_eq!(p.take(0.11), (None, 0)); // 6 lost
        p.offer(s(7, 0.07));
        p.offer(s(8, 0.08));
        assert_eq!(p.waiting(), 2);
        assert_eq!(p.take(0.2), (Some(s(8, 0.08)), 1));
        assert_eq!(p.waiting(), 0);
        assert_eq!(p.last_seq(), Some(8));
        assert_eq!(p.offer(s(7, 0.07)), 1);
    }
}
