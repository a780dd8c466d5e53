//! The transport seam: "send this packet on link L" and "give me the packets of link L that
//! arrived", implemented by iceoryx2 ([`Sender`], [`Receiver`]: one host, shared memory) and by
//! Zenoh ([`ZenohPacketSender`], [`ZenohPacketReceiver`]: between hosts). The network emulator
//! holds its links' ends behind these traits and does not know which transport moves them;
//! which one a link uses follows from the scenario's hosts, not from a choice at each call.
//!
//! Waking up is the other half: an iceoryx2 sender rings the reader's wake-up; a Zenoh
//! receiver rings an [`ArrivalSignal`] the reader polls beside it
//! ([`crate::wait_until_either`]).
//!
//! Lock-step needs one more thing across hosts: knowing that a step's packets are all in. On one
//! host the launcher's barrier gives it (every agent acked step k before the emulator is ticked
//! for k + 1); between hosts the sender closes each step with a marker on the same ordered key
//! ([`PacketSender::end_of_step`]) and the receiver says when it has it
//! ([`PacketReceiver::step_complete`]).

use crate::zenoh::{
    ArrivalSignal, FrameKind, FrameReceiver, FrameSender, ZenohNode, MAX_FRAME_PAYLOAD,
};
use crate::{Receiver, Sender, TransportError, ZeroCopySend};
use std::fmt::Debug;
use std::marker::PhantomData;

/// A payload that can cross hosts: a fixed-size encoding, and a decoder that never panics.
pub trait FramePayload: Copy {
    /// Encoded length (bytes), at most [`MAX_FRAME_PAYLOAD`].
    const LEN: usize;
    fn encode(&self, out: &mut [u8]);
    /// `None` for bytes that are not a valid payload (counted as rejected by the receiver).
    fn decode(bytes: &[u8]) -> Option<Self>;
}

/// The writing end of one directed link.
pub trait PacketSender<T> {
    fn send(&mut self, value: T) -> Result<(), TransportError>;
    /// Lock-step: everything of step `k` was sent on this link.
    fn end_of_step(&mut self, _k: u64) -> Result<(), TransportError> {
        Ok(())
    }
}

/// The reading end of one directed link.
pub trait PacketReceiver<T> {
    /// The next packet that arrived, if any (never blocks).
    fn try_receive(&mut self) -> Result<Option<T>, TransportError>;
    /// Lock-step: whether everything the sender sent up to step `k` has arrived.
    fn step_complete(&self, _k: u64) -> bool {
        true
    }
    /// Frames refused on this link so far (another run, another link, undecodable).
    fn rejected(&self) -> u64 {
        0
    }
    /// Frames dropped because the reader's queue was full, so far.
    fn overflowed(&self) -> u64 {
        0
    }
}

impl<T: ZeroCopySend + Debug + Copy + 'static> PacketSender<T> for Sender<T> {
    fn send(&mut self, value: T) -> Result<(), TransportError> {
        Sender::send(self, value).map(|_| ())
    }
}

impl<T: ZeroCopySend + Debug + Copy + 'static> PacketReceiver<T> for Receiver<T> {
    fn try_receive(&mut self) -> Result<Option<T>, TransportError> {
        Receiver::try_receive(self)
    }
}

/// A link's writing end on Zenoh.
pub struct ZenohPacketSender<T> {
    frames: FrameSender,
    buf: [u8; MAX_FRAME_PAYLOAD],
    _payload: PhantomData<T>,
}

impl<T: FramePayload> ZenohPacketSender<T> {
    /// Real time: packets are dropped under congestion rather than queued behind a stalled
    /// network (the receiving emulator counts the gap in sequence numbers as losses).
    pub fn best_effort(node: &ZenohNode, key: &str, link: u32) -> Result<Self, TransportError> {
        Self::wrap(node.frame_sender(key, link)?)
    }

    /// Lock-step: nothing is dropped, and markers follow the step's packets.
    pub fn reliable(node: &ZenohNode, key: &str, link: u32) -> Result<Self, TransportError> {
        Self::wrap(node.reliable_frame_sender(key, link)?)
    }

    fn wrap(frames: FrameSender) -> Result<Self, TransportError> {
        const { assert!(T::LEN <= MAX_FRAME_PAYLOAD) };
        Ok(Self {
            frames,
            buf: [0; MAX_FRAME_PAYLOAD],
            _payload: PhantomData,
        })
    }

    /// Frames published so far.
    pub fn sent(&self) -> u64 {
        self.frames.sent()
    }

    /// Waits up to `timeout` until the other end's receiver is known here (see
    /// [`FrameSender::wait_for_subscribers`]); false if it was not.
    pub fn wait_for_receiver(&self, timeout: std::time::Duration) -> Result<bool, TransportError> {
        self.frames.wait_for_subscribers(timeout)
    }
}

impl<T: FramePayload> PacketSender<T> for ZenohPacketSender<T> {
    fn send(&mut self, value: T) -> Result<(), TransportError> {
        value.encode(&mut self.buf[..T::LEN]);
        let Self { frames, buf, .. } = self;
        frames.send_payload(&buf[..T::LEN])
    }

    fn end_of_step(&mut self, k: u64) -> Result<(), TransportError> {
        self.frames.send_end_of_step(k)
    }
}

/// A link's reading end on Zenoh.
pub struct ZenohPacketReceiver<T> {
    frames: FrameReceiver,
    /// The last step the sender closed with a marker.
    closed: Option<u64>,
    undecodable: u64,
    _payload: PhantomData<T>,
}

impl<T: FramePayload> ZenohPacketReceiver<T> {
    /// Receives link `link` on `key`, holding at most `capacity` packets until read, ringing
    /// `arrival` after each.
    pub fn new(
        node: &ZenohNode,
        key: &str,
        link: u32,
        capacity: usize,
        arrival: ArrivalSignal,
    ) -> Result<Self, TransportError> {
        Ok(Self {
            frames: node.frame_receiver(key, link, capacity, Some(arrival))?,
            closed: None,
            undecodable: 0,
            _payload: PhantomData,
        })
    }

    /// The frame counters (queued, overflow, rejected by reason).
    pub fn frames(&self) -> &FrameReceiver {
        &self.frames
    }
}

impl<T: FramePayload> PacketReceiver<T> for ZenohPacketReceiver<T> {
    fn try_receive(&mut self) -> Result<Option<T>, TransportError> {
        while let Some(f) = self.frames.try_receive() {
            match f.kind {
                FrameKind::Payload => match T::decode(f.payload()) {
                    Some(v) => return Ok(Some(v)),
                    None => self.undecodable += 1,
                },
                FrameKind::EndOfStep => {
                    self.closed = Some(self.closed.map_or(f.step, |c| c.max(f.step)));
                }
                // Control frames belong on control keys; here they are noise.
                FrameKind::Control => self.undecodable += 1,
            }
        }
        Ok(None)
    }

    fn step_complete(&self, k: u64) -> bool {
        self.closed.is_some_and(|c| c >= k)
    }

    fn rejected(&self) -> u64 {
        self.undecodable + self.frames.counters().rejected_total()
    }

    fn overflowed(&self) -> u64 {
        self.frames
            .counters()
            .overflow
            .load(std::sync::atomic::Ordering::Relaxed)
    }
}
