//! One directed in-process link: delay, loss, reordering and duplication applied to packets, with an
//! in-flight queue bounded by the link's capacity: inline while packets leave in the order they
//! came, else a heap (`in_flight.rs`). The heap grows with the packets actually in
//! flight (a link of one period's delay holds one or two, not its capacity's worth), so once a
//! link has held its most packets nothing more is allocated; the generator of the loss,
//! reordering and duplication draws exists only on a link that draws.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::delay::DelayModel;
use crate::in_flight::{InFlight, InFlightQueue};
use crate::loss::LossModel;
use crate::packet::{PayloadKind, WavePacket};

/// A packet is due when `due_s <= t_now_s + DELIVERY_TOLERANCE_S`: absorbs the rounding of
/// `k Ts + Ts` against `(k + 1) Ts`.
pub const DELIVERY_TOLERANCE_S: f64 = 1e-9;

/// Default in-flight capacity: 1 s of delay at 4 kHz with duplication.
pub const DEFAULT_CAPACITY: usize = 8192;

/// Extra random delay added to some packets so that they overtake each other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reorder {
    /// Probability that a packet gets the extra delay.
    pub probability: f64,
    /// The extra delay is uniform in `[0, max_extra_s]`.
    pub max_extra_s: f64,
}

/// Sending some packets twice (the copy with extra delay).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Duplicate {
    /// Probability that a packet is duplicated.
    pub probability: f64,
    /// The copy's extra delay is uniform in `[0, max_extra_s]`.
    pub max_extra_s: f64,
}

/// Link-side counters and energies (J, wave energy `Ts/2 |s|^2` with `Ts` the period one packet
/// stands for, [`Link::with_packet_period`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinkStats {
    pub packets_sent: u64,
    /// Dropped by the loss model.
    pub packets_lost: u64,
    /// Dropped because the in-flight buffer was full (also counted in `packets_lost`).
    pub packets_overflow: u64,
    /// Extra copies created by duplication.
    pub packets_duplicated: u64,
    /// Packets handed to the receiver (copies included).
    pub packets_delivered: u64,
    /// Packets in the link now (copies included), counted as they enter and leave: with the
    /// counters above, `sent + duplicated = lost + delivered + in_flight` at every instant.
    #[serde(default)]
    pub packets_in_flight: u64,
    /// Energy of all sent packets (J).
    pub energy_sent_j: f64,
    /// Energy of lost packets (J).
    pub energy_lost_j: f64,
    /// Energy of delivered originals (J; copies carry no new energy).
    pub energy_delivered_j: f64,
}

impl LinkStats {
    /// Energy of originals still in flight: sent - lost - delivered (J).
    pub fn energy_in_transit_j(&self) -> f64 {
        self.energy_sent_j - self.energy_lost_j - self.energy_delivered_j
    }
}

/// One directed link `from -> to`. Fully determined by its models and seed.
///
/// `repr(C)`: the fields are laid out in the order written, those a send and a delivery read on
/// a link that is empty and draws nothing first (the generator's absence, the delay, the packet
/// period, the counters, the queue's length), up to [`Link::HOT_BYTES`]; then the packets kept
/// inline and what only a queued, drawn or dropped packet reads. A simulation of many links
/// prefetches only the first part ([`Link::prefetch`]): the whole link is about nine cache
/// lines, the first part three or four.
#[derive(Clone, Debug)]
#[repr(C)]
pub struct Link {
    /// Only on a link that draws (loss, reordering, duplication): boxed, it is most of a link's
    /// size and a lossless link never touches it.
    rng: Option<Box<ChaCha8Rng>>,
    delay: DelayModel,
    packet_period_s: f64,
    order: u64,
    stats: LinkStats,
    /// Inline while packets leave in the order they came (`in_flight.rs`), else a heap; its
    /// length first, its inline packets last.
    in_flight: InFlightQueue,
    capacity: usize,
    /// Slots the heap takes at the first packet it holds: what a constant delay can hold at the
    /// sender's period (`delay / period + 2`), else the whole capacity, so that the heap never
    /// grows while the run goes on. It doubles (up to `capacity`) if ever full.
    first_slots: usize,
    loss: LossModel,
    reorder: Option<Reorder>,
    duplicate: Option<Duplicate>,
    /// Seeds `rng` when a model that draws is added.
    seed: u64,
}

