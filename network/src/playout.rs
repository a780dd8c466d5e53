//! Which arrived packet an edge side uses at a network tick (docs/algorithms.md 2.1), with an optional
//! playout (jitter) buffer.
//!
//! * `depth = 0` (default, 2.1): of the packets newer than the last used one, the newest wins;
//!   the others are discarded.
//! * `depth = D > 0`: packets are played **in sequence order**, each at most once. A missing
//!   sequence number is waited for while at most `D` newer packets are queued; beyond that the
//!   hole is skipped and the oldest queued ones are dropped so that at most `D` stay queued. This
//!   absorbs delay jitter of up to `D` samples (gap-then-bunch pairs) with no reconstruction,
//!   at the price of up to `D` samples of extra latency.
//!
//! Either way every packet is used at most once and only if newer than everything used before, so
//! the passivity arguments of zero fill and the energy budget hold unchanged.
//!
//! A sample is also used only at a tick at or after the time it was sent (`t_send <= t_now`,
//! on the common time base). In the simulator and in lock-step this always holds; in real time a
//! receiver whose step runs late can find packets the sender stamped after that step. Using one
//! would move energy across steps that the discrete channel (docs/algorithms.md 1.3) has not
//! received yet, so it waits in the queue until the receiver's clock reaches its stamp.

use crate::packet::MAX_DIM;

/// Tolerance when comparing a send stamp with the receiver's clock (s), as in [`crate::link`].
pub(crate) const STAMP_TOLERANCE_S: f64 = crate::link::DELIVERY_TOLERANCE_S;

/// Largest playout depth.
pub const MAX_PLAYOUT_DEPTH: u32 = 15;
const SLOTS: usize = MAX_PLAYOUT_DEPTH as usize + 1;

/// One arrived sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub seq: u64,
    pub t_send_s: f64,
    pub wave: [f64; MAX_DIM],
    /// The sender's cumulative sent energy with this packet (J).
    pub energy_sent_j: f64,
}

/// Fixed-capacity queue of arrived, unused samples.
///
/// Which slots hold a sample is a bit mask, so that a step reads only the occupied slots (one
/// or two at depth 0) and never the whole queue: at many agents the queue's 16 slots were most
/// of the memory an edge side touched per step. The free slot taken is the lowest, as before.
/// The slots are boxed: at 1.1 KB they were three quarters of an r-PBC edge side, and inline
/// they made every edge end (the IDA-PBC ones too, sized for the larger variant) that large,
/// so a step over many ends touched each on a page of its own.
#[derive(Clone, Debug)]
pub struct Playout {
    depth: u32,
    /// Bit `i` set: `slots[i]` holds a queued sample.
    occupied: u32,
    slots: Box<[Sample; SLOTS]>,
    last_seq: Option<u64>,
}

const _: () = assert!(SLOTS <= 32, "the occupied mask has 32 bits");

/// The indices of the set bits of `mask`, lowest first.
fn bits(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        if mask == 0 {
            return None;
        }
        let i = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        Some(i)
    })
}

impl Playout {
    /// `depth` is clamped to [`MAX_PLAYOUT_DEPTH`].
    pub fn new(depth: u32) -> Self {
        Self {
            depth: depth.min(MAX_PLAYOUT_DEPTH),
            occupied: 0,
            slots: Box::new(
                [Sample {
                    seq: 0,
                    t_send_s: 0.0,
                    wave: [0.0; MAX_DIM],
                    energy_sent_j: 0.0,
                }; SLOTS],
            ),
            last_seq: None,
        }
    }

    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// Sequence number of the last sample handed out or dropped for latency.
    pub fn last_seq(&self) -> Option<u64> {
        self.last_seq
    }

    fn get(&self, i: usize) -> Option<&Sample> {
        (self.occupied & (1 << i) != 0).then(|| &self.slots[i])
    }

