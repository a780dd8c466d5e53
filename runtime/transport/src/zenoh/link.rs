//! Frames on one Zenoh key: a sender that publishes them, and a receiver that checks them
//! ([`super::frame::decode`]), queues them for its reader (bounded) and rings the reader's
//! wake-up. Everything that arrives is counted: queued, rejected by reason, or dropped because
//! the reader's queue was full.

use super::arrival::ArrivalSignal;
use super::frame::{self, Frame, FrameKind, RejectReason, FRAME_HEADER, MAX_FRAME_PAYLOAD};
use crate::TransportError;
use std::cell::RefCell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// Publishes frames on one key.
pub struct FrameSender {
    publisher: zenoh::pubsub::Publisher<'static>,
    key: String,
    run_tag: u64,
    link: u32,
    sent: u64,
    buf: RefCell<[u8; FRAME_HEADER + MAX_FRAME_PAYLOAD]>,
}

impl FrameSender {
    pub(super) fn declare(
        session: &zenoh::Session,
        key: &str,
        run_tag: u64,
        link: u32,
    ) -> Result<Self, TransportError> {
        Self::declare_with(session, key, run_tag, link, CongestionControl::Drop)
    }

    /// A sender that never drops: a full queue waits (lock-step, control frames), so that an
    /// end-of-step marker always follows the step's payloads on the same key.
    pub(super) fn declare_reliable(
        session: &zenoh::Session,
        key: &str,
        run_tag: u64,
        link: u32,
    ) -> Result<Self, TransportError> {
        Self::declare_with(session, key, run_tag, link, CongestionControl::Block)
    }

    fn declare_with(
        session: &zenoh::Session,
        key: &str,
        run_tag: u64,
        link: u32,
        congestion: CongestionControl,
    ) -> Result<Self, TransportError> {
        let publisher = session
            .declare_publisher(key.to_string())
            .congestion_control(congestion)
            .priority(Priority::RealTime)
            // Not express: Zenoh batches only what queues up behind a write in progress, so a
            // lone frame leaves at once (the same latency, BENCHMARKS.md), while the frames of
            // 100 links at 1 kHz share writes; express frames, one write each, lost 86 % of them
            // (`coop bench netem --across-veth`).
            .express(false)
            .wait()
            .map_err(|e| TransportError::Port {
                service: key.to_string(),
                port: "zenoh publisher",
                reason: e.to_string(),
            })?;
        Ok(Self {
            publisher,
            key: key.to_string(),
            run_tag,
            link,
            sent: 0,
            buf: RefCell::new([0; FRAME_HEADER + MAX_FRAME_PAYLOAD]),
        })
    }

    fn put(&mut self, kind: FrameKind, step: u64, payload: &[u8]) -> Result<(), TransportError> {
        if payload.len() > MAX_FRAME_PAYLOAD {
            return Err(TransportError::Send {
                service: self.key.clone(),
                reason: format!(
                    "payload of {} bytes, a frame carries at most {MAX_FRAME_PAYLOAD}",
                    payload.len()
                ),
            });
        }
        let mut buf = self.buf.borrow_mut();
        let n = frame::encode(&mut buf[..], kind, self.run_tag, self.link, step, payload);
        self.publisher
            .put(&buf[..n])
            .wait()
            .map_err(|e| TransportError::Send {
                service: self.key.clone(),
                reason: e.to_string(),
            })?;
        self.sent += 1;
        Ok(())
    }

    /// Publishes one payload (its frame's step field is this sender's frame count).
    pub fn send_payload(&mut self, payload: &[u8]) -> Result<(), TransportError> {
        let n = self.sent;
        self.put(FrameKind::Payload, n, payload)
    }

    /// Publishes the end of step `step`: everything of that step was sent before it.
    pub fn send_end_of_step(&mut self, step: u64) -> Result<(), TransportError> {
        self.put(FrameKind::EndOfStep, step, &[])
    }

    /// Publishes a control frame (launcher to launcher).
    pub fn send_control(&mut self, step: u64, payload: &[u8]) -> Result<(), TransportError> {
        self.put(FrameKind::Control, step, payload)
    }

