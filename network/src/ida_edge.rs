//! One side of a cooperative IDA-PBC edge over the same links (paper eqs 19-20, 24): packets carry
//! the sender's cooperative coordinates `z_j` instead of a wave. Not passive under delay (the paper
//! says so, Section 4); this exists so both methods can be compared under the same network.

use coop_agents::potentials::EdgePotential;
use coop_agents::Vector;

use crate::ledger::EndCounters;
use crate::packet::{PayloadKind, WavePacket, MAX_DIM};
use crate::rpbc_edge::{EdgeConfigError, ReceiveStats};
use crate::side::Side;

/// What one control step of an IDA-PBC edge side produces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdaEdgeStep<const L: usize> {
    /// Cooperative force on the local agent, `-dV/de` with `e = z_i - z_j + z*_ij` (eq. 24; N or
    /// the agent's `z` units). Zero before the first arrival.
    pub force: Vector<L>,
    /// The remote coordinates in use (held on loss), `None` before the first arrival.
    pub z_remote: Option<Vector<L>>,
    /// Whether a new packet was used this step.
    pub fresh: bool,
    /// The packet carrying this side's `z_i`, to send now.
    pub packet: WavePacket,
}

/// One side of an IDA-PBC edge with potential `P` (`V(e)`, e.g. `Quadratic` with gain `A_ij`).
///
/// Per control step `k`: [`receive`](Self::receive) every arrived packet, then
/// [`step`](Self::step). Newest sequence number wins (docs/algorithms.md 2.1); on loss the last
/// sample is held.
#[derive(Clone, Debug)]
pub struct IdaEdgeSide<const L: usize, P: EdgePotential<L>> {
    side: Side,
    agent: u32,
    edge: u32,
    potential: P,
    z_star: Vector<L>,
    last_seq: Option<u64>,
    /// The newest valid packet not yet used: its sequence number and the `L` coordinates it
    /// carries (not the wire's `MAX_DIM`: an end is stepped every period, and at many edges its
    /// bytes are cache lines).
    pending: Option<(u64, Vector<L>)>,
    z_remote: Option<Vector<L>>,
    stats: ReceiveStats,
    packets_sent: u64,
}

impl<const L: usize, P: EdgePotential<L>> IdaEdgeSide<L, P> {
    /// * `z_star_ij`: the edge's offset with `i` the lower id; this side uses
    ///   [`Side::orient`]`(z_star_ij)` so that consensus means `z_i - z_j + z*_ij = 0` (Problem 1).
    pub fn new(
        side: Side,
        agent: u32,
        edge: u32,
        potential: P,
        z_star_ij: &Vector<L>,
    ) -> Result<Self, EdgeConfigError> {
        if L == 0 || L > MAX_DIM {
            return Err(EdgeConfigError::Dimension(L));
        }
        if let Some((index, &value)) = z_star_ij.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EdgeConfigError::Offset { index, value });
        }
        Ok(Self {
            side,
            agent,
            edge,
            potential,
            z_star: side.orient(z_star_ij),
            last_seq: None,
            pending: None,
            z_remote: None,
            stats: ReceiveStats::default(),
            packets_sent: 0,
        })
    }

    pub fn side(&self) -> Side {
        self.side
    }
    /// Receive-side counters (energies stay 0: no waves).
    pub fn stats(&self) -> &ReceiveStats {
        &self.stats
    }

    /// Everything this end counts, for the link ledger (no waves: every energy is 0).
    pub fn counters(&self) -> EndCounters {
        EndCounters {
            packets_received: self.stats.packets_received,
            packets_used: self.stats.packets_used,
            packets_late: self.stats.packets_late,
            packets_rejected: self.stats.packets_rejected,
            packets_waiting: u64::from(self.pending.is_some()),
            packets_sent: self.packets_sent,
            ..EndCounters::default()
        }
    }

    /// Take one arrived packet (kind [`PayloadKind::Coordinates`]); invalid ones are counted.
    #[inline]
    pub fn receive(&mut self, packet: &WavePacket) {
        self.stats.packets_received += 1;
        let check = packet.validate_on_edge(L, PayloadKind::Coordinates, self.edge);
        if let Err(e) = check {
            self.stats.packets_rejected += 1;
            self.stats.rejected_by_reason[e.code()] += 1;
            return;
        }
        let newer_than_used = self.last_seq.is_none_or(|last| packet.seq > last);
        let newer_than_pending = self.pending.is_none_or(|(seq, _)| packet.seq > seq);
        if newer_than_used && newer_than_pending {
            if self.pending.is_some() {
                self.stats.packets_late += 1;
            }
            self.pending = Some((packet.seq, Vector::<L>::from_fn(|c, _| packet.wave[c])));
        } else {
            self.stats.packets_late += 1;
        }
    }

    /// Control step `k` at time `t_s` (s) with local coordinates `z_i`. Inlined: a simulator
    /// steps many of these per period, and the step returned through memory and read back at
    /// once stalled the load (8 % of a 1000-agent ring's profile in the caller).
    #[inline]
    pub fn step(&mut self, k: u64, t_s: f64, z_i: &Vector<L>) -> IdaEdgeStep<L> {
        let fresh = if let Some((seq, z)) = self.pending.take() {
            self.last_seq = Some(seq);
            self.stats.packets_used += 1;
            self.z_remote = Some(z);
            true
        } else {
            self.stats.samples_reconstructed += 1;
            false
        };
        let force = match &self.z_remote {
            Some(z_j) => -self.potential.gradient(&(z_i - z_j + self.z_star)),
            None => Vector::<L>::zeros(),
        };
        let force = if force.iter().all(|v| v.is_finite()) {
            force
        } else {
            Vector::<L>::zeros()
        };
        let payload = if z_i.iter().all(|v| v.is_finite()) {
            *z_i
        } else {
            Vector::<L>::zeros()
        };
        self.packets_sent += 1;
        IdaEdgeStep {
            force,
            z_remote: self.z_remote,
            fresh,
            packet: WavePacket::new(
                PayloadKind::Coordinates,
                self.agent,
                self.edge,
                k,
                t_s.max(0.0),
                payload.as_slice(),
                0.0,
            ),
        }
    }
}