    fn put(&mut self, i: usize, sample: Sample) {
        self.slots[i] = sample;
        self.occupied |= 1 << i;
    }

    fn clear(&mut self, i: usize) {
        self.occupied &= !(1 << i);
    }

    fn oldest(&self) -> Option<usize> {
        bits(self.occupied).min_by_key(|&i| self.slots[i].seq)
    }

    /// Samples buffered now: arrived, neither used nor dropped yet.
    pub fn waiting(&self) -> u64 {
        u64::from(self.queued())
    }

    fn queued(&self) -> u32 {
        self.occupied.count_ones()
    }

    /// Whether `sample` may be used at a tick at `t_now_s` (s).
    fn due(sample: &Sample, t_now_s: f64) -> bool {
        sample.t_send_s <= t_now_s + STAMP_TOLERANCE_S
    }

    /// The newest queued sample that is due at `t_now_s`, if any.
    fn newest_due(&self, t_now_s: f64) -> Option<usize> {
        bits(self.occupied)
            .filter(|&i| Self::due(&self.slots[i], t_now_s))
            .max_by_key(|&i| self.slots[i].seq)
    }

    /// Offer an arrived sample, with `t_now_s` (s) the receiver's clock at its latest step;
    /// returns how many samples became unusable (the offered one if it is stale or a
    /// duplicate, or ones it displaced).
    ///
    /// A full queue of samples that are all stamped after `t_now_s` keeps the oldest ones: they
    /// are due first, so a receiver that runs behind its sender is never starved.
    pub fn offer(&mut self, sample: Sample, t_now_s: f64) -> u64 {
        if self.last_seq.is_some_and(|last| sample.seq <= last)
            || bits(self.occupied).any(|i| self.slots[i].seq == sample.seq)
        {
            return 1;
        }
        let mut displaced = 0;
        if self.depth == 0 && Self::due(&sample, t_now_s) {
            // Newest wins among the samples that are due: at most one of them stays queued.
            if let Some(i) = self.newest_due(t_now_s) {
                if self.slots[i].seq > sample.seq {
                    return 1;
                }
                self.clear(i);
                displaced = 1;
            }
        }
        let free = (!self.occupied).trailing_zeros() as usize;
        if free < SLOTS {
            self.put(free, sample);
            return displaced;
        }
        let i = self.oldest().expect("full queue");
        let oldest = self.slots[i];
        if Self::due(&oldest, t_now_s) && oldest.seq < sample.seq {
            // Full: drop the oldest of queue + offered.
            self.put(i, sample);
        }
        displaced + 1
    }

