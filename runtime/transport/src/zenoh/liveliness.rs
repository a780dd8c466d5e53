//! Presence across hosts: a process declares a liveliness token for as long as it runs; others
//! watch the tokens and learn at once when one disappears (its session closed: the process
//! exited or was killed, its host's links closed) or, on a silent network, within the link
//! lease ([`super::endpoints::DEFAULT_LEASE_MS`]).

use super::arrival::ArrivalSignal;
use crate::TransportError;
use std::sync::mpsc::{sync_channel, Receiver};
use std::time::Instant;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// A declared token; dropping it undeclares it.
pub struct AliveToken {
    _token: zenoh::liveliness::LivelinessToken,
}

impl AliveToken {
    pub(super) fn declare(session: &zenoh::Session, key: &str) -> Result<Self, TransportError> {
        let token = session
            .liveliness()
            .declare_token(key.to_string())
            .wait()
            .map_err(|e| TransportError::Port {
                service: key.to_string(),
                port: "liveliness token",
                reason: e.to_string(),
            })?;
        Ok(Self { _token: token })
    }
}

/// A token that appeared or disappeared.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PresenceChange {
    /// The token's key below the node's prefix, e.g. `alive/host/lab-b`.
    pub key: String,
    pub alive: bool,
    /// When this process learnt of it.
    pub at: Instant,
}

/// Changes of the tokens under a key expression (the tokens that exist when it starts count as
/// appearances).
pub struct PresenceWatch {
    _subscriber: zenoh::pubsub::Subscriber<()>,
    changes: Receiver<PresenceChange>,
}

/// Most changes held until read: a run has a few hosts and processes.
const MAX_PENDING_CHANGES: usize = 4096;

impl PresenceWatch {
    pub(super) fn declare(
        session: &zenoh::Session,
        key: &str,
        prefix: &str,
        arrival: Option<ArrivalSignal>,
    ) -> Result<Self, TransportError> {
        let (tx, changes) = sync_channel(MAX_PENDING_CHANGES);
        let strip = format!("{prefix}/");
        let subscriber = session
            .liveliness()
            .declare_subscriber(key.to_string())
            .history(true)
            .callback(move |sample| {
                let full = sample.key_expr().as_str();
                let change = PresenceChange {
                    key: full.strip_prefix(&strip).unwrap_or(full).to_string(),
                    alive: sample.kind() == SampleKind::Put,
                    at: Instant::now(),
                };
                let _ = tx.try_send(change);
                if let Some(a) = &arrival {
                    a.notify();
                }
            })
            .wait()
            .map_err(|e| TransportError::Port {
                service: key.to_string(),
                port: "liveliness subscriber",
                reason: e.to_string(),
            })?;
        Ok(Self {
            _subscriber: subscriber,
            changes,
        })
    }

    /// The changes since the last call, oldest first.
    pub fn changes(&self) -> Vec<PresenceChange> {
        self.changes.try_iter().collect()
    }

    /// Waits up to `timeout` for the next change.
    pub fn next_change(&self, timeout: std::time::Duration) -> Option<PresenceChange> {
        self.changes.recv_timeout(timeout).ok()
    }
}
