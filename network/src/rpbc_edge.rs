//! One side of an r-PBC edge: packet handling (docs/algorithms.md 2.1), reconstruction (2.2-2.4),
//! the scattering loop (1.2, eqs 25-26, 30-31), an optional energy-preserving rate transition
//! (2.3, last point) and per-side energy accounting.

use coop_agents::Vector;

use crate::delay_gain::DelayGain;
use crate::fixed_playout::FixedPlayout;
use crate::ledger::EndCounters;
use crate::packet::{PacketError, PayloadKind, WavePacket, MAX_DIM};
use crate::playout::{Playout, Sample, MAX_PLAYOUT_DEPTH, STAMP_TOLERANCE_S};
use crate::reconstruction::{Reconstruct, ReconstructInput, ReconstructionKind, Reconstructor};
use crate::scattering::{CouplingSolve, Scattering};
use crate::side::Side;

/// Why an edge side cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum EdgeConfigError {
    #[error("edge dimension L = {0} must be 1..={MAX_DIM}")]
    Dimension(usize),
    #[error("control period ts_s must be finite and > 0, got {0}")]
    Period(f64),
    #[error("steps_per_packet must be >= 1, got {0}")]
    StepsPerPacket(u32),
    #[error("playout delay must be finite and in [0, 60] s, got {0}")]
    PlayoutDelay(f64),
    #[error("playout depth must be <= {MAX_PLAYOUT_DEPTH}, got {0}")]
    PlayoutDepth(u32),
    #[error("r_star[{index}] must be finite, got {value}")]
    Offset { index: usize, value: f64 },
}

/// Receiving-side counters and energies of one edge side (J).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReceiveStats {
    /// Packets passed to `receive` (valid or not).
    pub packets_received: u64,
    /// Packets whose wave was used.
    pub packets_used: u64,
    /// Valid packets not used: stale, duplicate or superseded by a newer one.
    pub packets_late: u64,
    /// Packets that failed validation.
    pub packets_rejected: u64,
    /// Rejections per [`PacketError::code`].
    pub rejected_by_reason: [u64; PacketError::COUNT],
    /// Network samples with no new packet (reconstructed).
    pub samples_reconstructed: u64,
    /// `E_known`: the largest cumulative sent energy seen in a packet (J).
    pub energy_known_j: f64,
    /// `E_used = sum Ts/2 |s_hat|^2`, the energy drawn from the channel (J).
    pub energy_used_j: f64,
    /// Fresh waves the strategy did not use as received (energy budget clipping them).
    pub fresh_limited: u64,
    /// Steps whose local output `r_i` (or loop solution) was not finite: the force was set to 0.
    pub steps_nonfinite: u64,
    /// Steps where the coupling loop did not converge (waves still exact, force approximate).
    pub steps_not_converged: u64,
}

/// What one control step of an edge side produces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeStep<const L: usize> {
    /// Force on the local agent, `tau_jsi` (eq. 31): add it to `tau_c`.
    pub tau: Vector<L>,
    /// Virtual remote output `r_js` / `r_is`.
    pub r_virtual: Vector<L>,
    /// Wave sent this step (`s_ij^+` on side I, `s_ji^-` on side J).
    pub s_out: Vector<L>,
    /// Wave used this step (received or reconstructed).
    pub s_hat_in: Vector<L>,
    /// Power into the channel at this port, `1/2 (|s_out|^2 - |s_hat_in|^2) = -tau^T r_virtual` (W).
    pub power_in_w: f64,
    /// Energy into the channel this step, `Ts/2 |s_out|^2 - Ts/2 |s_hat_in|^2` with this side's
    /// control period `Ts` (J): what [`ChannelLedger::add`](crate::ChannelLedger::add) sums.
    pub energy_in_j: f64,
    /// Whether a new packet was used this step.
    pub fresh: bool,
    /// Whether the coupling loop converged (always for the quadratic coupling).
    pub converged: bool,
    /// The packet to send now (`None` inside a rate-transition block).
    pub packet: Option<WavePacket>,
}

