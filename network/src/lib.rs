//! # coop-network
//!
//! Everything between two agents: the scattering transformation (paper eqs 25-26), transport
//! with delay and loss, passive reconstruction of missing waves, and the channel energy ledger.
//!
//! * [`Side`], [`Scattering`] (+ [`CouplingSolve`], [`Coupling`]): the ST and its per-sample loop.
//! * [`WavePacket`]: the fixed-size wire packet, [`PacketError`] why one is rejected.
//! * [`RpbcEdgeSide`] / [`IdaEdgeSide`]: one end of an edge per method.
//! * [`Link`]: one directed link with [`DelayModel`], [`LossModel`], reordering and duplication.
//! * [`reconstruction`]: zero fill, energy budget (default), the authors' WVM, and hold-last-sample
//!   (not passive; for demonstrations).
//! * [`ChannelLedger`] (`E_ch(k)`, docs/algorithms.md 1.3), [`EndCounters`] (what an edge end
//!   counts) and [`LinkLedger`] (the summary's `links`).
//! * [`scaled_loop`]: every solution of the scaled coupling's loop, and the one taken.
//!
//! Everything called per step or per packet is allocation-free (`tests/no_alloc.rs`).
//!
//! ## Per control step of one r-PBC edge side
//!
//! ```
//! use coop_agents::{potentials::Quadratic, Vector};
//! use coop_network::{ChannelLedger, Link, ReconstructionKind, RpbcEdgeSide, Scattering, Side};
//! let (ts, a) = (1e-3, Vector::<2>::new(6.0, 6.0));
//! let st = Scattering::new(a).unwrap(); // b = A: matched
//! let new_side = |side: Side, id| RpbcEdgeSide::new(side, id, 0, st, Quadratic::new(a),
//!     side.r_star(1.0, &Vector::zeros()), ts, ReconstructionKind::EnergyBudget).unwrap();
//! let (mut i, mut j) = (new_side(Side::I, 1), new_side(Side::J, 2));
//! let (mut ij, mut ji) = (Link::one_period(ts), Link::one_period(ts));
//! let mut ledger = ChannelLedger::new();
//! for k in 0..100u64 {
//!     let t = k as f64 * ts;
//!     ij.deliver_due(t, |p| j.receive(p));
//!     ji.deliver_due(t, |p| i.receive(p));
//!     let si = i.step(k, t, &Vector::<2>::new(0.1, 0.0)); // r_i of agent 1
//!     let sj = j.step(k, t, &Vector::<2>::new(0.0, 0.2)); // r_j of agent 2
//!     // si.tau goes into agent 1's tau_c, sj.tau into agent 2's.
//!     ledger.record(ts, si.power_in_w);
//!     ledger.record(ts, sj.power_in_w);
//!     if let Some(p) = si.packet { ij.send(&p, t) }
//!     if let Some(p) = sj.packet { ji.send(&p, t) }
//! }
//! assert!(ledger.min_energy_j() >= -1e-12);
//! ```
//!
//! ## Passivity of the reconstruction strategies
//!
//! Zero fill and the energy budget are proven passive for any delay (also `dT/dt > 1`), jitter,
//! reordering, duplication and loss, and checked by proptest (`tests/passivity_random_network.rs`).
//! The authors' WVM is not: counterexamples are kept as tests. Hold-last-sample fails and is kept
//! only to show the checks catch it. See [`reconstruction`].
//!
//! ## Packet intake
//!
//! Default: newest packet wins (docs/algorithms.md 2.1). Options on the receiving side:
//! [`playout`] (in-order jitter buffer of a few samples) and [`fixed_playout`] (use each sample at
//! `t_send + delay`, turning a varying delay below `delay` into a constant one). With the fixed
//! playout at `T_max` the energy budget needs reconstruction only for lost packets and then
//! converges like the undelayed loop (`examples/point_masses_delay.rs`: |z1 - z2| = 4e-7 m after
//! 20 s at 30 % loss, against 5e-3 m without it), still provably passive.

pub mod config;
pub mod delay;
pub mod delay_gain;
pub mod fixed_playout;
pub mod graph;
pub mod ida_edge;
mod in_flight;
pub mod ledger;
pub mod link;
pub mod loss;
pub mod packet;
pub mod playout;
pub mod prefetch;
pub mod reconstruction;
pub mod rpbc_edge;
pub mod scaled_loop;
pub mod scattering;
pub mod side;

pub use config::{
    ConfigError, DelayConfig, DuplicateConfig, LinkConfig, LossConfig, ReceiverConfig,
    ReorderConfig,
};
pub use delay::{DelayModel, DelayTrace, RandomWalkDelay};
pub use delay_gain::DelayGain;
pub use ida_edge::{IdaEdgeSide, IdaEdgeStep};
pub use ledger::{ChannelLedger, EndCounters, LinkLedger};
pub use link::{Duplicate, Link, LinkStats, Reorder};
pub use loss::LossModel;
pub use packet::{PacketError, PayloadKind, WavePacket, MAX_DIM, PACKET_SIZE, PACKET_VERSION};
pub use reconstruction::{ReconstructionKind, Reconstructor};
pub use rpbc_edge::{EdgeConfigError, EdgeStep, ReceiveStats, RpbcEdgeSide};
pub use scaled_loop::ProfilePiece;
pub use scattering::{Coupling, CouplingSolve, LoopSolution, Scattering, ScatteringError};
pub use side::Side;
