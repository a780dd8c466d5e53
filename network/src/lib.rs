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
//! * [`ChannelLedger`] (`E_ch(k)`, algorithms.md 1.3) and [`LinkLedger`] (the summary's `links`).
//!
//! Everything called per step or per packet is allocation-free.

pub mod config;
pub mod delay;
pub mod delay_gain;
pub mod graph;
pub mod ida_edge;
pub mod ledger;
pub mod link;
pub mod loss;
pub mod packet;
pub mod reconstruction;
pub mod rpbc_edge;
pub mod scattering;
pub mod side;

pub use config::{
    ConfigError, DelayConfig, DuplicateConfig, LinkConfig, LossConfig, ReceiverConfig,
    ReorderConfig,
};
pub use delay::{DelayModel, DelayTrace, RandomWalkDelay};
pub use delay_gain::DelayGain;
pub use ida_edge::{IdaEdgeSide, IdaEdgeStep};
pub use ledger::{ChannelLedger, LinkLedger};
pub use link::{Duplicate, Link, LinkStats, Reorder};
pub use loss::LossModel;
pub use packet::{PacketError, PayloadKind, WavePacket, MAX_DIM, PACKET_SIZE, PACKET_VERSION};
pub use reconstruction::{ReconstructionKind, Reconstructor};
pub use rpbc_edge::{EdgeConfigError, EdgeStep, ReceiveStats, RpbcEdgeSide};
pub use scattering::{Coupling, CouplingSolve, LoopSolution, Scattering, ScatteringError};
pub use side::Side;