    /// Frames published so far.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Whether some subscriber (another process's receiver) matches this key now: best-effort
    /// frames published before the peers are connected are simply not delivered.
    pub fn has_subscribers(&self) -> bool {
        self.publisher
            .matching_status()
            .wait()
            .is_ok_and(|m| m.matching())
    }

    /// Waits up to `timeout` until some subscriber matches this key; false if none did. Zenoh
    /// delivers a frame only to the subscribers it knows of when the frame is published, even a
    /// reliable one: lock-step waits for this before its first step.
    pub fn wait_for_subscribers(&self, timeout: Duration) -> Result<bool, TransportError> {
        let deadline = Instant::now() + timeout;
        let listener =
            self.publisher
                .matching_listener()
                .wait()
                .map_err(|e| TransportError::Port {
                    service: self.key.clone(),
                    port: "zenoh matching listener",
                    reason: e.to_string(),
                })?;
        // Checked after the listener exists: a match before it is not reported by it.
        if self.has_subscribers() {
            return Ok(true);
        }
        while let Ok(Some(status)) = listener.recv_deadline(deadline) {
            if status.matching() {
                return Ok(true);
            }
        }
        Ok(self.has_subscribers())
    }
}

/// What a receiver saw (updated by Zenoh's threads, read by anyone).
#[derive(Debug, Default)]
pub struct FrameCounters {
    pub queued: AtomicU64,
    /// Dropped because the reader's queue was full.
    pub overflow: AtomicU64,
    pub rejected: [AtomicU64; RejectReason::COUNT],
}

impl FrameCounters {
    /// Rejected frames in all.
    pub fn rejected_total(&self) -> u64 {
        self.rejected
            .iter()
            .map(|r| r.load(Ordering::Relaxed))
            .sum()
    }

    /// Rejections per reason, named, for reports.
    pub fn rejected_by_reason(&self) -> Vec<(&'static str, u64)> {
        RejectReason::ALL
            .iter()
            .map(|r| (r.name(), self.rejected[*r as usize].load(Ordering::Relaxed)))
            .filter(|(_, n)| *n > 0)
            .collect()
    }
}

/// Receives frames of one link on one key expression.
pub struct FrameReceiver {
    _subscriber: zenoh::pubsub::Subscriber<()>,
    queue: Receiver<Frame>,
    counters: Arc<FrameCounters>,
}

impl FrameReceiver {
    pub(super) fn declare(
        session: &zenoh::Session,
        key: &str,
        run_tag: u64,
        link: u32,
        capacity: usize,
        arrival: Option<ArrivalSignal>,
    ) -> Result<Self, TransportError> {
        let (tx, queue) = sync_channel::<Frame>(capacity.max(1));
        let counters = Arc::new(FrameCounters::default());
        let seen = counters.clone();
        let subscriber = session
            .declare_subscriber(key.to_string())
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                match frame::decode(&bytes, run_tag, link) {
                    Ok(f) => match tx.try_send(f) {
                        Ok(()) => {
                            seen.queued.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                            seen.overflow.fetch_add(1, Ordering::Relaxed);
                        }
                    },
                    Err(reason) => {
                        seen.rejected[reason as usize].fetch_add(1, Ordering::Relaxed);
                    }
                }
                if let Some(a) = &arrival {
                    a.notify();
                }
            })
            .wait()
            .map_err(|e| TransportError::Port {
                service: key.to_string(),
                port: "zenoh subscriber",
                reason: e.to_string(),
            })?;
        Ok(Self {
            _subscriber: subscriber,
            queue,
            counters,
        })
    }

    /// The next queued frame, if any (never blocks).
    pub fn try_receive(&self) -> Option<Frame> {
        self.queue.try_recv().ok()
    }

    /// Waits up to `timeout` for the next frame.
    pub fn receive_timeout(&self, timeout: std::time::Duration) -> Option<Frame> {
        self.queue.recv_timeout(timeout).ok()
    }

    /// What this receiver saw so far.
    pub fn counters(&self) -> &FrameCounters {
        &self.counters
    }
}

impl super::ZenohNode {
    /// A sender that never drops (see [`FrameSender::declare_reliable`]).
    pub fn reliable_frame_sender(
        &self,
        suffix: &str,
        link: u32,
    ) -> Result<FrameSender, TransportError> {
        FrameSender::declare_reliable(&self.session, &self.key(suffix), self.run_tag, link)
    }
}
