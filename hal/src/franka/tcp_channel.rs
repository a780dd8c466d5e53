//! Client side of the FCI TCP link: framed requests, responses matched by command id.
//!
//! The stream is non-blocking after Connect, so the 1 kHz loop can poll it (libfranka checks
//! the link every cycle) without waiting. Buffers are allocated once; polling in the loop does
//! not allocate while messages stay within their capacity.

use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use super::error::FrankaError;
use super::wire::tcp::{Command, MessageHeader, Request, ResponseHead, HEADER_SIZE};
use super::wire::ProtocolVersion;

const PENDING_SLOTS: usize = 16;

pub(crate) struct TcpChannel {
    stream: TcpStream,
    version: ProtocolVersion,
    rx: Vec<u8>,
    tx: Vec<u8>,
    next_id: u32,
    pending: [Option<ResponseHead>; PENDING_SLOTS],
    /// Variable tail of the newest GetRobotModel / LoadModelLibrary response.
    pub model_tail: Option<Vec<u8>>,
}

impl TcpChannel {
    pub fn new(stream: TcpStream, version: ProtocolVersion) -> Self {
        TcpChannel {
            stream,
            version,
            rx: Vec::with_capacity(64 * 1024),
            tx: Vec::with_capacity(1024),
            next_id: 0,
            pending: [None; PENDING_SLOTS],
            model_tail: None,
        }
    }

    pub fn set_nonblocking(&self, on: bool) -> Result<(), FrankaError> {
        self.stream
            .set_nonblocking(on)
            .map_err(FrankaError::net("setting TCP blocking mode"))
    }

    /// Send a request; returns its command id.
    pub fn send(&mut self, request: &Request) -> Result<u32, FrankaError> {
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        request.encode(self.version, id, &mut self.tx)?;
        let mut written = 0;
        let deadline = Instant::now() + Duration::from_secs(1);
        while written < self.tx.len() {
            match self.stream.write(&self.tx[written..]) {
                Ok(0) => return Err(FrankaError::ConnectionClosed),
                Ok(n) => written += n,
                Err(e) if e.kind() == ErrorKind::WouldBlock && Instant::now() < deadline => {
                    std::thread::yield_now()
                }
                Err(e) => {
                    return Err(FrankaError::Network {
                        context: "sending a TCP request",
                        source: e,
                    })
                }
            }
        }
        Ok(id)
    }

    /// Read what has arrived and file complete responses. Never waits on a non-blocking stream.
    pub fn poll(&mut self) -> Result<(), FrankaError> {
        let mut chunk = [0u8; 2048];
        loop {
            match self.stream.read(&mut chunk) {
                Ok(0) => return Err(FrankaError::ConnectionClosed),
                Ok(n) => {
                    self.rx.extend_from_slice(&chunk[..n]);
                    if n < chunk.len() {
                        break;
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock || e.kind() == ErrorKind::TimedOut => {
                    break
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(FrankaError::Network {
                        context: "receiving from TCP",
                        source: e,
                    })
                }
            }
        }
        self.parse()
    }

    fn parse(&mut self) -> Result<(), FrankaError> {
        while self.rx.len() >= HEADER_SIZE {
            let header = MessageHeader::decode(&self.rx)?;
            let size = header.size as usize;
            if self.rx.len() < size {
                break;
            }
            let (head, tail) = ResponseHead::decode(&self.rx[..size], self.version)?;
            if matches!(
                head.command,
                Command::GetRobotModel | Command::LoadModelLibrary
            ) {
                self.model_tail = Some(tail.to_vec());
            }
            // A second response for an id already waiting is dropped, like libfranka.
            if !self
                .pending
                .iter()
                .flatten()
                .any(|p| p.command_id == head.command_id && p.command == head.command)
            {
                if let Some(slot) = self.pending.iter_mut().find(|p| p.is_none()) {
                    *slot = Some(head);
                }
            }
            self.rx.drain(..size);
        }
        Ok(())
    }

    /// Take a filed response for `(command, id)` if there is one.
    pub fn take(&mut self, command: Command, id: u32) -> Option<ResponseHead> {
        let slot = self
            .pending
            .iter_mut()
            .find(|p| matches!(p, Some(h) if h.command == command && h.command_id == id))?;
        slot.take()
    }

    /// Wait for the response to `(command, id)` for at most `timeout`, calling `between` between
    /// polls (the client drains robot states there, so the UDP buffer does not overflow).
    pub fn wait(
        &mut self,
        command: Command,
        id: u32,
        timeout: Duration,
        mut between: impl FnMut() -> Result<(), FrankaError>,
    ) -> Result<ResponseHead, FrankaError> {
        let start = Instant::now();
        loop {
            self.poll()?;
            if let Some(h) = self.take(command, id) {
                return Ok(h);
            }
            if start.elapsed() >= timeout {
                return Err(FrankaError::ResponseTimeout {
                    command: command.name(),
                    waited_ms: timeout.as_millis() as u64,
                });
            }
            between()?;
        }
    }
}
