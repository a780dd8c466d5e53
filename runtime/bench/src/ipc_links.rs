//! The four links `coop bench ipc` compares, behind one small trait: iceoryx2 through coop's
//! transport, iceoryx2 used directly, a Unix datagram socket and UDP on 127.0.0.1.

use std::net::UdpSocket;
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixDatagram;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use coop_transport::{Receiver, Sender, TransportNode, Waiter};

use super::error::BenchError;

/// The probe message: four timestamps and padding up to the payload size (bytes = 32 + PAD).
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct Probe<const PAD: usize> {
    pub seq: u64,
    /// Driver's clock when it sent the ping (CLOCK_MONOTONIC ns).
    pub t_ping_send: u64,
    /// Peer's clock when it received the ping.
    pub t_peer_recv: u64,
    /// Peer's clock when it sent the pong.
    pub t_peer_send: u64,
    pub pad: [u8; PAD],
}

impl<const PAD: usize> Probe<PAD> {
    pub fn new(seq: u64, t_ping_send: u64) -> Self {
        Self {
            seq,
            t_ping_send,
            t_peer_recv: 0,
            t_peer_send: 0,
            pad: [0x5a; PAD],
        }
    }

    pub(crate) fn as_bytes(&self) -> &[u8] {
        // SAFETY: repr(C), u64 fields then u8s, PAD a multiple of 8: no padding bytes.
        unsafe { std::slice::from_raw_parts(self as *const Self as *const u8, size_of::<Self>()) }
    }

    pub(crate) fn from_bytes(bytes: &[u8]) -> Option<Self> {
        (bytes.len() == size_of::<Self>())
            // SAFETY: every bit pattern is a valid Probe; the length was checked.
            .then(|| unsafe { std::ptr::read_unaligned(bytes.as_ptr() as *const Self) })
    }
}

/// One end of a link.
pub trait Endpoint<const PAD: usize> {
    /// Sends one probe (and wakes the other end in event mode).
    fn send(&mut self, probe: &Probe<PAD>) -> Result<(), BenchError>;
    /// The next probe if one arrived; never blocks.
    fn try_recv(&mut self) -> Result<Option<Probe<PAD>>, BenchError>;
    /// Sleeps until something may have arrived or `timeout` passed.
    fn wait(&mut self, timeout: Duration) -> Result<(), BenchError>;
}

fn link_err(transport: &str, e: impl std::fmt::Display) -> BenchError {
    BenchError::Link {
        transport: transport.to_string(),
        reason: e.to_string(),
    }
}

/// iceoryx2 through [`coop_transport`].
pub struct CoopEndpoint<const PAD: usize> {
    pub tx: Sender<Probe<PAD>>,
    pub rx: Receiver<Probe<PAD>>,
    pub waiter: Waiter,
}

impl<const PAD: usize> CoopEndpoint<PAD> {
    /// `out`/`inp`: the services this end writes and reads; `wake_out`/`wake_in`: the wake-up
    /// events of the other end and of this end (`None` in poll mode).
    pub fn open(
        node: &TransportNode,
        out: &str,
        inp: &str,
        wake_out: Option<&str>,
        wake_in: &str,
    ) -> Result<Self, BenchError> {
        let mut tx = node.channel::<Probe<PAD>>(out).buffered(16);
        if let Some(w) = wake_out {
            tx = tx.ringing(w);
        }
        Ok(Self {
            tx: tx.sender()?,
            rx: node.channel::<Probe<PAD>>(inp).buffered(16).receiver()?,
            waiter: node.wakeup(wake_in).waiter()?,
        })
    }
}

impl<const PAD: usize> Endpoint<PAD> for CoopEndpoint<PAD> {
    fn send(&mut self, probe: &Probe<PAD>) -> Result<(), BenchError> {
        self.tx.send(*probe)?;
        Ok(())
    }
    fn try_recv(&mut self) -> Result<Option<Probe<PAD>>, BenchError> {
        Ok(self.rx.try_receive()?)
    }
    fn wait(&mut self, timeout: Duration) -> Result<(), BenchError> {
        self.waiter.wait(timeout)?;
        Ok(())
    }
}

/// iceoryx2 used directly, as in the baseline measurements.
pub struct RawEndpoint<const PAD: usize> {
    publisher: Publisher<ipc::Service, Probe<PAD>, ()>,
    subscriber: Subscriber<ipc::Service, Probe<PAD>, ()>,
    notifier: Option<Notifier<ipc::Service>>,
    listener: Listener<ipc::Service>,
}

const RAW: &str = "iceoryx2";

