//! The emulator's sockets and 1 kHz cycle: the command port with a single point of control
//! ([`ControlPort`]: a second client is refused while one controls the robot), states streamed
//! over UDP from the socket that receives the commands.

use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use coop_agents::MechanicalModel;

use super::connection::{CloseReason, Connection};
use super::gripper::{GripperReply, SimulatedHand, STATE_PERIOD_CYCLES};
use super::kinematics::FlangePose;
use super::port::{ControlPort, Handshake};
use super::robot::{EmulatedRobot, Reply};
use super::{EmulatorConfig, EmulatorReport, SessionReport, VersionPolicy, PANDA_FCI_URDF};
use crate::franka::wire::gripper::{
    encode_response, GripperRequest, GRIPPER_HEADER_SIZE, GRIPPER_SIZE_FIELD, GRIPPER_STATE_SIZE,
};
use crate::franka::wire::status::ConnectStatus;
use crate::franka::wire::tcp::{Command, MessageHeader, Request, ResponseHead, HEADER_SIZE};
use crate::franka::wire::{ProtocolVersion, RobotCommand, MAX_STATE_SIZE};

/// Offset of the total-size field in the FCI TCP header.
const SIZE_FIELD: usize = 8;
/// Total size of a Connect request (header + version + UDP port), the same in every version.
const CONNECT_SIZE: usize = HEADER_SIZE + 4;
/// Protocol-error texts kept in the report (the rest are only counted).
pub const KEPT_PROTOCOL_ERRORS: usize = 32;

/// Live counters other threads may read while the emulator runs.
#[derive(Debug, Default)]
pub struct LiveCounters {
    /// Completed TCP sessions of controlling clients.
    pub sessions_done: AtomicU64,
    /// Clients that completed Connect.
    pub connects: AtomicU64,
    /// Motions that ended (finished, stopped or by reflex).
    pub motions_ended: AtomicU64,
    /// Connections closed without becoming the controlling client (handshake timeout, refused
    /// version, framing, superseded) or dropped as controlling client for misbehaving.
    pub connections_dropped: AtomicU64,
    /// A client controls the robot (the command port refuses others).
    pub controlled: AtomicBool,
}

/// The controlling client.
struct Session {
    conn: Connection,
    version: ProtocolVersion,
    udp_peer: SocketAddr,
    started: Instant,
    states_sent: u64,
}

fn queue_reply(conn: &mut Connection, version: ProtocolVersion, reply: &Reply, buf: &mut Vec<u8>) {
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
    if head.encode(version, tail, buf).is_ok() {
        conn.queue(buf);
    }
}

/// Answer a pending connection's Connect: `Some((version, udp_port))` when accepted.
fn handshake(
    conn: &mut Connection,
    policy: VersionPolicy,
    fallback: ProtocolVersion,
    buf: &mut Vec<u8>,
) -> (Handshake, Option<(ProtocolVersion, u16, u16)>) {
    let size = match conn.frame(SIZE_FIELD, HEADER_SIZE) {
        Ok(Some(n)) => n,
        Ok(None) => return (Handshake::Waiting, None),
        Err(_) => return (Handshake::Refused(CloseReason::Framing), None),
    };
    let bytes = conn.received();
    let header = match MessageHeader::decode(bytes) {
        Ok(h) if h.command == 0 && size == CONNECT_SIZE => h,
        _ => return (Handshake::Refused(CloseReason::Framing), None),
    };
    // Connect has the same number and payload in every version.
    let Ok(Request::Connect { version, udp_port }) =
        Request::decode(&header, &bytes[HEADER_SIZE..size], ProtocolVersion::V5)
    else {
        return (Handshake::Refused(CloseReason::Framing), None);
    };
    conn.consume(size);
    let accepted = match (policy, ProtocolVersion::from_number(version)) {
        (VersionPolicy::Fixed(v), Some(asked)) if v == asked => Some(v),
        (VersionPolicy::Auto, Some(asked)) => Some(asked),
        _ => None,
    };
    let server = accepted.unwrap_or(fallback);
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
    if head.encode(server, &[], buf).is_ok() {
        conn.queue(buf);
    }
    match accepted {
        Some(v) => (Handshake::Accepted, Some((v, udp_port, version))),
        None => (
            Handshake::Refused(CloseReason::VersionRefused),
            Some((server, 0, version)),
        ),
    }
}

