//! The emulator's sockets and 1 kHz cycle: one TCP client at a time on the command port (single
//! point of control), states streamed over UDP from the socket that receives the commands.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use coop_agents::MechanicalModel;

use super::robot::{EmulatedRobot, FlangePose, Reply};
use super::{EmulatorConfig, EmulatorReport, SessionReport, VersionPolicy, PANDA_FCI_URDF};
use crate::franka::wire::status::ConnectStatus;
use crate::franka::wire::tcp::{Command, MessageHeader, Request, ResponseHead, HEADER_SIZE};
use crate::franka::wire::{ProtocolVersion, RobotCommand, MAX_STATE_SIZE};

/// Live counters other threads may read while the emulator runs.
#[derive(Debug, Default)]
pub struct LiveCounters {
    /// Completed TCP sessions.
    pub sessions_done: AtomicU64,
    /// Clients that completed Connect.
    pub connects: AtomicU64,
    /// Motions that ended (finished, stopped or by reflex).
    pub motions_ended: AtomicU64,
}

struct Session {
    stream: TcpStream,
    peer: SocketAddr,
    rx: Vec<u8>,
    tx: Vec<u8>,
    /// Set by Connect.
    version: Option<ProtocolVersion>,
    udp_peer: Option<SocketAddr>,
    started: Instant,
    states_sent: u64,
}

impl Session {
    fn new(stream: TcpStream, peer: SocketAddr) -> std::io::Result<Self> {
        stream.set_nonblocking(true)?;
        stream.set_nodelay(true)?;
        Ok(Session {
            stream,
            peer,
            rx: Vec::with_capacity(4096),
            tx: Vec::with_capacity(64 * 1024),
            version: None,
            udp_peer: None,
            started: Instant::now(),
            states_sent: 0,
        })
    }

    /// Read available bytes; false when the client closed.
    fn read(&mut self) -> bool {
        let mut chunk = [0u8; 4096];
        loop {
            match self.stream.read(&mut chunk) {
                Ok(0) => return false,
                Ok(n) => self.rx.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => return true,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => return false,
            }
        }
    }