    /// The sample to use at the tick at `t_now_s` (s), if any, and how many queued samples
    /// were dropped. Samples stamped after `t_now_s` stay queued (see the module docs).
    pub fn take(&mut self, t_now_s: f64) -> (Option<Sample>, u64) {
        if self.depth == 0 {
            // Newest due sample wins; older due ones are superseded.
            let Some(i) = self.newest_due(t_now_s) else {
                return (None, 0);
            };
            let newest = self.slots[i];
            self.clear(i);
            let mut dropped = 0;
            for j in bits(self.occupied) {
                if self.slots[j].seq < newest.seq {
                    self.clear(j);
                    dropped += 1;
                }
            }
            self.last_seq = Some(newest.seq);
            return (Some(newest), dropped);
        }
        let Some(i) = self.oldest() else {
            return (None, 0);
        };
        let oldest = self.slots[i];
        if !Self::due(&oldest, t_now_s) {
            // Every queued sample is as new or newer (one sender stamps in sequence order).
            return (None, 0);
        }
        let in_order = self.last_seq.is_none_or(|last| oldest.seq == last + 1);
        if !in_order && self.queued() <= self.depth {
            return (None, 0); // wait for the hole to fill
        }
        self.clear(i);
        self.last_seq = Some(oldest.seq);
        let mut dropped = 0;
        // Bound the latency: at most `depth` due samples stay queued (ones not yet due wait).
        while self.queued() > self.depth {
            let j = self.oldest().expect("queued");
            if !self.get(j).is_some_and(|s| Self::due(s, t_now_s)) {
                break;
            }
            // Dropped samples count as consumed, so the next queued one is in order.
            self.last_seq = Some(self.slots[j].seq);
            self.clear(j);
            dropped += 1;
        }
        (Some(oldest), dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(seq: u64) -> Sample {
        Sample {
            seq,
            t_send_s: 0.0,
            wave: [seq as f64; MAX_DIM],
            energy_sent_j: seq as f64,
        }
    }

    #[test]
    fn depth_zero_is_newest_wins() {
        let mut p = Playout::new(0);
        assert_eq!(p.offer(s(3), 0.0), 0);
        assert_eq!(p.offer(s(5), 0.0), 1);
        assert_eq!(p.offer(s(4), 0.0), 1);
        assert_eq!(p.take(0.0), (Some(s(5)), 0));
        assert_eq!(p.offer(s(4), 0.0), 1); // stale
        assert_eq!(p.take(0.0), (None, 0));
    }

    #[test]
    fn a_sample_stamped_after_the_tick_waits_for_its_time() {
        for depth in [0, 2] {
            let mut p = Playout::new(depth);
            p.offer(
                Sample {
                    t_send_s: 0.005,
                    ..s(1)
                },
                0.0,
            );
            assert_eq!(p.take(0.004), (None, 0), "depth {depth}");
            assert_eq!(p.waiting(), 1);
            assert_eq!(p.take(0.005).0.map(|x| x.seq), Some(1), "depth {depth}");
        }
    }

    #[test]
    fn a_receiver_far_behind_keeps_the_oldest_waiting_samples() {
        let at = |seq: u64| Sample {
            t_send_s: seq as f64,
            ..s(seq)
        };
        for depth in [0, 2] {
            let mut p = Playout::new(depth);
            for seq in 10..10 + SLOTS as u64 {
                assert_eq!(p.offer(at(seq), 0.0), 0);
            }
            // Full of samples not yet due: the newest offered one is refused.
            assert_eq!(p.offer(at(100), 0.0), 1);
            assert_eq!(p.take(9.0), (None, 0));
            assert_eq!(p.take(10.5).0.map(|x| x.seq), Some(10), "depth {depth}");
        }
    }

    #[test]
    fn playout_plays_in_order_waits_for_holes_and_bounds_latency() {
        let mut p = Playout::new(2);
        p.offer(s(0), 0.0);
        assert_eq!(p.take(0.0).0, Some(s(0)));
        // 1 is late: 2 arrives first; wait (only 1 queued <= depth).
        p.offer(s(2), 0.0);
        assert_eq!(p.take(0.0), (None, 0));
        p.offer(s(1), 0.0);
        p.offer(s(3), 0.0);
        assert_eq!(p.take(0.0).0, Some(s(1)));
        assert_eq!(p.take(0.0).0, Some(s(2)));
        // Duplicate and stale are refused.
        assert_eq!(p.offer(s(3), 0.0), 1);
        assert_eq!(p.offer(s(2), 0.0), 1);
        // A hole that never fills: 4 lost; 5, 6, 7 queue up beyond depth -> skip.
        assert_eq!(p.take(0.0).0, Some(s(3)));
        p.offer(s(5), 0.0);
        p.offer(s(6), 0.0);
        assert_eq!(p.take(0.0), (None, 0));
        p.offer(s(7), 0.0);
        assert_eq!(p.take(0.0), (Some(s(5)), 0));
        // Too many queued: play the oldest, drop down to depth.
        for q in 8..12 {
            p.offer(s(q), 0.0);
        }
        assert_eq!(p.take(0.0), (Some(s(6)), 3));
        assert_eq!(p.take(0.0).0, Some(s(10)));
        assert_eq!(p.last_seq(), Some(10));
    }
}
