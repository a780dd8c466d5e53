//! The transport between hosts: Zenoh sessions in peer mode (no router needed), bound only to the
//! endpoints a scenario names (loopback when it names none), optionally over mutually
//! authenticated TLS.
//!
//! A run's processes never talk Zenoh in a control step: agents publish on iceoryx2 as on one
//! host, and each host's network emulator forwards what crosses hosts ([`FrameSender`]) and
//! receives what arrives from others ([`FrameReceiver`]). Launchers use the same frames for the
//! start barrier and the lock-step ticks, and liveliness tokens ([`ZenohNode::declare_alive`],
//! [`ZenohNode::watch_alive`]) to notice a host that disappears.
//!
//! Every frame carries the run's tag and the link's id ([`frame`]); a frame of another run or for
//! another link is rejected and counted, never applied.
//!
//! ```no_run
//! use coop_transport::zenoh::{ArrivalSignal, ZenohEndpoints, ZenohNode};
//! use coop_transport::RunId;
//! # fn main() -> Result<(), coop_transport::TransportError> {
//! let run = RunId::new("demo")?;
//! let node = ZenohNode::open(&ZenohEndpoints::loopback(), &run)?;
//! let arrival = ArrivalSignal::new()?;
//! let rx = node.frame_receiver("link/a/b", 0, 1024, Some(arrival.clone()))?;
//! let mut tx = node.frame_sender("link/a/b", 0)?;
//! tx.send_payload(&[1, 2, 3])?;
//! # let _ = rx.try_receive();
//! # Ok(()) }
//! ```

pub mod arrival;
pub mod endpoints;
pub mod frame;
pub mod link;
pub mod liveliness;
pub mod tls_tasks;

pub use arrival::ArrivalSignal;
pub use endpoints::{TlsFiles, ZenohEndpoints, DEFAULT_LEASE_MS};
pub use frame::{Frame, FrameKind, RejectReason, FRAME_HEADER, MAX_FRAME_PAYLOAD};
pub use link::{FrameCounters, FrameReceiver, FrameSender};
pub use liveliness::{AliveToken, PresenceChange, PresenceWatch};

use crate::{RunId, TransportError};
use zenoh::Wait;

/// One process's Zenoh session for one run: the factory of its frame senders, receivers and
/// liveliness tokens. Keys live under `coop/<run>/`.
pub struct ZenohNode {
    session: zenoh::Session,
    prefix: String,
    run_tag: u64,
}

impl std::fmt::Debug for ZenohNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohNode")
            .field("prefix", &self.prefix)
            .field("zid", &self.session.zid().to_string())
            .finish()
    }
}

impl ZenohNode {
    /// Opens a peer session on `endpoints` for `run`.
    pub fn open(endpoints: &ZenohEndpoints, run: &RunId) -> Result<Self, TransportError> {
        Self::open_under(
            endpoints,
            &format!("coop/{}", run.as_str()),
            frame::run_tag(run),
        )
    }

    /// Opens a peer session whose keys live under `prefix` (e.g. the pre-run rendezvous of
    /// `coop run --host`, before the run id is known), tagging frames with `run_tag`.
    pub fn open_under(
        endpoints: &ZenohEndpoints,
        prefix: &str,
        run_tag: u64,
    ) -> Result<Self, TransportError> {
        if endpoints.tls.is_some() {
            tls_tasks::serialise_link_tasks()?;
        }
        let config = endpoints.config()?;
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| TransportError::Node {
                node: format!("zenoh session on {}", endpoints.describe()),
                reason: e.to_string(),
            })?;
        Ok(Self {
            session,
            prefix: prefix.to_string(),
            run_tag,
        })
    }

    /// Another view of the same session, with keys under `prefix` and frames tagged `run_tag`
    /// (the meeting of `coop run --host` goes on to the run once its id is known).
    pub fn with_prefix(&self, prefix: &str, run_tag: u64) -> Self {
        Self {
            session: self.session.clone(),
            prefix: prefix.to_string(),
            run_tag,
        }
    }

    /// The Zenoh session itself (benchmarks compare coop's frames with Zenoh used directly).
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The full key of `suffix` under this node's prefix.
    pub fn key(&self, suffix: &str) -> String {
        format!("{}/{suffix}", self.prefix)
    }

    /// The tag every frame of this node carries (see [`frame::run_tag`]).
    pub fn run_tag(&self) -> u64 {
        self.run_tag
    }

    /// A sender of frames for link `link` on key `suffix`. Payload frames are best effort at
    /// real-time priority: under congestion they are dropped, never queued behind a stalled
    /// network (the receiver counts the gap); markers and control frames block instead.
    pub fn frame_sender(&self, suffix: &str, link: u32) -> Result<FrameSender, TransportError> {
        FrameSender::declare(&self.session, &self.key(suffix), self.run_tag, link)
    }

    /// A receiver of the frames for link `link` on key `suffix` (a key expression: `*` matches
    /// one chunk), holding at most `capacity` frames until read; `arrival` is notified after
    /// each frame is queued (the reader's wake-up).
    pub fn frame_receiver(
        &self,
        suffix: &str,
        link: u32,
        capacity: usize,
        arrival: Option<ArrivalSignal>,
    ) -> Result<FrameReceiver, TransportError> {
        FrameReceiver::declare(
            &self.session,
            &self.key(suffix),
            self.run_tag,
            link,
            capacity,
            arrival,
        )
    }

    /// Declares `suffix` alive for as long as the token lives (and this process: a killed
    /// process's session closes, and its tokens go with it).
    pub fn declare_alive(&self, suffix: &str) -> Result<AliveToken, TransportError> {
        AliveToken::declare(&self.session, &self.key(suffix))
    }

    /// Watches the tokens under `suffix` (a key expression): every appearance and disappearance
    /// is queued for [`PresenceWatch::changes`], and `arrival` notified.
    pub fn watch_alive(
        &self,
        suffix: &str,
        arrival: Option<ArrivalSignal>,
    ) -> Result<PresenceWatch, TransportError> {
        PresenceWatch::declare(&self.session, &self.key(suffix), &self.prefix, arrival)
    }

    /// Closes the session (its tokens disappear for the others at once).
    pub fn close(self) {
        let _ = self.session.close().wait();
    }
}
