//! One TCP connection of an emulated server (the FCI command port, the gripper port), with every
//! resource it can cost bounded: a receive buffer that holds at most one maximal message plus a
//! read chunk, a send buffer with a cap (requests are not read while it is full, so a client that
//! never reads cannot grow it), a stall deadline for a client that does not take our bytes, and
//! TCP keep-alive (idle 1 s, 3 probes 1 s apart, as libfranka sets on its side) for a peer that
//! vanished without closing.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

/// Bounds of every connection of an emulated server.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConnectionLimits {
    /// A new connection must complete its Connect within this time.
    pub handshake_timeout: Duration,
    /// A connection whose queued replies the client does not take for this long is closed.
    pub write_stall_timeout: Duration,
    /// Connections waiting for their Connect at the same time; more are closed at once.
    pub max_pending: usize,
    /// Replies queued for one client; requests are not read while this much is waiting.
    pub max_tx_bytes: usize,
    /// Largest request accepted (header included); a larger `size` field closes the connection.
    pub max_request_bytes: usize,
    /// Malformed requests tolerated on one connection before it is closed.
    pub max_protocol_errors: u32,
}

impl Default for ConnectionLimits {
    /// 2 s handshake and stall deadlines, 8 pending connections, 256 KiB of replies, 4 KiB
    /// requests (the largest FCI request is 428 bytes), 64 malformed requests.
    fn default() -> Self {
        ConnectionLimits {
            handshake_timeout: Duration::from_secs(2),
            write_stall_timeout: Duration::from_secs(2),
            max_pending: 8,
            max_tx_bytes: 256 * 1024,
            max_request_bytes: 4096,
            max_protocol_errors: 64,
        }
    }
}

/// Why a connection ended (for the report).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloseReason {
    /// The client closed or reset it.
    PeerClosed,
    /// No Connect within [`ConnectionLimits::handshake_timeout`].
    HandshakeTimeout,
    /// The client did not take queued replies for [`ConnectionLimits::write_stall_timeout`].
    NotReading,
    /// A request's size field exceeded [`ConnectionLimits::max_request_bytes`] or was below the
    /// header, or the first request was not a Connect.
    Framing,
    /// More than [`ConnectionLimits::max_protocol_errors`] malformed requests.
    ProtocolErrors,
    /// The client asked for a protocol version the server does not speak.
    VersionRefused,
    /// Another client completed its Connect first.
    Superseded,
    /// The emulator stopped.
    Shutdown,
}

/// A framed TCP connection with bounded buffers.
#[derive(Debug)]
pub struct Connection {
    stream: TcpStream,
    pub peer: SocketAddr,
    rx: Vec<u8>,
    tx: Vec<u8>,
    pub opened: Instant,
    /// When the client last took bytes from us (or when `tx` became non-empty).
    last_progress: Instant,
    /// Largest `tx` length seen (bytes).
    pub tx_peak: usize,
    /// Malformed requests so far.
    pub protocol_errors: u32,
    limits: ConnectionLimits,
}

/// A request size field that cannot be honoured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameError {
    pub size: u64,
}

impl Connection {
    /// Wrap an accepted stream: non-blocking, no Nagle, keep-alive on.
    pub fn new(
        stream: TcpStream,
        peer: SocketAddr,
        limits: ConnectionLimits,
    ) -> std::io::Result<Self> {
        stream.set_nonblocking(true)?;
        stream.set_nodelay(true)?;
        set_keepalive(&stream)?;
        let now = Instant::now();
        Ok(Connection {
            stream,
            peer,
            rx: Vec::with_capacity(limits.max_request_bytes + READ_CHUNK),
            tx: Vec::with_capacity(4096),
            opened: now,
            last_progress: now,
            tx_peak: 0,
            protocol_errors: 0,
            limits,
        })
    }

