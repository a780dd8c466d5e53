//! Channel energy accounting (docs/algorithms.md 1.3, discrete form) and the per-link ledger of the
//! run summary.

use crate::link::LinkStats;

/// Channel storage of one edge: `E_ch(k) = sum over both sides and samples of Ts P_in`, with
/// `P_in = 1/2 (|s_out|^2 - |s_hat_in|^2)` the power each side pushes into the channel (W).
/// The channel starts empty; passivity means `E_ch(k) >= 0` at every sample.
///
/// Record each side's step as it happens, in any order: a side's `s_hat_in` comes from samples
/// the other side already recorded, so a passive channel is non-negative after every record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelLedger {
    energy_j: f64,
    min_energy_j: f64,
    records: u64,
}

impl Default for ChannelLedger {
    fn default() -> Self {
        Self::new()
    }
}

impl ChannelLedger {
    /// An empty channel.
    pub fn new() -> Self {
        Self {
            energy_j: 0.0,
            min_energy_j: 0.0,
            records: 0,
        }
    }

    /// Add one side's sample: power into the channel `power_in_w` (W) held for `ts_s` (s).
    pub fn record(&mut self, ts_s: f64, power_in_w: f64) {
        self.add(ts_s * power_in_w);
    }

    /// Add the energy one step put into the channel (J): the sum of
    /// [`EdgeStep::energy_in_j`](crate::EdgeStep::energy_in_j) over the ends that sampled,
    /// each with its own period (an end at 100 Hz beside one at 1 kHz adds `10 ms P_in` at its
    /// own steps, nothing in between).
    pub fn add(&mut self, energy_j: f64) {
        self.energy_j += energy_j;
        self.min_energy_j = self.min_energy_j.min(self.energy_j);
        self.records += 1;
    }

    /// `E_ch` now (J).
    pub fn energy_j(&self) -> f64 {
        self.energy_j
    }

    /// The smallest `E_ch` seen so far (J; 0 for an empty record).
    pub fn min_energy_j(&self) -> f64 {
        self.min_energy_j
    }

    /// How many side-samples were recorded.
    pub fn records(&self) -> u64 {
        self.records
    }
}

/// What one edge end counts, for the ledger of its incoming link (the receiving half) and of its
/// outgoing link (the sending half). Energies are wave energies (J).
///
/// Two levels: packets (what the link carries, `Ts_net/2 |s|^2` per packet) and the port (what
/// the end applies or emits per control step, `Ts/2 |s|^2`). They differ only inside an
/// unfinished rate-transition block (docs/algorithms.md 2.3): waves emitted but not yet packed
/// into a packet, or a packet drawn at the block start whose energy is released over the block.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EndCounters {
    /// Packets handed to this end (valid or not).
    pub packets_received: u64,
    /// Packets whose payload was used.
    pub packets_used: u64,
    /// Valid packets not used: stale, duplicate or superseded.
    pub packets_late: u64,
    /// Packets that failed validation.
    pub packets_rejected: u64,
    /// Valid packets buffered now, neither used nor dropped yet (playout buffer, pending sample).
    pub packets_waiting: u64,
    /// Packets the link handed over that this end's transport dropped before the end saw them
    /// (a full receive queue between processes; always 0 in `coop sim` and in lock-step). The
    /// ledger counts them lost.
    #[serde(default)]
    pub packets_dropped: u64,
    /// Energy drawn from the channel, packet level: `Ts_net/2 |s_hat|^2` per network sample (J).
    pub energy_drawn_j: f64,
    /// Energy released at the port: `Ts/2 |s_hat|^2` per control step (J).
    pub energy_released_j: f64,
    /// Packets sent.
    pub packets_sent: u64,
    /// Energy of the packets sent (J).
    pub energy_sent_j: f64,
    /// Energy emitted at the port: `Ts/2 |s_out|^2` per control step (J).
    pub energy_emitted_j: f64,
    /// Loop samples (scaled coupling) with more than one solution, and which piece of the
    /// profile the one taken was on (docs/algorithms.md 1.2).
    #[serde(default)]
    pub loop_multiple: u64,
    #[serde(default)]
    pub loop_taken: [u64; 3],
}

impl EndCounters {
    /// `received - used - late - rejected - waiting`: 0 when the end lost track of no packet.
    pub fn packets_unaccounted(&self) -> i64 {
        self.packets_received as i64
            - (self.packets_used + self.packets_late + self.packets_rejected + self.packets_waiting)
                as i64
    }
}