    /// Write queued bytes; false when the client is gone.
    fn flush(&mut self) -> bool {
        while !self.tx.is_empty() {
            match self.stream.write(&self.tx) {
                Ok(0) => return false,
                Ok(n) => {
                    self.tx.drain(..n);
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => return true,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => return false,
            }
        }
        true
    }

    fn queue(&mut self, version: ProtocolVersion, reply: &Reply) {
        let head = ResponseHead {
            command: reply.command,
            command_id: reply.command_id,
            status: reply.status,
            server_version: None,
        };
        let tail: &[u8] = if reply.with_urdf {
            PANDA_FCI_URDF.as_bytes()
        } else {
            &[]
        };
        let mut buf = Vec::new();
        if head.encode(version, tail, &mut buf).is_ok() {
            self.tx.extend_from_slice(&buf);
        }
    }
}

/// Run the emulator on this thread until `stop` is set or `config.duration` has passed.
pub fn run<M: MechanicalModel<7, 7, 2> + FlangePose>(
    config: &EmulatorConfig,
    model: M,
    listener: TcpListener,
    stop: &AtomicBool,
    live: &Arc<LiveCounters>,
) -> std::io::Result<EmulatorReport> {
    listener.set_nonblocking(true)?;
    // The robot's controller is a real-time system; get as close as this machine allows.
    let _ = crate::franka::realtime::set_current_thread_fifo(5);
    let udp = UdpSocket::bind(SocketAddr::new(config.bind, 0))?;
    udp.set_nonblocking(true)?;
    let initial_version = match config.version {
        VersionPolicy::Fixed(v) => v,
        VersionPolicy::Auto => ProtocolVersion::V10,
    };
    let mut robot = EmulatedRobot::new(model, config.q_start, initial_version, config.limits);
    let mut session: Option<Session> = None;
    let mut report = EmulatorReport::default();
    let mut replies: Vec<Reply> = Vec::with_capacity(16);
    let mut state_buf = [0u8; MAX_STATE_SIZE];
    let mut datagram = [0u8; 512];
    let period = Duration::from_millis(1);
    let start = Instant::now();
    let mut next = start;

    while !stop.load(Ordering::Relaxed) && config.duration.is_none_or(|d| start.elapsed() < d) {
        // 1. Accept one client at a time (single point of control); later ones wait in the
        //    listen backlog until the current client leaves.
        if session.is_none() {
            match listener.accept() {
                Ok((stream, peer)) => session = Some(Session::new(stream, peer)?),
                Err(e) if e.kind() == ErrorKind::WouldBlock => {}
                Err(e) => return Err(e),
            }
        }

        // 2. TCP requests.
        let mut closed = false;
        if let Some(s) = session.as_mut() {
            closed = !s.read();
            while s.rx.len() >= HEADER_SIZE {
                let Ok(header) = MessageHeader::decode(&s.rx) else {
                    closed = true;
                    break;
                };
                let size = header.size as usize;
                if s.rx.len() < size {
                    break;
                }
                let payload = s.rx[HEADER_SIZE..size].to_vec();
                s.rx.drain(..size);
                match s.version {
                    None => {
                        // Connect has the same number and payload in every version.
                        match Request::decode(&header, &payload, ProtocolVersion::V5) {
                            Ok(Request::Connect { version, udp_port }) => {
                                let accepted =
                                    match (config.version, ProtocolVersion::from_number(version)) {
                                        (VersionPolicy::Fixed(v), Some(asked)) if v == asked => {
                                            Some(v)
                                        }
                                        (VersionPolicy::Auto, Some(asked)) => Some(asked),
                                        _ => None,
                                    };
                                let server = accepted.unwrap_or(initial_version);
                                let status = if accepted.is_some() {
                                    ConnectStatus::Success
                                } else {
                                    ConnectStatus::IncompatibleLibraryVersion
                                };
                                let head = ResponseHead {
                                    command: Command::Connect,
                                    command_id: header.command_id,
                                    status: status.to_u8(server).unwrap_or(1),
                                    server_version: Some(server.number()),
                                };
                                let mut buf = Vec::new();
                                let _ = head.encode(server, &[], &mut buf);
                                s.tx.extend_from_slice(&buf);
                                if let Some(v) = accepted {
                                    s.version = Some(v);
                                    s.udp_peer = Some(SocketAddr::new(s.peer.ip(), udp_port));
                                    robot.version = v;
                                    live.connects.fetch_add(1, Ordering::Relaxed);
                                } else {
                                    report.rejected_versions.push(version);
                                }
                            }
                            _ => closed = true,
                        }
                    }
                    Some(v) => match Request::decode(&header, &payload, v) {
                        Ok(request) => {
                            robot.handle_request(header.command_id, &request, &mut replies)
                        }
                        Err(e) => report.protocol_errors.push(e.to_string()),
                    },
                }
            }
            if let Some(v) = s.version {
                for r in replies.drain(..) {
                    s.queue(v, &r);
                }
            }
            closed |= !s.flush();
        }
        if closed {
            if let Some(s) = session.take() {
                robot.on_disconnect();
                report.sessions.push(SessionReport::from_robot(
                    &robot,
                    s.version,
                    s.started.elapsed(),
                    s.states_sent,
                ));
                robot.stats = Default::default();
                robot.reflexes.clear();
                robot.motions_started = 0;
                robot.motions_finished = 0;
                live.sessions_done.fetch_add(1, Ordering::Relaxed);
            }
        }

        // 3. Real-time commands.
        let version = session.as_ref().and_then(|s| s.version);
        loop {
            match udp.recv_from(&mut datagram) {
                Ok((n, from)) => match (version, session.as_ref().and_then(|s| s.udp_peer)) {
                    (Some(v), Some(peer)) if from.ip() == peer.ip() => {
                        match RobotCommand::decode(&datagram[..n], v) {
                            Ok(c) => robot.on_command(c),
                            Err(_) => robot.on_malformed(),
                        }
                    }
                    _ => robot.on_malformed(),
                },
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                // ICMP port unreachable from a vanished client surfaces here on Linux.
                Err(_) => break,
            }
        }

        // 4. One robot cycle, then the state, then final Move replies.
        robot.cycle(&mut replies);
        if let Some(s) = session.as_mut() {
            if let (Some(v), Some(peer)) = (s.version, s.udp_peer) {
                if let Ok(n) = robot.state().encode(v, &mut state_buf) {
                    if udp.send_to(&state_buf[..n], peer).is_ok() {
                        s.states_sent += 1;
                    }
                }
                for r in replies.drain(..) {
                    s.queue(v, &r);
                }
                let _ = s.flush();
            }
        }
        replies.clear();
        live.motions_ended
            .store(robot.motions_ended_total, Ordering::Relaxed);

        // 5. Pace at 1 kHz on absolute deadlines, but never give the client less than one
        //    period after a state to answer it: when a cycle overruns (slow machine, debug
        //    build) the emulator slows down instead of counting the client's commands as lost.
        let sent_at = Instant::now();
        if sent_at > next + period {
            report.overrun_cycles += 1;
        }
        next = (next + period).max(sent_at + period);
        std::thread::sleep(next - sent_at);
    }

    if let Some(s) = session.take() {
        robot.on_disconnect();
        report.sessions.push(SessionReport::from_robot(
            &robot,
            s.version,
            s.started.elapsed(),
            s.states_sent,
        ));
    }
    report.duration = start.elapsed();
    report.final_q = robot.plant.q.into();
    Ok(report)
}