impl Link {
    /// Bytes of one packet slot of the in-flight buffer (allocated up to `capacity` times, as
    /// many as the link has held at once).
    pub const SLOT_BYTES: usize = std::mem::size_of::<InFlight>();

    /// A link with the given delay and loss models, seed (for loss, reordering and duplication
    /// draws; the delay model has its own), the sender's sample period (the period one packet
    /// stands for, for packet energies, s; see [`Link::with_packet_period`]) and an in-flight
    /// capacity (packets beyond it are dropped and counted as overflow).
    pub fn new(
        delay: DelayModel,
        loss: LossModel,
        seed: u64,
        sender_period_s: f64,
        capacity: usize,
    ) -> Self {
        let mut link = Self {
            delay,
            loss,
            reorder: None,
            duplicate: None,
            seed,
            rng: None,
            in_flight: InFlightQueue::new(),
            capacity: capacity.max(1),
            first_slots: capacity.max(1),
            order: 0,
            packet_period_s: sender_period_s,
            stats: LinkStats::default(),
        };
        if let DelayModel::Constant { delay_s } = link.delay {
            let slots = (delay_s / sender_period_s).ceil() + 2.0;
            if slots.is_finite() && slots < link.capacity as f64 {
                link.first_slots = slots as usize;
            }
        }
        if !matches!(link.loss, LossModel::None) {
            link.draws();
        }
        link
    }

    /// Takes the in-flight heap's whole capacity now, so that sending never allocates, however
    /// many packets arrive at once: for a real-time process (the network emulator), where the
    /// growth that suits a simulation of many links would be an allocation in its loop.
    pub fn preallocate(&mut self) {
        self.in_flight.reserve_total(self.capacity);
    }

    /// This link draws random numbers: its generator, from the seed (the same stream whenever
    /// it is made: nothing is drawn before).
    fn draws(&mut self) {
        if self.rng.is_none() {
            self.rng = Some(Box::new(ChaCha8Rng::seed_from_u64(self.seed)));
        }
    }

    /// The canonical "no delay" link (docs/scenarios.md): one control period `ts_s` of transport, so
    /// a packet sent at step k is delivered at step k + 1. Lossless.
    pub fn one_period(ts_s: f64) -> Self {
        Self::new(
            DelayModel::constant(ts_s),
            LossModel::None,
            0,
            ts_s,
            DEFAULT_CAPACITY.min(64),
        )
    }

    /// Add reordering (extra delay on some packets).
    pub fn with_reorder(mut self, reorder: Reorder) -> Self {
        self.reorder = Some(reorder);
        self.first_slots = self.capacity;
        self.draws();
        self
    }

    /// Add duplication.
    pub fn with_duplicate(mut self, duplicate: Duplicate) -> Self {
        self.duplicate = Some(duplicate);
        self.first_slots = self.capacity;
        self.draws();
        self
    }

    /// The period one packet's wave stands for (s): its energy is `Ts_net/2 |s|^2`. A sender
    /// with a rate transition (docs/algorithms.md 2.3) sends one packet per block of `n` control
    /// steps, so `Ts_net = n Ts`, not its control period `Ts`; charging packets with `Ts` made
    /// such a link's `energy_in` `n` times too small.
    pub fn with_packet_period(mut self, packet_period_s: f64) -> Self {
        self.packet_period_s = packet_period_s;
        self
    }

    /// The period one packet stands for (s).
    pub fn packet_period_s(&self) -> f64 {
        self.packet_period_s
    }

    /// The largest delay a packet sent on this link can get (s): the delay model's bound plus
    /// the reordering and duplication extras. A receiver that heard nothing for longer than
    /// this (plus a sender period) after the start knows the link is silent.
    pub fn max_delay_s(&self) -> f64 {
        let model = match &self.delay {
            DelayModel::Constant { delay_s } => *delay_s,
            DelayModel::RandomWalk(w) => w.t_max_s,
            DelayModel::Trace(t) => t.points().iter().map(|p| p.1).fold(0.0, f64::max),
        };
        model
            + self.reorder.map_or(0.0, |r| r.max_extra_s)
            + self.duplicate.map_or(0.0, |d| d.max_extra_s)
    }