/// The Franka Hand's port, its controlling client and the simulated fingers.
struct GripperSide {
    port: ControlPort,
    udp: UdpSocket,
    hand: SimulatedHand,
    session: Option<(Connection, SocketAddr)>,
    replies: Vec<GripperReply>,
    buf: Vec<u8>,
    commands: u64,
}

impl GripperSide {
    fn new(
        listener: TcpListener,
        config: &EmulatorConfig,
        gripper: &super::GripperConfig,
    ) -> std::io::Result<Self> {
        let udp = UdpSocket::bind(SocketAddr::new(config.bind, 0))?;
        udp.set_nonblocking(true)?;
        Ok(GripperSide {
            port: ControlPort::new(listener, config.connection)?,
            udp,
            hand: SimulatedHand::new(gripper),
            session: None,
            replies: Vec::with_capacity(4),
            buf: Vec::with_capacity(64),
            commands: 0,
        })
    }

    /// One 1 ms cycle: connections, requests, the fingers, replies, and every
    /// [`STATE_PERIOD_CYCLES`] a state.
    fn cycle(&mut self, now: Instant, cycle: u64, max_tx: usize) -> std::io::Result<()> {
        if self.session.is_none() {
            self.port.reopen();
            let mut peer = None;
            let buf = &mut self.buf;
            if let Some(conn) = self.port.poll(now, |c| {
                let (verdict, p) = super::gripper::handshake(c, buf);
                peer = p.or(peer);
                verdict
            })? {
                if let Some(udp) = peer {
                    self.session = Some((conn, udp));
                }
            }
        }
        let mut closed = None;
        if let Some((conn, _)) = self.session.as_mut() {
            if !conn.read() {
                closed = Some(CloseReason::PeerClosed);
            }
            while conn.pending_tx() < max_tx {
                let size = match conn.frame(GRIPPER_SIZE_FIELD, GRIPPER_HEADER_SIZE) {
                    Ok(Some(n)) => n,
                    Ok(None) => break,
                    Err(_) => {
                        closed = Some(CloseReason::Framing);
                        break;
                    }
                };
                let decoded = GripperRequest::decode(&conn.received()[..size]);
                conn.consume(size);
                match decoded {
                    Ok((id, request)) => {
                        self.commands += 1;
                        self.hand.request(id, &request, &mut self.replies);
                    }
                    Err(_) => {
                        if let Err(reason) = conn.protocol_error() {
                            closed = Some(reason);
                            break;
                        }
                    }
                }
            }
        }
        self.hand.step(1e-3, &mut self.replies);
        if let Some((conn, udp_peer)) = self.session.as_mut() {
            for r in self.replies.drain(..) {
                encode_response(
                    r.command,
                    r.command_id,
                    r.status as u16,
                    None,
                    &mut self.buf,
                );
                conn.queue(&self.buf);
            }
            if let Err(reason) = conn.flush(now) {
                closed = closed.or(Some(reason));
            }
            if cycle.is_multiple_of(STATE_PERIOD_CYCLES) {
                let mut b = [0u8; GRIPPER_STATE_SIZE];
                self.hand.state().encode(&mut b);
                let _ = self.udp.send_to(&b, *udp_peer);
            }
        }
        self.replies.clear();
        if let Some(reason) = closed {
            if let Some((conn, _)) = self.session.take() {
                self.port.counters.closed(reason, conn.tx_peak);
                // A motion the client no longer waits for ends with it.
                self.hand
                    .request(0, &GripperRequest::Stop, &mut self.replies);
                self.replies.clear();
                self.port.reopen();
            }
        }
        Ok(())
    }
}