/// One side of an r-PBC edge with coupling `P` (e.g. [`coop_agents::potentials::Quadratic`] or
/// [`crate::Coupling`]).
///
/// Per control step `k` (from 0, consecutive): call [`receive`](Self::receive) for every packet
/// that arrived since the previous step (any order, any number), then [`step`](Self::step).
/// Before the first arrival the received wave is zero; the loop then still gives a (damping)
/// force, which is passive since nothing is drawn from the channel.
#[derive(Clone, Debug)]
pub struct RpbcEdgeSide<const L: usize, P: CouplingSolve<L>> {
    side: Side,
    agent: u32,
    edge: u32,
    scattering: Scattering<L>,
    coupling: P,
    r_star: Vector<L>,
    ts_s: f64,
    steps_per_packet: u32,
    reconstruction: Reconstructor<L>,
    delay_gain: Option<DelayGain>,
    // Receive state (2.1).
    playout: Playout,
    // The time of the latest step (s), and the energy of packets stamped after it: `E_known`
    // takes a packet's energy only once this side's clock has reached its stamp (see
    // [`crate::playout`]), `(newest stamp, its cumulative energy)`.
    t_last_step_s: f64,
    known_pending: Option<(f64, f64)>,
    fixed_playout: Option<FixedPlayout>,
    stats: ReceiveStats,
    // The wave in use for the current rate-transition block.
    s_hat: Vector<L>,
    fresh_in_block: bool,
    // Outgoing block accumulators and the sender's cumulative energy (2.4).
    sum_out: Vector<L>,
    sum_sq_out: Vector<L>,
    energy_sent_j: f64,
    packets_sent: u64,
    // Port-level energies (docs/algorithms.md 1.3): emitted `Ts/2 |s_out|^2` and released
    // `Ts/2 |s_hat|^2` per control step.
    energy_emitted_j: f64,
    energy_released_j: f64,
    // Loop samples with several solutions, and the profile piece taken (scaled coupling).
    loop_multiple: u64,
    loop_taken: [u64; 3],
    warm_start: Option<Vector<L>>,
}