    /// Counters and energies so far.
    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// Bytes from the start of a link that a send and a delivery on an empty link that draws
    /// nothing read (the layout is `repr(C)`, in field order): up to the queue's inline packets.
    pub const HOT_BYTES: usize =
        std::mem::offset_of!(Link, in_flight) + InFlightQueue::HEADER_BYTES;

    /// Hints that this link will be used soon ([`crate::prefetch`]): the fields a send and a
    /// delivery read ([`Link::HOT_BYTES`]). Not the packets it holds inline or its heap: a link
    /// of one period's delay hands each packet straight through
    /// ([`Link::send_then_deliver_due`]) and never touches them, and prefetching the whole link
    /// was twice the lines.
    #[inline]
    pub fn prefetch(&self) {
        crate::prefetch::prefetch(self, Self::HOT_BYTES);
    }

    /// Packets in flight now.
    pub fn in_flight(&self) -> usize {
        self.in_flight.len()
    }

    /// The delay a packet sent now would get (s), for recording.
    pub fn current_delay_s(&self) -> f64 {
        self.delay.last_delay_s()
    }

    /// The energy `packet` carries on this link (J): `Ts/2 |s|^2` at the edge's packet period for a
    /// wave, 0 for IDA-PBC coordinates.
    pub fn packet_energy_j(&self, packet: &WavePacket) -> f64 {
        // Only waves carry (virtual) energy; IDA-PBC coordinate packets count 0.
        if packet.payload_kind() == Some(PayloadKind::Wave) {
            0.5 * self.packet_period_s * packet.payload().iter().map(|w| w * w).sum::<f64>()
        } else {
            0.0
        }
    }

    /// `packets` the sender sent that never reached this link (a transport queue overflowed
    /// while a process was stopped), carrying `energy_j` in all: counted as sent and lost, so
    /// that the ledger still balances.
    pub fn record_lost_before_link(&mut self, packets: u64, energy_j: f64) {
        self.stats.packets_sent += packets;
        self.stats.packets_lost += packets;
        self.stats.energy_sent_j += energy_j;
        self.stats.energy_lost_j += energy_j;
    }

    /// Offer `packet` to the link at sender time `t_send_s` (s).
    pub fn send(&mut self, packet: &WavePacket, t_send_s: f64) {
        let energy_j = self.packet_energy_j(packet);
        self.stats.packets_sent += 1;
        self.stats.energy_sent_j += energy_j;
        let delay_s = self.delay.delay_at(t_send_s);
        let Some(rng) = self.rng.as_deref_mut() else {
            // Nothing that draws: no loss, reordering or duplication.
            self.push(t_send_s + delay_s, energy_j, false, packet);
            return;
        };
        if self.loss.drop(rng) {
            self.stats.packets_lost += 1;
            self.stats.energy_lost_j += energy_j;
            return;
        }
        let mut due_s = t_send_s + delay_s;
        if let Some(r) = self.reorder {
            if rng.random::<f64>() < r.probability {
                due_s += r.max_extra_s * rng.random::<f64>();
            }
        }
        if !self.push(due_s, energy_j, false, packet) {
            return;
        }
        if let Some(d) = self.duplicate {
            let rng = self.rng.as_deref_mut().expect("drawn from above");
            if rng.random::<f64>() < d.probability {
                let copy_due = due_s + d.max_extra_s * rng.random::<f64>();
                if self.push(copy_due, 0.0, true, packet) {
                    self.stats.packets_duplicated += 1;
                }
            }
        }
    }

    fn push(&mut self, due_s: f64, energy_j: f64, copy: bool, packet: &WavePacket) -> bool {
        if self.in_flight.len() >= self.capacity {
            if !copy {
                self.stats.packets_lost += 1;
                self.stats.packets_overflow += 1;
                self.stats.energy_lost_j += energy_j;
            }
            return false;
        }
        self.order += 1;
        self.stats.packets_in_flight += 1;
        let (first_slots, capacity) = (self.first_slots, self.capacity);
        let item = InFlight {
            due_s,
            order: self.order,
            energy_j,
            copy,
            packet: *packet,
        };
        // A full heap takes the first slots when empty, else doubles, never beyond the capacity.
        self.in_flight.push(item, |len| {
            let more = if len == 0 { first_slots } else { len };
            more.min(capacity - len)
        });
        true
    }

