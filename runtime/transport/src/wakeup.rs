//! Wake-up events: a writer rings after it sent, a reader sleeps until rung (or a timeout).
//! Underneath, an iceoryx2 event service (a counter in shared memory plus one Unix datagram
//! socket per listener). A wake-up costs ~40 µs in this VM (see docs/realtime.md 5).

use std::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;

use super::domain::TransportDomain;
use super::error::TransportError;

/// Builds the two ends of a wake-up event.
pub struct WakeupBuilder<'n> {
    node: &'n Node<ipc::Service>,
    domain: &'n TransportDomain,
    service: String,
    ringers: usize,
}

/// Ringers an event admits unless told otherwise: one per writer into the process (the
/// emulator's event gets one per link), so generous.
pub const DEFAULT_RINGERS: usize = 256;

/// The ringing end: `ring()` after sending.
pub struct Ringer {
    notifier: Notifier<ipc::Service>,
    service: String,
}

/// The waiting end: `wait(timeout)` until rung.
pub struct Waiter {
    listener: Listener<ipc::Service>,
    service: String,
}

impl<'n> WakeupBuilder<'n> {
    pub(crate) fn new(
        node: &'n Node<ipc::Service>,
        domain: &'n TransportDomain,
        service: &str,
    ) -> Self {
        Self {
            node,
            domain,
            service: service.to_string(),
            ringers: DEFAULT_RINGERS,
        }
    }

    /// At most `n` ringers (default [`DEFAULT_RINGERS`]); whoever creates the event fixes it,
    /// and opening asks for at least `n`.
    pub fn ringers(mut self, n: usize) -> Self {
        self.ringers = n.max(1);
        self
    }

    fn factory(
        &self,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, TransportError>
    {
        let err = |reason: String| TransportError::Service {
            service: self.service.clone(),
            reason,
        };
        let name = ServiceName::new(&self.domain.salted(&self.service))
            .map_err(|e| err(format!("{e:?}")))?;
        self.node
            .service_builder(&name)
            .event()
            .max_notifiers(self.ringers)
            // Nodes hold at least one notifier or listener each: a bound that grows with the
            // ringers instead of a fixed 64 processes.
            .max_nodes(self.ringers + 2)
            .max_listeners(2)
            .open_or_create()
            .map_err(|e| err(e.to_string()))
    }

    /// The ringing end (one per writer).
    pub fn ringer(self) -> Result<Ringer, TransportError> {
        let notifier =
            self.factory()?
                .notifier_builder()
                .create()
                .map_err(|e| TransportError::Port {
                    service: self.service.clone(),
                    port: "notifier",
                    reason: e.to_string(),
                })?;
        Ok(Ringer {
            notifier,
            service: self.service,
        })
    }

    /// The waiting end (one per receiving process).
    pub fn waiter(self) -> Result<Waiter, TransportError> {
        let listener =
            self.factory()?
                .listener_builder()
                .create()
                .map_err(|e| TransportError::Port {
                    service: self.service.clone(),
                    port: "listener",
                    reason: e.to_string(),
                })?;
        Ok(Waiter {
            listener,
            service: self.service,
        })
    }
}

impl Ringer {
    /// Wakes the waiter(s). Returns how many listeners were notified.
    pub fn ring(&self) -> Result<usize, TransportError> {
        self.notifier.notify().map_err(|e| TransportError::Send {
            service: self.service.clone(),
            reason: e.to_string(),
        })
    }
}

impl Waiter {
    /// Sleeps until rung or `timeout` passed; returns the number of rings collected (0 on
    /// timeout). Rings that arrived before the call return at once. A signal that interrupts
    /// the sleep (SIGCONT after a stop, a handled SIGTERM) ends it early with 0 rings: the
    /// caller looks at its state and waits again, as after a timeout.
    pub fn wait(&self, timeout: Duration) -> Result<u64, TransportError> {
        match self.listener.timed_wait(|_| {}, timeout) {
            Ok(rings) => Ok(rings),
            Err(ListenerWaitError::InterruptSignal) => Ok(0),
            Err(e) => Err(self.wait_error(e.to_string())),
        }
    }

    /// Collects pending rings without sleeping (an interrupted collection counts as none).
    pub fn try_wait(&self) -> Result<u64, TransportError> {
        match self.listener.try_wait(|_| {}) {
            Ok(rings) => Ok(rings),
            Err(ListenerWaitError::InterruptSignal) => Ok(0),
            Err(e) => Err(self.wait_error(e.to_string())),
        }
    }

    /// The underlying listener, to attach to a WaitSet.
    pub fn raw(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    fn wait_error(&self, reason: String) -> TransportError {
        TransportError::Wait {
            service: self.service.clone(),
            reason,
        }
    }
}