impl<const L: usize, P: CouplingSolve<L>> RpbcEdgeSide<L, P> {
    /// One edge side.
    /// * `side`: [`Side::of`]`(agent, other)`.
    /// * `agent`, `edge`: ids written into sent packets; received packets must carry this `edge`.
    /// * `r_star`: this side's offset `(lambda/2) z*_{self,other}`, e.g. [`Side::r_star`].
    /// * `ts_s`: this agent's control period (s); the network period is `ts_s` times
    ///   [`with_rate_transition`](Self::with_rate_transition)'s `steps_per_packet` (1 by default).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        side: Side,
        agent: u32,
        edge: u32,
        scattering: Scattering<L>,
        coupling: P,
        r_star: Vector<L>,
        ts_s: f64,
        reconstruction: ReconstructionKind,
    ) -> Result<Self, EdgeConfigError> {
        if L == 0 || L > MAX_DIM {
            return Err(EdgeConfigError::Dimension(L));
        }
        if !(ts_s.is_finite() && ts_s > 0.0) {
            return Err(EdgeConfigError::Period(ts_s));
        }
        if let Some((index, &value)) = r_star.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EdgeConfigError::Offset { index, value });
        }
        Ok(Self {
            side,
            agent,
            edge,
            scattering,
            coupling,
            r_star,
            ts_s,
            steps_per_packet: 1,
            reconstruction: Reconstructor::new(reconstruction),
            delay_gain: None,
            playout: Playout::new(0),
            t_last_step_s: f64::NEG_INFINITY,
            known_pending: None,
            fixed_playout: None,
            stats: ReceiveStats::default(),
            s_hat: Vector::<L>::zeros(),
            fresh_in_block: false,
            sum_out: Vector::<L>::zeros(),
            sum_sq_out: Vector::<L>::zeros(),
            energy_sent_j: 0.0,
            packets_sent: 0,
            energy_emitted_j: 0.0,
            energy_released_j: 0.0,
            loop_multiple: 0,
            loop_taken: [0; 3],
            warm_start: None,
        })
    }

    /// Run the network at `1/steps_per_packet` of the control rate without creating energy
    /// (docs/algorithms.md 2.3): the `n` outgoing waves of a block are sent as one packet with
    /// `s = sign(sum s) .* sqrt(sum s.^2 / n)` (same energy at the network period `n Ts`), and the
    /// wave received at a block start is used for all `n` steps (its energy spread over them).
    pub fn with_rate_transition(mut self, steps_per_packet: u32) -> Result<Self, EdgeConfigError> {
        if steps_per_packet == 0 {
            return Err(EdgeConfigError::StepsPerPacket(steps_per_packet));
        }
        self.steps_per_packet = steps_per_packet;
        Ok(self)
    }

    /// Use a playout (jitter) buffer of `depth` samples instead of "newest wins" (see
    /// [`crate::playout`]): absorbs delay jitter of up to `depth` network samples without
    /// reconstruction, adding at most that much latency. `depth <= MAX_PLAYOUT_DEPTH`.
    pub fn with_playout_depth(mut self, depth: u32) -> Result<Self, EdgeConfigError> {
        if depth > MAX_PLAYOUT_DEPTH {
            return Err(EdgeConfigError::PlayoutDepth(depth));
        }
        self.playout = Playout::new(depth);
        Ok(self)
    }

    /// Use each sample at `t_send + delay_s` (see [`crate::fixed_playout`]): a varying delay
    /// below `delay_s` becomes the constant `delay_s`, so no reconstruction is needed except for
    /// losses. Needs sender and receiver clocks on one time base. Replaces the playout depth.
    pub fn with_playout_delay(mut self, delay_s: f64) -> Result<Self, EdgeConfigError> {
        if !(delay_s.is_finite() && (0.0..=60.0).contains(&delay_s)) {
            return Err(EdgeConfigError::PlayoutDelay(delay_s));
        }
        self.fixed_playout = Some(FixedPlayout::new(delay_s, self.network_period_s()));
        Ok(self)
    }

    /// Apply the delay gain `sqrt(1 - dT/dt)` of paper Remark 1 (ref. 30) to fresh waves,
    /// estimated from the send stamps (see [`DelayGain`]).
    pub fn with_delay_gain(mut self, gain: DelayGain) -> Self {
        self.delay_gain = Some(gain);
        self
    }

    /// Apply a scenario's [`ReceiverConfig`](crate::ReceiverConfig): reconstruction strategy
    /// and delay gain.
    pub fn with_receiver_config(mut self, config: &crate::config::ReceiverConfig) -> Self {
        self.reconstruction = Reconstructor::new(config.reconstruction);
        self.delay_gain = config.delay_gain();
        self.playout = Playout::new(config.playout_depth);
        self.fixed_playout = config
            .playout_delay_s
            .map(|d| FixedPlayout::new(d, self.network_period_s()));
        self
    }

    pub fn side(&self) -> Side {
        self.side
    }
    pub fn scattering(&self) -> &Scattering<L> {
        &self.scattering
    }
    pub fn coupling(&self) -> &P {
        &self.coupling
    }
    pub fn reconstruction(&self) -> ReconstructionKind {
        self.reconstruction.kind()
    }
    /// Receive-side counters and energies.
    pub fn stats(&self) -> &ReceiveStats {
        &self.stats
    }
    /// Cumulative energy this side has sent, `sum Ts/2 |s_out|^2` (J).
    pub fn energy_sent_j(&self) -> f64 {
        self.energy_sent_j
    }
    /// Everything this end counts, for the link ledger (see [`EndCounters`]).
    pub fn counters(&self) -> EndCounters {
        let waiting = match &self.fixed_playout {
            Some(f) => f.waiting(),
            None => self.playout.waiting(),
        };
        EndCounters {
            packets_received: self.stats.packets_received,
            packets_used: self.stats.packets_used,
            packets_late: self.stats.packets_late,
            packets_rejected: self.stats.packets_rejected,
            packets_waiting: waiting,
            // Drops happen in a transport before the end, which only its owner can count.
            packets_dropped: 0,
            energy_drawn_j: self.stats.energy_used_j,
            energy_released_j: self.energy_released_j,
            packets_sent: self.packets_sent,
            energy_sent_j: self.energy_sent_j,
            energy_emitted_j: self.energy_emitted_j,
            loop_multiple: self.loop_multiple,
            loop_taken: self.loop_taken,
        }
    }
    /// The sequence number of the last packet used, if any.
    pub fn last_seq(&self) -> Option<u64> {
        match &self.fixed_playout {
            Some(f) => f.last_seq(),
            None => self.playout.last_seq(),
        }
    }
    /// The network sample period (s).
    pub fn network_period_s(&self) -> f64 {
        self.ts_s * self.steps_per_packet as f64
    }

    /// Take one arrived packet (2.1). Invalid packets are counted and ignored; every valid one
    /// may raise `E_known`; only a packet newer than everything used so far can be used, and of
    /// several the newest wins.
    pub fn receive(&mut self, packet: &WavePacket) {
        self.stats.packets_received += 1;
        let check = packet.validate_on_edge(L, PayloadKind::Wave, self.edge);
        if let Err(e) = check {
            self.stats.packets_rejected += 1;
            self.stats.rejected_by_reason[e.code()] += 1;
            return;
        }
        if packet.t_send_s <= self.t_last_step_s + STAMP_TOLERANCE_S {
            self.stats.energy_known_j = self.stats.energy_known_j.max(packet.energy_sent_j);
        } else if self
            .known_pending
            .is_none_or(|(_, e)| packet.energy_sent_j > e)
        {
            self.known_pending = Some((packet.t_send_s, packet.energy_sent_j));
        }
        let sample = Sample {
            seq: packet.seq,
            t_send_s: packet.t_send_s,
            wave: packet.wave,
            energy_sent_j: packet.energy_sent_j,
        };
        self.stats.packets_late += match self.fixed_playout.as_mut() {
            Some(f) => f.offer(sample),
            None => self.playout.offer(sample, self.t_last_step_s),
        };
    }

    /// Control step `k` at local time `t_s` (s) with local output `r_i` (eq. 28).
    pub fn step(&mut self, k: u64, t_s: f64, r_i: &Vector<L>) -> EdgeStep<L> {
        let n = self.steps_per_packet as u64;
        let phase = k % n;
        self.t_last_step_s = t_s;
        if let Some((t_send_s, energy_j)) = self.known_pending {
            if t_send_s <= t_s + STAMP_TOLERANCE_S {
                self.stats.energy_known_j = self.stats.energy_known_j.max(energy_j);
                self.known_pending = None;
            }
        }
        let ts_net = self.network_period_s();
        if phase == 0 {
            self.start_block(t_s, r_i, ts_net);
        }
        let solution = self.coupling.solve_loop(
            &self.scattering,
            self.side,
            &self.s_hat,
            r_i,
            &self.r_star,
            self.warm_start.as_ref(),
        );
        let finite = solution
            .tau
            .iter()
            .chain(solution.s_out.iter())
            .chain(solution.r_virtual.iter())
            .all(|v| v.is_finite());
        let solution = if finite {
            self.warm_start = Some(solution.r_hat);
            if !solution.converged {
                self.stats.steps_not_converged += 1;
            }
            solution
        } else {
            // Never a NaN into a torque: zero force, with the port still consistent with s_hat
            // (r from the wave, so the power identity and passivity hold).
            self.stats.steps_nonfinite += 1;
            self.warm_start = None;
            let tau = Vector::<L>::zeros();
            let r_virtual = self.scattering.virtual_output(self.side, &self.s_hat, &tau);
            crate::scattering::LoopSolution {
                tau,
                r_virtual,
                s_out: self.scattering.outgoing(self.side, &tau, &r_virtual),
                r_hat: r_virtual,
                iterations: 0,
                converged: false,
                solutions: 1,
                piece: None,
            }
        };
        if solution.solutions > 1 {
            self.loop_multiple += 1;
            if let Some(piece) = solution.piece {
                self.loop_taken[piece as usize] += 1;
            }
        }
        let s_out = solution.s_out;
        let power_in_w = 0.5 * (s_out.norm_squared() - self.s_hat.norm_squared());
        let emitted_j = 0.5 * self.ts_s * s_out.norm_squared();
        let released_j = 0.5 * self.ts_s * self.s_hat.norm_squared();
        self.energy_emitted_j += emitted_j;
        self.energy_released_j += released_j;
        self.sum_out += s_out;
        self.sum_sq_out += s_out.component_mul(&s_out);
        let packet = if phase == n - 1 {
            // Energy-preserving compression of the block: sum_m Ts/2 s_m^2 = n Ts/2 s_net^2.
            let s_net = if n == 1 {
                s_out
            } else {
                Vector::<L>::from_fn(|c, _| {
                    let sign = if self.sum_out[c] < 0.0 { -1.0 } else { 1.0 };
                    sign * (self.sum_sq_out[c] / n as f64).sqrt()
                })
            };
            self.energy_sent_j += 0.5 * ts_net * s_net.norm_squared();
            self.packets_sent += 1;
            self.sum_out = Vector::<L>::zeros();
            self.sum_sq_out = Vector::<L>::zeros();
            Some(WavePacket::new(
                PayloadKind::Wave,
                self.agent,
                self.edge,
                k / n,
                t_s.max(0.0),
                s_net.as_slice(),
                self.energy_sent_j,
            ))
        } else {
            None
        };
        EdgeStep {
            tau: solution.tau,
            r_virtual: solution.r_virtual,
            s_out,
            s_hat_in: self.s_hat,
            power_in_w,
            energy_in_j: emitted_j - released_j,
            fresh: self.fresh_in_block && phase == 0,
            converged: solution.converged,
            packet,
        }
    }

    /// Network tick: take the pending packet (if any), reconstruct, and fix `s_hat` for the block.
    fn start_block(&mut self, t_s: f64, r_i: &Vector<L>, ts_net: f64) {
        let (sample, dropped) = match self.fixed_playout.as_mut() {
            Some(f) => f.take(t_s),
            None => self.playout.take(t_s),
        };
        self.stats.packets_late += dropped;
        let fresh = sample.map(|p| {
            self.stats.packets_used += 1;
            self.stats.energy_known_j = self.stats.energy_known_j.max(p.energy_sent_j);
            let gain = match self.delay_gain.as_mut() {
                Some(g) => g.update(p.t_send_s, t_s),
                None => 1.0,
            };
            Vector::<L>::from_fn(|c, _| p.wave[c] * gain)
        });
        if fresh.is_none() {
            self.stats.samples_reconstructed += 1;
        }
        self.fresh_in_block = fresh.is_some();
        let input = ReconstructInput {
            fresh,
            energy_known_j: self.stats.energy_known_j,
            energy_used_j: self.stats.energy_used_j,
            ts_s: ts_net,
        };
        let (st, coupling, side, r_star, warm) = (
            &self.scattering,
            &self.coupling,
            self.side,
            &self.r_star,
            self.warm_start,
        );
        let mut outgoing_if = |s: &Vector<L>| {
            coupling
                .solve_loop(st, side, s, r_i, r_star, warm.as_ref())
                .s_out
        };
        let s_hat = self.reconstruction.reconstruct(&input, &mut outgoing_if);
        if fresh.is_some_and(|f| f != s_hat) {
            self.stats.fresh_limited += 1;
        }
        // A non-finite wave must never reach a torque: fall back to zero (passive).
        self.s_hat = if s_hat.iter().all(|v| v.is_finite()) {
            s_hat
        } else {
            Vector::<L>::zeros()
        };
        self.stats.energy_used_j += 0.5 * ts_net * self.s_hat.norm_squared();
    }
}