    /// Due time (s, on the sender's clock) of the packet [`Link::deliver_due`] would hand over
    /// first, or `None` when nothing is in flight. A real-time emulator sleeps until it.
    pub fn next_due(&self) -> Option<f64> {
        self.in_flight.peek().map(|top| top.due_s)
    }

    /// The packet [`Link::deliver_due`] would hand over first, with its due time (s).
    pub fn peek_next(&self) -> Option<(f64, &WavePacket)> {
        self.in_flight.peek().map(|top| (top.due_s, &top.packet))
    }

    /// [`Link::send`] of `packet` at `t_send_s`, then [`Link::deliver_due`] at `t_now_s`, with
    /// the same counts, energies and deliveries. When the link is empty and draws nothing (a
    /// constant delay, lossless: every link of a large simulation) and the packet is due by
    /// `t_now_s` (a delay of one period), it goes straight to `deliver` without being queued:
    /// the simulator's pass sends each peer's packet and delivers it at the next step in one
    /// go, and the copy into the queue and out again was a tenth of a 1000-agent ring's profile.
    #[inline]
    pub fn send_then_deliver_due(
        &mut self,
        packet: &WavePacket,
        t_send_s: f64,
        t_now_s: f64,
        deliver: impl FnMut(&WavePacket),
    ) -> usize {
        if self.rng.is_some() || self.in_flight.len() > 0 {
            self.send(packet, t_send_s);
            return self.deliver_due(t_now_s, deliver);
        }
        self.pass_through(packet, t_send_s, t_now_s, deliver)
    }

    /// [`Link::send_then_deliver_due`] on a link that is empty and draws nothing.
    #[inline]
    fn pass_through(
        &mut self,
        packet: &WavePacket,
        t_send_s: f64,
        t_now_s: f64,
        mut deliver: impl FnMut(&WavePacket),
    ) -> usize {
        // What `send` counts.
        let energy_j = self.packet_energy_j(packet);
        self.stats.packets_sent += 1;
        self.stats.energy_sent_j += energy_j;
        let due_s = t_send_s + self.delay.delay_at(t_send_s);
        // `deliver_due`'s test, negated as there (a NaN due time is due).
        if due_s > t_now_s + DELIVERY_TOLERANCE_S {
            // Not due yet: queued as `send` would (the queue is empty, so below capacity), and
            // nothing else is in flight to deliver.
            self.push(due_s, energy_j, false, packet);
            return 0;
        }
        // What `push` and then `deliver_due` count; `packets_in_flight` goes up and down by one.
        self.order += 1;
        self.stats.packets_delivered += 1;
        self.stats.energy_delivered_j += energy_j;
        deliver(packet);
        1
    }

