//! A TCP port with a single point of control, as the robot's: connections are accepted while no
//! client controls the port, each must complete its Connect within the handshake deadline (so a
//! client that connects and sends nothing holds nothing), the first to complete it becomes the
//! controlling client and the listener closes, so that a second client is refused at the TCP
//! level (libfranka: "Connection to FCI refused") while the first is unaffected. When the
//! controlling client leaves, the listener opens again on the same address.

use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener};
use std::time::Instant;

use super::connection::{CloseReason, Connection, ConnectionLimits};

/// What the server's handshake decided for a pending connection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handshake {
    /// No complete Connect yet.
    Waiting,
    /// Connect accepted (its reply queued): this connection now controls the port.
    Accepted,
    /// Refused (a reply may be queued); close after a last flush.
    Refused(CloseReason),
}

/// Counts of what the port did with connections.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PortCounters {
    pub accepted: u64,
    /// Closed at once because [`ConnectionLimits::max_pending`] were already waiting.
    pub busy_closed: u64,
    pub handshake_timeouts: u64,
    pub version_refused: u64,
    /// First message not a Connect, or an impossible size field.
    pub framing_closed: u64,
    /// Pending connections closed because another client took control first.
    pub superseded: u64,
    /// Controlling clients that stopped reading our replies.
    pub not_reading: u64,
    /// Controlling clients closed after too many malformed requests.
    pub protocol_closed: u64,
    /// Cycles in which re-opening the listener failed (retried every cycle).
    pub rebind_failures: u64,
    /// Largest send buffer of any connection (bytes).
    pub tx_peak: usize,
}

impl PortCounters {
    /// Count how a connection ended.
    pub fn closed(&mut self, reason: CloseReason, tx_peak: usize) {
        self.tx_peak = self.tx_peak.max(tx_peak);
        match reason {
            CloseReason::HandshakeTimeout => self.handshake_timeouts += 1,
            CloseReason::VersionRefused => self.version_refused += 1,
            CloseReason::Framing => self.framing_closed += 1,
            CloseReason::Superseded => self.superseded += 1,
            CloseReason::NotReading => self.not_reading += 1,
            CloseReason::ProtocolErrors => self.protocol_closed += 1,
            CloseReason::PeerClosed | CloseReason::Shutdown => {}
        }
    }

    /// Connections closed for misbehaving or because another client won (not counting clients
    /// that closed by themselves).
    pub fn dropped(&self) -> u64 {
        self.busy_closed
            + self.handshake_timeouts
            + self.version_refused
            + self.framing_closed
            + self.superseded
            + self.not_reading
            + self.protocol_closed
    }

    /// One JSON object.
    pub fn to_json(&self) -> String {
        format!(
            "{{\"accepted\":{},\"busy_closed\":{},\"handshake_timeouts\":{},\"version_refused\":{},\"framing_closed\":{},\"superseded\":{},\"not_reading\":{},\"protocol_closed\":{},\"rebind_failures\":{},\"tx_peak_bytes\":{}}}",
            self.accepted,
            self.busy_closed,
            self.handshake_timeouts,
            self.version_refused,
            self.framing_closed,
            self.superseded,
            self.not_reading,
            self.protocol_closed,
            self.rebind_failures,
            self.tx_peak
        )
    }
}

/// The listening side of one single-point-of-control port.
pub struct ControlPort {
    addr: SocketAddr,
    listener: Option<TcpListener>,
    pending: Vec<Connection>,
    pub limits: ConnectionLimits,
    pub counters: PortCounters,
}

impl ControlPort {
    /// Take over a bound listener.
    pub fn new(listener: TcpListener, limits: ConnectionLimits) -> std::io::Result<Self> {
        listener.set_nonblocking(true)?;
        Ok(ControlPort {
            addr: listener.local_addr()?,
            listener: Some(listener),
            pending: Vec::with_capacity(limits.max_pending),
            limits,
            counters: PortCounters::default(),
        })
    }

    /// The bound address (kept while the listener is closed).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// True while the listener is open (no client controls the port).
    pub fn listening(&self) -> bool {
        self.listener.is_some()
    }

    /// Accept waiting connections and run the handshake on every pending one. Returns the
    /// connection that completed its Connect: the listener is then closed and the other pending
    /// connections are dropped.
    pub fn poll(
        &mut self,
        now: Instant,
        mut handshake: impl FnMut(&mut Connection) -> Handshake,
    ) -> std::io::Result<Option<Connection>> {
        if let Some(listener) = &self.listener {
            loop {
                match listener.accept() {
                    Ok((stream, peer)) => {
                        self.counters.accepted += 1;
                        if self.pending.len() >= self.limits.max_pending {
                            self.counters.busy_closed += 1;
                            continue; // dropping the stream closes it
                        }
                        match Connection::new(stream, peer, self.limits) {
                            Ok(c) => self.pending.push(c),
                            Err(_) => self.counters.busy_closed += 1,
                        }
                    }
                    Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(e)
                        if matches!(
                            e.kind(),
                            ErrorKind::Interrupted
                                | ErrorKind::ConnectionAborted
                                | ErrorKind::ConnectionReset
                        ) => {}
                    Err(e) => return Err(e),
                }
            }
        }
        let mut winner = None;
        let mut i = 0;
        while i < self.pending.len() {
            let c = &mut self.pending[i];
            let open = c.read();
            let verdict = if winner.is_some() {
                Handshake::Refused(CloseReason::Superseded)
            } else {
                handshake(c)
            };
            let verdict = match verdict {
                Handshake::Waiting if !open => Handshake::Refused(CloseReason::PeerClosed),
                Handshake::Waiting if now - c.opened > self.limits.handshake_timeout => {
                    Handshake::Refused(CloseReason::HandshakeTimeout)
                }
                v => v,
            };
            match verdict {
                Handshake::Waiting => i += 1,
                Handshake::Accepted => winner = Some(self.pending.swap_remove(i)),
                Handshake::Refused(reason) => {
                    let mut c = self.pending.swap_remove(i);
                    let _ = c.flush(now);
                    self.counters.closed(reason, c.tx_peak);
                }
            }
        }
        if winner.is_some() {
            for c in self.pending.drain(..) {
                self.counters.closed(CloseReason::Superseded, c.tx_peak);
            }
            self.listener = None;
        }
        Ok(winner)
    }

    /// The controlling client left: open the listener again on the same address. A failure
    /// (another process took the port meanwhile) is counted and retried on the next call.
    pub fn reopen(&mut self) {
        if self.listener.is_some() {
            return;
        }
        match TcpListener::bind(self.addr).and_then(|l| l.set_nonblocking(true).map(|()| l)) {
            Ok(l) => self.listener = Some(l),
            Err(_) => self.counters.rebind_failures += 1,
        }
    }

    /// Close everything pending (the emulator stops).
    pub fn shutdown(&mut self) {
        for c in self.pending.drain(..) {
            self.counters.closed(CloseReason::Shutdown, c.tx_peak);
        }
        self.listener = None;
    }
}
