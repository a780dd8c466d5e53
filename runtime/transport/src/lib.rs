//! The inter-process transport of `coop run`: iceoryx2 publish-subscribe channels carrying
//! `#[repr(C)]` payloads through shared memory, wake-up events for receivers that sleep, and the
//! service names of a run.
//!
//! ```no_run
//! use coop_transport::{RunId, ServiceNames, TransportNode, ZeroCopySend};
//! #[derive(Debug, Clone, Copy, ZeroCopySend)]
//! #[repr(C)]
//! struct Wave { seq: u64, s: [f64; 7] }
//! # fn main() -> Result<(), coop_transport::TransportError> {
//! let names = ServiceNames::for_run(&RunId::new("demo")?);
//! let node = TransportNode::named("agent-a").create()?;
//! let tx = node.channel::<Wave>(&names.link_tx("a", "b")?)
//!     .buffered(64)
//!     .ringing(&names.wake("netem")?)
//!     .sender()?;
//! tx.send(Wave { seq: 0, s: [0.0; 7] })?;
//! # Ok(()) }
//! ```
//!
//! Payload types must be `#[repr(C)]`, self-contained (no pointers), `Copy` and derive
//! [`ZeroCopySend`] (re-exported here). A type from a crate that does not depend on iceoryx2 can
//! be carried inside a `#[repr(C)]` wrapper defined here with `unsafe impl ZeroCopySend`.
//! Ports are not `Send`: create them in the thread that uses them.
//!
//! Every node lives in a [`TransportDomain`]: a private directory and private file names that
//! other users of the machine cannot reach, plant files in, or predict (see [`domain`]). All
//! processes of one run use the run's domain, [`TransportDomain::for_run`].

pub mod channel;
pub mod domain;
pub mod error;
pub mod names;
pub mod node;
pub mod seam;
pub mod wait;
pub mod wakeup;
pub mod zenoh;

pub use channel::{ChannelBuilder, Receiver, Sender};
pub use domain::TransportDomain;
pub use error::TransportError;
pub use iceoryx2::prelude::ZeroCopySend;
pub use names::{RunId, ServiceNames};
pub use node::{TransportNode, TransportNodeBuilder};
pub use seam::{
    FramePayload, PacketReceiver, PacketSender, ZenohPacketReceiver, ZenohPacketSender,
};
pub use wait::{wait_until, wait_until_either};
pub use wakeup::{Ringer, Waiter, WakeupBuilder};