    /// Hand every packet due by `t_now_s` to `deliver`, earliest first. Returns how many.
    pub fn deliver_due(&mut self, t_now_s: f64, mut deliver: impl FnMut(&WavePacket)) -> usize {
        let mut n = 0;
        while let Some(top) = self.in_flight.peek() {
            if top.due_s > t_now_s + DELIVERY_TOLERANCE_S {
                break;
            }
            let item = self.in_flight.pop().expect("peeked");
            self.stats.packets_delivered += 1;
            self.stats.packets_in_flight -= 1;
            if !item.copy {
                self.stats.energy_delivered_j += item.energy_j;
            }
            deliver(&item.packet);
            n += 1;
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn packet(seq: u64, t_send_s: f64) -> WavePacket {
        WavePacket::new(PayloadKind::Wave, 0, 0, seq, t_send_s, &[0.1, -0.2], 0.0)
    }

    #[test]
    fn next_due_is_the_earliest_in_flight_and_what_deliver_due_hands_over() {
        let ts = 1e-3;
        let mut link = Link::new(DelayModel::constant(0.02), LossModel::None, 7, ts, 64)
            .with_reorder(Reorder {
                probability: 0.5,
                max_extra_s: 0.01,
            });
        assert_eq!(link.next_due(), None);
        assert!(link.peek_next().is_none());
        for k in 0..40 {
            link.send(&packet(k, k as f64 * ts), k as f64 * ts);
        }
        let mut last = f64::NEG_INFINITY;
        while let Some(due) = link.next_due() {
            let (peek_due, p) = link.peek_next().expect("in flight");
            assert_eq!(peek_due, due);
            // Due = send time + 20 ms + the reordering extra.
            assert!(due >= p.t_send_s + 0.02 - 1e-12 && due <= p.t_send_s + 0.03 + 1e-12);
            assert!(due >= last, "due times come out in order");
            last = due;
            let expected_seq = p.seq;
            // Nothing is due just before it; at it, exactly the peeked packet (and ties) go.
            assert_eq!(link.deliver_due(due - 1e-6, |_| {}), 0);
            let mut got = Vec::new();
            link.deliver_due(due, |q| got.push(q.seq));
            assert_eq!(got.first(), Some(&expected_seq));
        }
        assert_eq!(link.in_flight(), 0);
        assert_eq!(link.stats().packets_delivered, 40);
    }

    #[test]
    fn in_flight_count_balances_under_loss_duplication_and_overflow() {
        let ts = 1e-3;
        let mut link = Link::new(
            DelayModel::constant(0.01),
            LossModel::Bernoulli { p: 0.3 },
            3,
            ts,
            12,
        )
        .with_duplicate(Duplicate {
            probability: 0.5,
            max_extra_s: 0.005,
        });
        for k in 0..200u64 {
            let t = k as f64 * ts;
            link.send(&packet(k, t), t);
            link.deliver_due(t - 0.004, |_| {});
            let s = link.stats();
            assert_eq!(s.packets_in_flight, link.in_flight() as u64);
            assert_eq!(
                s.packets_sent + s.packets_duplicated,
                s.packets_lost + s.packets_delivered + s.packets_in_flight
            );
        }
        assert!(link.stats().packets_overflow > 0 && link.stats().packets_duplicated > 0);
    }

    /// Sending and delivering in one call counts, charges and hands over what `send` then
    /// `deliver_due` do, on links that pass packets through and on links that queue them.
    #[test]
    fn send_then_deliver_due_is_send_and_deliver_due() {
        let ts = 1e-3;
        let make = || {
            [
                Link::one_period(ts),
                Link::new(DelayModel::constant(3.5e-3), LossModel::None, 1, ts, 64),
                Link::new(
                    DelayModel::constant(ts),
                    LossModel::Bernoulli { p: 0.2 },
                    5,
                    ts,
                    64,
                ),
                Link::one_period(ts).with_reorder(Reorder {
                    probability: 0.3,
                    max_extra_s: 4e-3,
                }),
            ]
        };
        let wave = |seq: u64, t: f64| {
            WavePacket::new(
                PayloadKind::Wave,
                0,
                0,
                seq,
                t,
                &[0.1 * seq as f64, -0.2],
                0.0,
            )
        };
        for (mut a, mut b) in make().into_iter().zip(make()) {
            let (mut got_a, mut got_b) = (Vec::new(), Vec::new());
            for k in 1..300u64 {
                let (t_before, t) = ((k - 1) as f64 * ts, k as f64 * ts);
                let p = wave(k, t_before);
                // Now and then nothing to send, as a slower sender between its steps.
                if k % 7 == 0 {
                    a.deliver_due(t, |q| got_a.push(q.seq));
                    b.deliver_due(t, |q| got_b.push(q.seq));
                    continue;
                }
                a.send(&p, t_before);
                let na = a.deliver_due(t, |q| got_a.push(q.seq));
                let nb = b.send_then_deliver_due(&p, t_before, t, |q| got_b.push(q.seq));
                assert_eq!(na, nb);
            }
            assert_eq!(got_a, got_b);
            assert_eq!(a.stats(), b.stats());
            assert_eq!(a.in_flight(), b.in_flight());
        }
    }

    #[test]
    fn packets_are_charged_with_the_packet_period() {
        let mut link = Link::one_period(1e-3).with_packet_period(1e-2);
        link.send(&packet(0, 0.0), 0.0);
        // 1/2 * 10 ms * (0.1^2 + 0.2^2)
        assert!((link.stats().energy_sent_j - 0.5 * 1e-2 * 0.05).abs() < 1e-18);
        assert_eq!(link.max_delay_s(), 1e-3);
    }
}