impl<const PAD: usize> RawEndpoint<PAD> {
    pub fn open(
        node: &Node<ipc::Service>,
        out: &str,
        inp: &str,
        wake_out: Option<&str>,
        wake_in: &str,
    ) -> Result<Self, BenchError> {
        let e = |x: &dyn std::fmt::Debug| link_err(RAW, format!("{x:?}"));
        let pubsub = |name: &str| {
            node.service_builder(&ServiceName::new(name).map_err(|x| e(&x))?)
                .publish_subscribe::<Probe<PAD>>()
                .subscriber_max_buffer_size(16)
                .open_or_create()
                .map_err(|x| e(&x))
        };
        let event = |name: &str| {
            node.service_builder(&ServiceName::new(name).map_err(|x| e(&x))?)
                .event()
                .open_or_create()
                .map_err(|x| e(&x))
        };
        let publisher = pubsub(out)?
            .publisher_builder()
            .create()
            .map_err(|x| e(&x))?;
        let subscriber = pubsub(inp)?
            .subscriber_builder()
            .buffer_size(16)
            .create()
            .map_err(|x| e(&x))?;
        let notifier = match wake_out {
            Some(w) => Some(event(w)?.notifier_builder().create().map_err(|x| e(&x))?),
            None => None,
        };
        let listener = event(wake_in)?
            .listener_builder()
            .create()
            .map_err(|x| e(&x))?;
        Ok(Self {
            publisher,
            subscriber,
            notifier,
            listener,
        })
    }
}

impl<const PAD: usize> Endpoint<PAD> for RawEndpoint<PAD> {
    fn send(&mut self, probe: &Probe<PAD>) -> Result<(), BenchError> {
        let sample = self.publisher.loan_uninit().map_err(|x| link_err(RAW, x))?;
        sample
            .write_payload(*probe)
            .send()
            .map_err(|x| link_err(RAW, x))?;
        if let Some(n) = &self.notifier {
            n.notify().map_err(|x| link_err(RAW, x))?;
        }
        Ok(())
    }
    fn try_recv(&mut self) -> Result<Option<Probe<PAD>>, BenchError> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some(*s.payload())),
            Ok(None) => Ok(None),
            Err(x) => Err(link_err(RAW, x)),
        }
    }
    fn wait(&mut self, timeout: Duration) -> Result<(), BenchError> {
        self.listener
            .timed_wait(|_| {}, timeout)
            .map_err(|x| link_err(RAW, x))?;
        Ok(())
    }
}

/// Waits for readability of `fd` with poll(2) (the event mode of the socket links).
pub(crate) fn poll_readable(fd: i32, timeout: Duration, transport: &str) -> Result<(), BenchError> {
    let mut p = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd.
    let rc = unsafe { libc::poll(&mut p, 1, timeout.as_millis().min(i32::MAX as u128) as i32) };
    if rc < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            return Err(link_err(transport, e));
        }
    }
    Ok(())
}

/// A connected, non-blocking socket of either family.
pub enum SocketEndpoint {
    Uds(UnixDatagram),
    Udp(UdpSocket),
}

impl SocketEndpoint {
    fn name(&self) -> &'static str {
        match self {
            Self::Uds(_) => "uds",
            Self::Udp(_) => "udp",
        }
    }
}

impl<const PAD: usize> Endpoint<PAD> for SocketEndpoint {
    fn send(&mut self, probe: &Probe<PAD>) -> Result<(), BenchError> {
        let bytes = probe.as_bytes();
        let sent = match self {
            Self::Uds(s) => s.send(bytes),
            Self::Udp(s) => s.send(bytes),
        };
        sent.map_err(|e| link_err(self.name(), e))?;
        Ok(())
    }
    fn try_recv(&mut self) -> Result<Option<Probe<PAD>>, BenchError> {
        let mut buf = [0u8; 16_384 + 64];
        let got = match self {
            Self::Uds(s) => s.recv(&mut buf),
            Self::Udp(s) => s.recv(&mut buf),
        };
        match got {
            Ok(n) => Probe::from_bytes(&buf[..n]).map(Some).ok_or_else(|| {
                link_err(
                    self.name(),
                    format!(
                        "datagram of {n} bytes, expected {}",
                        size_of::<Probe<PAD>>()
                    ),
                )
            }),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => Ok(None),
            Err(e) => Err(link_err(self.name(), e)),
        }
    }
    fn wait(&mut self, timeout: Duration) -> Result<(), BenchError> {
        let fd = match self {
            Self::Uds(s) => s.as_raw_fd(),
            Self::Udp(s) => s.as_raw_fd(),
        };
        poll_readable(fd, timeout, self.name())
    }
}
