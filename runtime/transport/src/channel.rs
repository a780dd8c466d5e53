//! Publish-subscribe channels of one `#[repr(C)]` payload type over iceoryx2 shared memory.
//!
//! `node.channel::<WavePacket>(&names.link_tx("a", "b")?).buffered(64).ringing(&wake_netem).sender()?`
//!
//! Both ends create-or-open the service with the same settings; opening checks that the payload
//! type and the settings are compatible (iceoryx2 treats the asked buffer, history and port
//! counts as minimums) and a mismatch is an error naming the service and the reason.
//! A full subscriber buffer drops its oldest sample (iceoryx2 "safe overflow"): size the buffer
//! for the worst stall, and count sequence numbers in the payload.
//! Samples still queued for a reader when their sender is dropped (or its process exits) were
//! not delivered in our tests with iceoryx2 0.10: a sender that must not lose its last samples
//! stays alive until the reader confirms.

use std::fmt::Debug;
use std::marker::PhantomData;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use super::domain::TransportDomain;
use super::error::TransportError;
use super::wakeup::{Ringer, WakeupBuilder};

/// Settings of one channel; finish with [`ChannelBuilder::sender`] or [`ChannelBuilder::receiver`].
pub struct ChannelBuilder<'n, T> {
    node: &'n Node<ipc::Service>,
    domain: &'n TransportDomain,
    service: String,
    buffer: usize,
    history: usize,
    publishers: usize,
    subscribers: usize,
    ring: Option<String>,
    _payload: PhantomData<T>,
}

/// The writing end of a channel.
pub struct Sender<T: ZeroCopySend + Debug + Copy + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    ringer: Option<Ringer>,
    service: String,
}

/// The reading end of a channel.
pub struct Receiver<T: ZeroCopySend + Debug + Copy + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    service: String,
}

impl<'n, T> ChannelBuilder<'n, T>
where
    T: ZeroCopySend + Debug + Copy + 'static,
{
    pub(crate) fn new(
        node: &'n Node<ipc::Service>,
        domain: &'n TransportDomain,
        service: &str,
    ) -> Self {
        Self {
            node,
            domain,
            service: service.to_string(),
            buffer: 16,
            history: 0,
            publishers: 2,
            subscribers: 4,
            ring: None,
            _payload: PhantomData,
        }
    }

    /// Samples a subscriber holds before the oldest is dropped (default 16).
    pub fn buffered(mut self, samples: usize) -> Self {
        self.buffer = samples.max(1);
        self
    }

    /// Samples a late-joining subscriber receives from before it joined (default 0).
    pub fn keeping_history(mut self, samples: usize) -> Self {
        self.history = samples;
        self
    }

    /// At most this many publishers (default 2) and subscribers (default 4).
    pub fn with_ports(mut self, publishers: usize, subscribers: usize) -> Self {
        self.publishers = publishers.max(1);
        self.subscribers = subscribers.max(1);
        self
    }

    /// The sender rings wake-up event `wake_service` after every send.
    pub fn ringing(mut self, wake_service: &str) -> Self {
        self.ring = Some(wake_service.to_string());
        self
    }

    fn factory(
        &self,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        TransportError,
    > {
        let err = |reason: String| TransportError::Service {
            service: self.service.clone(),
            reason,
        };
        let name = ServiceName::new(&self.domain.salted(&self.service))
            .map_err(|e| err(format!("{e:?}")))?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .subscriber_max_buffer_size(self.buffer)
            .history_size(self.history)
            .max_publishers(self.publishers)
            .max_subscribers(self.subscribers)
            // Every port lives in some node, so this bounds the nodes; iceoryx2's default (20)
            // refused the 35 processes of a 32-agent `coop run` on the shared tick service.
            .max_nodes(self.publishers + self.subscribers)
            .open_or_create()
            .map_err(|e| {
                err(format!(
                    "{e} (payload type {}, buffer {}, history {}, {} publishers, {} subscribers)",
                    std::any::type_name::<T>(),
                    self.buffer,
                    self.history,
                    self.publishers,
                    self.subscribers
                ))
            })
    }

    /// Creates (or opens) the service and a publisher on it.
    pub fn sender(self) -> Result<Sender<T>, TransportError> {
        let publisher =
            self.factory()?
                .publisher_builder()
                .create()
                .map_err(|e| TransportError::Port {
                    service: self.service.clone(),
                    port: "publisher",
                    reason: e.to_string(),
                })?;
        let ringer = match &self.ring {
            Some(wake) => Some(WakeupBuilder::new(self.node, self.domain, wake).ringer()?),
            None => None,
        };
        Ok(Sender {
            publisher,
            ringer,
            service: self.service,
        })
    }

    /// Creates (or opens) the service and a subscriber on it.
    pub fn receiver(self) -> Result<Receiver<T>, TransportError> {
        let subscriber = self
            .factory()?
            .subscriber_builder()
            .buffer_size(self.buffer)
            .create()
            .map_err(|e| TransportError::Port {
                service: self.service.clone(),
                port: "subscriber",
                reason: e.to_string(),
            })?;
        Ok(Receiver {
            subscriber,
            service: self.service,
        })
    }
}

impl<T: ZeroCopySend + Debug + Copy + 'static> Sender<T> {
    /// Writes `value` straight into a loaned shared-memory slot, publishes it, then rings the
    /// wake-up event if one is configured. Returns the number of subscribers reached.
    /// RT-safe: no allocation; iceoryx2's loan and send plus one datagram when ringing.
    pub fn send(&self, value: T) -> Result<usize, TransportError> {
        let err = |reason: String| TransportError::Send {
            service: self.service.clone(),
            reason,
        };
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(e.to_string()))?;
        let reached = sample
            .write_payload(value)
            .send()
            .map_err(|e| err(e.to_string()))?;
        if let Some(ringer) = &self.ringer {
            ringer.ring()?;
        }
        Ok(reached)
    }

    /// The service this sender publishes on.
    pub fn service(&self) -> &str {
        &self.service
    }
}

impl<T: ZeroCopySend + Debug + Copy + 'static> Receiver<T> {
    /// The oldest unread sample, copied out, or `None` when there is none. RT-safe.
    pub fn try_receive(&self) -> Result<Option<T>, TransportError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(TransportError::Receive {
                service: self.service.clone(),
                reason: e.to_string(),
            }),
        }
    }

    /// Reads every unread sample and returns the newest (and how many were read). RT-safe.
    pub fn latest(&self) -> Result<Option<(T, usize)>, TransportError> {
        let mut newest = None;
        let mut read = 0;
        while let Some(v) = self.try_receive()? {
            newest = Some(v);
            read += 1;
        }
        Ok(newest.map(|v| (v, read)))
    }

    /// The service this receiver reads.
    pub fn service(&self) -> &str {
        &self.service
    }
}
