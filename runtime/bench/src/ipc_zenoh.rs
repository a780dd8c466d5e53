//! The two Zenoh links of `coop bench ipc`: coop's frames (what links between hosts use:
//! header, checks, bounded queue, eventfd wake-up) and Zenoh used directly (a publisher and a
//! subscriber with Zenoh's own FIFO handler), both over TCP on 127.0.0.1 between two
//! processes, so the cost of coop's layer is the difference measured in the same run.

use super::error::BenchError;
use super::ipc_links::{poll_readable, Endpoint, Probe};
use coop_transport::zenoh::{ArrivalSignal, FrameReceiver, FrameSender, ZenohEndpoints, ZenohNode};
use coop_transport::RunId;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// How long an end waits for the other to subscribe before the first probe.
const MATCH_TIMEOUT: Duration = Duration::from_secs(10);

fn err(transport: &str, e: impl std::fmt::Display) -> BenchError {
    BenchError::Link {
        transport: transport.to_string(),
        reason: e.to_string(),
    }
}

/// A free TCP port on `ip` for the driver's session to listen on.
pub fn free_port(ip: &str) -> Result<u16, BenchError> {
    let l = std::net::TcpListener::bind(format!("{ip}:0")).map_err(|e| err("zenoh", e))?;
    l.local_addr()
        .map(|a| a.port())
        .map_err(|e| err("zenoh", e))
}

/// The session of one end: the driver listens on `driver_ip:port`, the peer connects to it.
pub fn open(
    run: &RunId,
    driver: bool,
    driver_ip: &str,
    port: u16,
) -> Result<ZenohNode, BenchError> {
    let here = format!("tcp/{driver_ip}:{port}");
    let endpoints = if driver {
        ZenohEndpoints {
            listen: vec![here],
            ..ZenohEndpoints::loopback()
        }
    } else {
        ZenohEndpoints {
            connect: vec![here],
            ..ZenohEndpoints::loopback()
        }
    };
    ZenohNode::open(&endpoints, run).map_err(|e| err("zenoh", e))
}

/// Waits until `matched()` or [`MATCH_TIMEOUT`].
fn wait_matched(transport: &str, matched: impl Fn() -> bool) -> Result<(), BenchError> {
    let since = Instant::now();
    while !matched() {
        if since.elapsed() > MATCH_TIMEOUT {
            return Err(err(
                transport,
                "the other end did not subscribe within 10 s",
            ));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// coop's Zenoh frames.
pub struct CoopZenohEndpoint {
    tx: FrameSender,
    rx: FrameReceiver,
    arrival: ArrivalSignal,
    _node: ZenohNode,
}

impl CoopZenohEndpoint {
    pub fn open(node: ZenohNode, out: &str, inp: &str) -> Result<Self, BenchError> {
        let e = |e| err("coop-zenoh", e);
        let arrival = ArrivalSignal::new().map_err(e)?;
        let rx = node
            .frame_receiver(inp, 0, 1024, Some(arrival.clone()))
            .map_err(e)?;
        let tx = node.frame_sender(out, 0).map_err(e)?;
        Ok(Self {
            tx,
            rx,
            arrival,
            _node: node,
        })
    }

    /// Waits until the other end subscribed to what this end sends.
    pub fn wait_for_peer(&self) -> Result<(), BenchError> {
        wait_matched("coop-zenoh", || self.tx.has_subscribers())
    }
}

impl<const PAD: usize> Endpoint<PAD> for CoopZenohEndpoint {
    fn send(&mut self, probe: &Probe<PAD>) -> Result<(), BenchError> {
        self.tx
            .send_payload(probe.as_bytes())
            .map_err(|e| err("coop-zenoh", e))
    }
    fn try_recv(&mut self) -> Result<Option<Probe<PAD>>, BenchError> {
        match self.rx.try_receive() {
            Some(f) => Probe::from_bytes(f.payload()).map(Some).ok_or_else(|| {
                err(
                    "coop-zenoh",
                    format!("frame of {} bytes", f.payload().len()),
                )
            }),
            None => Ok(None),
        }
    }
    fn wait(&mut self, timeout: Duration) -> Result<(), BenchError> {
        poll_readable(self.arrival.raw_fd(), timeout, "coop-zenoh")?;
        self.arrival.drain();
        Ok(())
    }
}

/// Zenoh used directly: a publisher, and a subscriber with Zenoh's default FIFO handler.
pub struct RawZenohEndpoint {
    publisher: zenoh::pubsub::Publisher<'static>,
    subscriber:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    pending: Option<Vec<u8>>,
    _node: ZenohNode,
}

impl RawZenohEndpoint {
    pub fn open(node: ZenohNode, out: &str, inp: &str) -> Result<Self, BenchError> {
        let e = |e| err("zenoh", e);
        let session = node.session().clone();
        let subscriber = session
            .declare_subscriber(node.key(inp))
            .wait()
            .map_err(e)?;
        let publisher = session
            .declare_publisher(node.key(out))
            .congestion_control(zenoh::qos::CongestionControl::Drop)
            .priority(zenoh::qos::Priority::RealTime)
            // The publisher settings of coop's frames (runtime/transport/src/zenoh/link.rs).
            .express(false)
            .wait()
            .map_err(e)?;
        Ok(Self {
            publisher,
            subscriber,
            pending: None,
            _node: node,
        })
    }

    pub fn wait_for_peer(&self) -> Result<(), BenchError> {
        wait_matched("zenoh", || {
            self.publisher
                .matching_status()
                .wait()
                .is_ok_and(|m| m.matching())
        })
    }
}

impl<const PAD: usize> Endpoint<PAD> for RawZenohEndpoint {
    fn send(&mut self, probe: &Probe<PAD>) -> Result<(), BenchError> {
        self.publisher
            .put(probe.as_bytes())
            .wait()
            .map_err(|e| err("zenoh", e))
    }
    fn try_recv(&mut self) -> Result<Option<Probe<PAD>>, BenchError> {
        let bytes = match self.pending.take() {
            Some(b) => b,
            None => match self.subscriber.try_recv() {
                Ok(Some(s)) => s.payload().to_bytes().into_owned(),
                Ok(None) => return Ok(None),
                Err(e) => return Err(err("zenoh", e)),
            },
        };
        Probe::from_bytes(&bytes)
            .map(Some)
            .ok_or_else(|| err("zenoh", format!("sample of {} bytes", bytes.len())))
    }
    fn wait(&mut self, timeout: Duration) -> Result<(), BenchError> {
        if self.pending.is_none() {
            if let Ok(Some(s)) = self.subscriber.recv_timeout(timeout) {
                self.pending = Some(s.payload().to_bytes().into_owned());
            }
        }
        Ok(())
    }
}