/// Run the emulator on this thread until `stop` is set or `config.duration` has passed.
pub fn run<M: MechanicalModel<7, 7, 2> + FlangePose + Clone>(
    config: &EmulatorConfig,
    model: M,
    listener: TcpListener,
    gripper_listener: Option<TcpListener>,
    stop: &AtomicBool,
    live: &Arc<LiveCounters>,
) -> std::io::Result<EmulatorReport> {
    let mut port = ControlPort::new(listener, config.connection)?;
    let mut gripper = match (gripper_listener, &config.gripper) {
        (Some(l), Some(g)) => Some(GripperSide::new(l, config, g)?),
        _ => None,
    };
    let mut cycle_count = 0u64;
    // The robot's controller is a real-time system; get as close as this machine allows.
    let _ = crate::franka::realtime::set_current_thread_fifo(5);
    let udp = UdpSocket::bind(SocketAddr::new(config.bind, 0))?;
    udp.set_nonblocking(true)?;
    let initial_version = match config.version {
        VersionPolicy::Fixed(v) => v,
        VersionPolicy::Auto => ProtocolVersion::V10,
    };
    let mut robot = EmulatedRobot::with_drives(
        model,
        config.drives,
        config.q_start,
        initial_version,
        config.limits,
    )
    .with_end_effector(config.end_effector)
    .with_contact(config.contact);
    let mut session: Option<Session> = None;
    let mut report = EmulatorReport::default();
    let mut replies: Vec<Reply> = Vec::with_capacity(16);
    let mut reply_buf: Vec<u8> = Vec::with_capacity(64 * 1024);
    let mut state_buf = [0u8; MAX_STATE_SIZE];
    let mut datagram = [0u8; 512];
    let period = Duration::from_millis(1);
    let start = Instant::now();
    let mut next = start;

    while !stop.load(Ordering::Relaxed) && config.duration.is_none_or(|d| start.elapsed() < d) {
        let now = Instant::now();
        // 1. New clients, while nobody controls the robot.
        if session.is_none() {
            port.reopen();
            let mut agreed = None;
            let winner = port.poll(now, |conn| {
                let (verdict, params) =
                    handshake(conn, config.version, initial_version, &mut reply_buf);
                match (verdict, params) {
                    (Handshake::Accepted, p) => agreed = p,
                    (Handshake::Refused(CloseReason::VersionRefused), Some((_, _, asked)))
                        if report.rejected_versions.len() < KEPT_PROTOCOL_ERRORS =>
                    {
                        report.rejected_versions.push(asked)
                    }
                    _ => {}
                }
                verdict
            })?;
            if let (Some(conn), Some((version, udp_port, _))) = (winner, agreed) {
                robot.version = version;
                live.connects.fetch_add(1, Ordering::Relaxed);
                session = Some(Session {
                    udp_peer: SocketAddr::new(conn.peer.ip(), udp_port),
                    conn,
                    version,
                    started: now,
                    states_sent: 0,
                });
            }
        }

        // 2. TCP requests of the controlling client.
        let mut closed: Option<CloseReason> = None;
        if let Some(s) = session.as_mut() {
            if !s.conn.read() {
                closed = Some(CloseReason::PeerClosed);
            }
            // Requests are answered only while the replies fit: a client that does not read
            // stops being read (its requests wait in its own socket buffer).
            while s.conn.pending_tx() < config.connection.max_tx_bytes {
                let size = match s.conn.frame(SIZE_FIELD, HEADER_SIZE) {
                    Ok(Some(n)) => n,
                    Ok(None) => break,
                    Err(e) => {
                        push_error(
                            &mut report,
                            format!(
                                "request size field {} outside [12, {}]: connection closed",
                                e.size, config.connection.max_request_bytes
                            ),
                        );
                        closed = Some(CloseReason::Framing);
                        break;
                    }
                };
                let bytes = s.conn.received();
                let decoded = MessageHeader::decode(bytes).and_then(|header| {
                    Request::decode(&header, &bytes[HEADER_SIZE..size], s.version)
                        .map(|r| (header, r))
                });
                s.conn.consume(size);
                match decoded {
                    Ok((header, request)) => {
                        robot.handle_request(header.command_id, &request, &mut replies);
                        for r in replies.drain(..) {
                            queue_reply(&mut s.conn, s.version, &r, &mut reply_buf);
                        }
                    }
                    Err(e) => {
                        push_error(&mut report, e.to_string());
                        if let Err(reason) = s.conn.protocol_error() {
                            closed = Some(reason);
                            break;
                        }
                    }
                }
            }
            for r in replies.drain(..) {
                queue_reply(&mut s.conn, s.version, &r, &mut reply_buf);
            }
            if let Err(reason) = s.conn.flush(now) {
                closed = closed.or(Some(reason));
            }
        }
        if let Some(reason) = closed {
            if let Some(s) = session.take() {
                end_session(&mut robot, &mut report, s, reason, &mut port, live);
            }
        }

        // 3. Real-time commands.
        let peer = session.as_ref().map(|s| (s.version, s.udp_peer));
        loop {
            match udp.recv_from(&mut datagram) {
                Ok((n, from)) => match peer {
                    Some((v, peer)) if from.ip() == peer.ip() => {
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
            if let Ok(n) = robot.state().encode(s.version, &mut state_buf) {
                if udp.send_to(&state_buf[..n], s.udp_peer).is_ok() {
                    s.states_sent += 1;
                }
            }
            for r in replies.drain(..) {
                queue_reply(&mut s.conn, s.version, &r, &mut reply_buf);
            }
            if let Err(reason) = s.conn.flush(Instant::now()) {
                if let Some(s) = session.take() {
                    end_session(&mut robot, &mut report, s, reason, &mut port, live);
                }
            }
        }
        replies.clear();
        live.controlled.store(session.is_some(), Ordering::Relaxed);
        live.connections_dropped
            .store(port.counters.dropped(), Ordering::Relaxed);
        live.motions_ended
            .store(robot.motions_ended_total, Ordering::Relaxed);

        // 5. The hand.
        if let Some(g) = gripper.as_mut() {
            g.cycle(Instant::now(), cycle_count, config.connection.max_tx_bytes)?;
        }
        cycle_count += 1;

        // 6. Pace at 1 kHz on absolute deadlines, but never give the client less than one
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
        end_session(
            &mut robot,
            &mut report,
            s,
            CloseReason::Shutdown,
            &mut port,
            live,
        );
    }
    port.shutdown();
    report.connections = port.counters;
    if let Some(mut g) = gripper.take() {
        g.port.shutdown();
        report.gripper = Some((g.port.counters, g.commands));
    }
    report.duration = start.elapsed();
    report.final_q = robot.plant.q.into();
    Ok(report)
}

fn push_error(report: &mut EmulatorReport, text: String) {
    report.protocol_errors_total += 1;
    if report.protocol_errors.len() < KEPT_PROTOCOL_ERRORS {
        report.protocol_errors.push(text);
    }
}

fn end_session<M: MechanicalModel<7, 7, 2> + FlangePose + Clone>(
    robot: &mut EmulatedRobot<M>,
    report: &mut EmulatorReport,
    s: Session,
    reason: CloseReason,
    port: &mut ControlPort,
    live: &LiveCounters,
) {
    robot.on_disconnect();
    let mut session =
        SessionReport::from_robot(robot, Some(s.version), s.started.elapsed(), s.states_sent);
    session.close_reason = format!("{reason:?}");
    report.sessions.push(session);
    port.counters.closed(reason, s.conn.tx_peak);
    robot.stats = Default::default();
    robot.reflexes.clear();
    robot.motions_started = 0;
    robot.motions_finished = 0;
    live.sessions_done.fetch_add(1, Ordering::Relaxed);
    port.reopen();
}