/// One directed link's line in the run summary (`"links": [...]`), merged from the link's own
/// counters, the sending end's and the receiving end's. Energies are wave energies (J).
///
/// Two identities hold at the end of every run (docs/algorithms.md 1.3):
///
/// ```text
/// packets:  sent + duplicated = delivered + lost + late + rejected + in_flight   (packets_unaccounted = 0)
/// energy:   in = out + lost + in_transit + held_back                            (energy_unaccounted_j ~ 0)
/// ```
///
/// and for each edge `E_ch = (in - out)(a -> b) + (in - out)(b -> a)`, the channel energy of the
/// summary's edge, to rounding.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LinkLedger {
    pub from: String,
    pub to: String,
    pub packets_sent: u64,
    /// Dropped by the loss model or a full buffer.
    pub packets_lost: u64,
    /// Arrived but not used: stale (seq not newer than the last used) or superseded in the same step.
    pub packets_late: u64,
    /// Failed validation at the receiver (malformed, wrong edge/dimension/kind).
    pub packets_rejected: u64,
    /// Copies created by the duplication model.
    pub packets_duplicated: u64,
    /// Used by the receiver.
    pub packets_delivered: u64,
    /// At the end: on the way to the link, in the link, on the way from it to the receiver, or
    /// buffered at the receiver.
    pub packets_in_flight: u64,
    /// `sent + duplicated - (delivered + lost + late + rejected + in_flight)`: 0 when every
    /// packet is accounted for. Negative: the receiver counted packets the link never sent.
    pub packets_unaccounted: i64,
    /// Energy the sender emitted into the link at its port, `Ts/2 |s_out|^2` per step (J).
    pub energy_in_j: f64,
    /// Energy the receiver released at its port, `Ts/2 |s_hat|^2` per step (J).
    pub energy_out_j: f64,
    /// Energy of lost packets (J).
    pub energy_lost_j: f64,
    /// Energy between the ports at the end: emitted but not yet packed (the sender's open
    /// rate-transition block), in packets in flight (to, in and from the link), and drawn but
    /// not yet released (the receiver's open block) (J).
    pub energy_in_transit_j: f64,
    /// Energy that arrived but was not drawn: delivered - drawn (J). Negative when the
    /// receiver drew on energy that was sent but not delivered (lost or still in flight): the
    /// energy budget may, since it never draws more than was sent (`E_out <= E_in`); a
    /// non-passive strategy (HLS) draws more than was sent.
    pub energy_held_back_j: f64,
    /// `in - out - lost - in_transit - held_back` (J): rounding only, unless the sender's
    /// packets and the link disagree about a packet's energy.
    pub energy_unaccounted_j: f64,
}

impl LinkLedger {
    /// Merge a link's counters with its sending end's and receiving end's (build at the end of
    /// a run; allocates the names).
    pub fn from_parts(
        from: &str,
        to: &str,
        link: &LinkStats,
        sender: &EndCounters,
        receiver: &EndCounters,
    ) -> Self {
        // Packets between the processes at the end of a run: sent by the sender but not yet
        // taken by the link, or handed over by the link but not yet seen by the receiver (a
        // transport queue; always 0 in `coop sim` and in lock-step).
        let to_link = sender.packets_sent.saturating_sub(link.packets_sent);
        let from_link = link
            .packets_delivered
            .saturating_sub(receiver.packets_received + receiver.packets_dropped);
        let packets_lost = link.packets_lost + receiver.packets_dropped;
        let packets_in_flight =
            to_link + link.packets_in_flight + from_link + receiver.packets_waiting;
        let packets_sent = link.packets_sent + to_link;
        let accounted = receiver.packets_used
            + packets_lost
            + receiver.packets_late
            + receiver.packets_rejected
            + packets_in_flight;
        // The energy of packets the link has not taken yet is the sender's count minus the
        // link's; when the link took every packet the two must agree (energy_unaccounted_j).
        let energy_to_link_j = if to_link > 0 {
            sender.energy_sent_j - link.energy_sent_j
        } else {
            0.0
        };
        let energy_in_j = sender.energy_emitted_j;
        let energy_out_j = receiver.energy_released_j;
        let energy_in_transit_j = (sender.energy_emitted_j - sender.energy_sent_j)
            + energy_to_link_j
            + link.energy_in_transit_j()
            + (receiver.energy_drawn_j - receiver.energy_released_j);
        let energy_held_back_j = link.energy_delivered_j - receiver.energy_drawn_j;
        Self {
            from: from.to_owned(),
            to: to.to_owned(),
            packets_sent,
            packets_lost,
            packets_late: receiver.packets_late,
            packets_rejected: receiver.packets_rejected,
            packets_duplicated: link.packets_duplicated,
            packets_delivered: receiver.packets_used,
            packets_in_flight,
            packets_unaccounted: (packets_sent + link.packets_duplicated) as i64 - accounted as i64,
            energy_in_j,
            energy_out_j,
            energy_lost_j: link.energy_lost_j,
            energy_in_transit_j,
            energy_held_back_j,
            energy_unaccounted_j: energy_in_j
                - energy_out_j
                - link.energy_lost_j
                - energy_in_transit_j
                - energy_held_back_j,
        }
    }

    /// `energy_in - energy_out` (J): never negative on a passive link.
    pub fn stored_j(&self) -> f64 {
        self.energy_in_j - self.energy_out_j
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Between processes: packets the sender sent that the link has not taken, and packets the
    /// link handed over that the receiver has not read yet, are in flight; packets the receiver's
    /// transport dropped are lost. The packet identity holds either way.
    #[test]
    fn packets_between_processes_are_in_flight_and_dropped_ones_lost() {
        let link = LinkStats {
            packets_sent: 100,
            packets_lost: 5,
            packets_delivered: 93,
            packets_in_flight: 2,
            ..LinkStats::default()
        };
        let sender = EndCounters {
            packets_sent: 103,
            ..EndCounters::default()
        };
        let receiver = EndCounters {
            packets_received: 88,
            packets_used: 80,
            packets_late: 6,
            packets_rejected: 1,
            packets_waiting: 1,
            packets_dropped: 3,
            ..EndCounters::default()
        };
        let l = LinkLedger::from_parts("a", "b", &link, &sender, &receiver);
        assert_eq!(l.packets_sent, 103);
        assert_eq!(l.packets_lost, 8);
        // 3 not yet taken by the link, 2 in it, 2 not yet read, 1 buffered.
        assert_eq!(l.packets_in_flight, 8);
        assert_eq!(l.packets_unaccounted, 0, "{l:?}");
        // A receiver that lost track of a packet shows up.
        let worse = EndCounters {
            packets_used: 79,
            ..receiver
        };
        let l = LinkLedger::from_parts("a", "b", &link, &sender, &worse);
        assert_eq!(l.packets_unaccounted, 1);
    }
}