    /// Read what has arrived, at most one chunk beyond a maximal request, and nothing while the
    /// send buffer is full (back-pressure: the client's own send then blocks). False when the
    /// client closed.
    pub fn read(&mut self) -> bool {
        let mut chunk = [0u8; READ_CHUNK];
        while self.tx.len() < self.limits.max_tx_bytes
            && self.rx.len() < self.limits.max_request_bytes
        {
            match self.stream.read(&mut chunk) {
                Ok(0) => return false,
                Ok(n) => self.rx.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => return true,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => return false,
            }
        }
        true
    }

    /// Length of the complete message at the front of the receive buffer, if there is one.
    /// `size_at` is the offset of the little-endian u32 total-size field, `header` the header
    /// length.
    pub fn frame(&self, size_at: usize, header: usize) -> Result<Option<usize>, FrameError> {
        if self.rx.len() < header {
            return Ok(None);
        }
        let mut b = [0u8; 4];
        b.copy_from_slice(&self.rx[size_at..size_at + 4]);
        let size = u32::from_le_bytes(b) as usize;
        if size < header || size > self.limits.max_request_bytes {
            return Err(FrameError { size: size as u64 });
        }
        Ok((self.rx.len() >= size).then_some(size))
    }

    /// The received bytes (a complete frame at the front after [`Connection::frame`]).
    pub fn received(&self) -> &[u8] {
        &self.rx
    }

    /// Drop the first `n` received bytes.
    pub fn consume(&mut self, n: usize) {
        self.rx.drain(..n.min(self.rx.len()));
    }

    /// Queue a reply. Replies are only produced for requests read, and requests are not read
    /// while the buffer is full, so the buffer exceeds its cap by at most one reply.
    pub fn queue(&mut self, bytes: &[u8]) {
        if self.tx.is_empty() {
            self.last_progress = Instant::now();
        }
        self.tx.extend_from_slice(bytes);
        self.tx_peak = self.tx_peak.max(self.tx.len());
    }

    /// Bytes waiting to be sent.
    pub fn pending_tx(&self) -> usize {
        self.tx.len()
    }

    /// Write what the socket takes. `Err` when the client is gone or has not taken our bytes for
    /// the stall timeout.
    pub fn flush(&mut self, now: Instant) -> Result<(), CloseReason> {
        while !self.tx.is_empty() {
            match self.stream.write(&self.tx) {
                Ok(0) => return Err(CloseReason::PeerClosed),
                Ok(n) => {
                    self.tx.drain(..n);
                    self.last_progress = now;
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => return Err(CloseReason::PeerClosed),
            }
        }
        if !self.tx.is_empty() && now - self.last_progress > self.limits.write_stall_timeout {
            return Err(CloseReason::NotReading);
        }
        Ok(())
    }

    /// Count a malformed request; `Err` once there were too many.
    pub fn protocol_error(&mut self) -> Result<(), CloseReason> {
        self.protocol_errors += 1;
        if self.protocol_errors > self.limits.max_protocol_errors {
            Err(CloseReason::ProtocolErrors)
        } else {
            Ok(())
        }
    }
}

const READ_CHUNK: usize = 4096;

/// TCP keep-alive as libfranka configures its end (`src/network.cpp`): idle 1 s, interval 1 s,
/// 3 probes, so a peer that vanished is noticed within about 4 s.
fn set_keepalive(stream: &TcpStream) -> std::io::Result<()> {
    let fd = stream.as_raw_fd();
    let set = |level: libc::c_int, name: libc::c_int, value: libc::c_int| {
        // SAFETY: `fd` is an open socket owned by `stream` for the duration of the call; the
        // option value is a properly sized, initialised c_int that the kernel only reads.
        let rc = unsafe {
            libc::setsockopt(
                fd,
                level,
                name,
                (&value as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        if rc == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    };
    set(libc::SOL_SOCKET, libc::SO_KEEPALIVE, 1)?;
    set(libc::IPPROTO_TCP, libc::TCP_KEEPIDLE, 1)?;
    set(libc::IPPROTO_TCP, libc::TCP_KEEPINTVL, 1)?;
    set(libc::IPPROTO_TCP, libc::TCP_KEEPCNT, 3)
}
