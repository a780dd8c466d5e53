//! The FCI emulator against hostile clients (one that connects and sends nothing, one that
//! sends and never reads, one that floods malformed requests), and the robot's single point of
//! control: while one client controls the robot a second is refused, the first unaffected.

#![allow(clippy::err_expect, clippy::needless_range_loop)]

mod franka_support;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use coop_hal::franka::emulator::{spawn, EmulatorConfig, EmulatorHandle, READY_POSE};
use coop_hal::franka::wire::tcp::Request;
use coop_hal::franka::{FrankaError, ProtocolVersion, Robot, Torques};
use franka_support::{hold_torque, options, TestArm, MIN_SUCCESS_RATE};

fn emulator() -> EmulatorHandle {
    spawn(EmulatorConfig::loopback(0), TestArm::default()).unwrap()
}

/// A raw TCP client that completes Connect (v10) and then does what the test says.
fn raw_connected(addr: SocketAddr) -> TcpStream {
    let mut s = TcpStream::connect(addr).unwrap();
    let mut buf = Vec::new();
    Request::Connect {
        version: 10,
        udp_port: 9,
    }
    .encode(ProtocolVersion::V10, 0, &mut buf)
    .unwrap();
    s.write_all(&buf).unwrap();
    let mut reply = [0u8; 15];
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s.read_exact(&mut reply).unwrap();
    assert_eq!(reply[12], 0, "Connect accepted");
    s
}

/// Connect a well-behaved client, retrying while the port refuses (someone else controls it).
fn connect_when_free(addr: SocketAddr, within: Duration) -> (Robot, Duration) {
    let start = Instant::now();
    loop {
        match Robot::connect_with(addr, ProtocolVersion::V10, options()) {
            Ok(r) => return (r, start.elapsed()),
            Err(FrankaError::ConnectionRefused { .. }) if start.elapsed() < within => {
                std::thread::sleep(Duration::from_millis(20))
            }
            Err(e) => panic!("well-behaved client after {:?}: {e}", start.elapsed()),
        }
    }
}

/// 300 torque cycles holding the pose: the client is fully served.
fn hold(robot: &mut Robot) {
    let q0 = robot.read_once().unwrap().q;
    let mut n = 0;
    let summary = robot
        .control_torques(|s, _| {
            n += 1;
            Torques {
                tau_j: hold_torque(&q0, &s.q, &s.dq),
                finished: n >= 300,
            }
        })
        .expect("torque loop of the well-behaved client");
    assert_eq!(summary.cycles, 300);
}

fn closed_within(mut s: TcpStream, limit: Duration) -> bool {
    s.set_read_timeout(Some(limit)).unwrap();
    let mut b = [0u8; 1];
    matches!(s.read(&mut b), Ok(0) | Err(_))
}

#[test]
fn a_client_that_connects_and_sends_nothing_does_not_block_the_others() {
    let e = emulator();
    // Alone, a silent client is closed at its handshake deadline.
    let lonely = TcpStream::connect(e.local_addr()).unwrap();
    assert!(closed_within(lonely, Duration::from_secs(5)));
    // Another silent one: a well-behaved client is served at once, while it is connected.
    let silent = TcpStream::connect(e.local_addr()).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let (mut robot, waited) = connect_when_free(e.local_addr(), Duration::ZERO);
    hold(&mut robot);
    drop(robot);
    println!("served after {waited:?}");
    assert!(closed_within(silent, Duration::from_secs(5)));
    let report = e.stop().unwrap();
    println!("{}", report.summary_json());
    assert_eq!(report.connections.handshake_timeouts, 1);
    // The pending silent client was closed when the other one took control.
    assert_eq!(report.connections.superseded, 1);
    assert_eq!(report.sessions.len(), 1);
}

#[test]
fn a_client_that_sends_and_never_reads_is_dropped_with_bounded_buffers() {
    let e = emulator();
    let mut greedy = raw_connected(e.local_addr());
    // Ask for the 20 kB URDF again and again, never read the answers.
    let mut req = Vec::new();
    Request::GetRobotModel
        .encode(ProtocolVersion::V10, 1, &mut req)
        .unwrap();
    greedy.set_nonblocking(true).unwrap();
    let flood = std::thread::spawn(move || {
        let mut sent = 0usize;
        let start = Instant::now();
        // About 240 kB of requests ask for some 400 MB of answers.
        while sent < 20_000 && start.elapsed() < Duration::from_secs(20) {
            match greedy.write(&req) {
                Ok(n) if n == req.len() => sent += 1,
                Ok(_) | Err(_) => std::thread::sleep(Duration::from_millis(1)),
            }
        }
        (greedy, sent)
    });
    std::thread::sleep(Duration::from_millis(200));
    let (mut robot, waited) = connect_when_free(e.local_addr(), Duration::from_secs(8));
    hold(&mut robot);
    drop(robot);
    let (greedy, sent) = flood.join().unwrap();
    println!("served after {waited:?}; greedy client wrote {sent} requests");
    drop(greedy);
    let report = e.stop().unwrap();
    println!("{}", report.summary_json());
    assert_eq!(
        report.connections.not_reading,
        1,
        "{}",
        report.summary_json()
    );
    // Replies for a non-reading client stay within the cap plus one URDF reply.
    let cap = EmulatorConfig::loopback(0).connection.max_tx_bytes;
    assert!(
        report.connections.tx_peak <= cap + 64 * 1024,
        "send buffer peaked at {} bytes",
        report.connections.tx_peak
    );
    assert_eq!(report.sessions[0].close_reason, "NotReading");
}

#[test]
fn a_flood_of_malformed_requests_is_counted_and_dropped() {
    let e = emulator();
    let mut flooder = raw_connected(e.local_addr());
    // An unknown command number with a well-formed header, 200 000 times.
    let mut bad = Vec::with_capacity(12 * 1000);
    for i in 0..1000u32 {
        bad.extend_from_slice(&99u32.to_le_bytes());
        bad.extend_from_slice(&i.to_le_bytes());
        bad.extend_from_slice(&12u32.to_le_bytes());
    }
    flooder
        .set_write_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let flood = std::thread::spawn(move || {
        let mut written = 0usize;
        for _ in 0..200 {
            match flooder.write(&bad) {
                Ok(n) => written += n,
                Err(_) => break, // closed by the emulator
            }
        }
        (flooder, written / 12)
    });
    let (mut robot, waited) = connect_when_free(e.local_addr(), Duration::from_secs(8));
    hold(&mut robot);
    drop(robot);
    let (_flooder, sent) = flood.join().unwrap();
    println!("served after {waited:?}; flooder wrote {sent} bad requests");
    let report = e.stop().unwrap();
    println!("{}", report.summary_json());
    assert_eq!(report.connections.protocol_closed, 1);
    let limits = EmulatorConfig::loopback(0).connection;
    assert!(report.protocol_errors.len() <= 32);
    assert!(report.protocol_errors_total <= limits.max_protocol_errors as u64 + 1);
    assert!(
        report.protocol_errors[0].contains("command 99"),
        "{:?}",
        report.protocol_errors
    );
}

#[test]
fn garbage_before_connect_closes_only_that_connection() {
    let e = emulator();
    let mut junk = TcpStream::connect(e.local_addr()).unwrap();
    junk.write_all(&[0xff; 64]).unwrap();
    let (mut robot, _) = connect_when_free(e.local_addr(), Duration::ZERO);
    hold(&mut robot);
    drop(robot);
    assert!(closed_within(junk, Duration::from_secs(5)));
    let report = e.stop().unwrap();
    assert_eq!(
        report.connections.framing_closed,
        1,
        "{}",
        report.summary_json()
    );
}

#[test]
fn a_second_client_is_refused_while_the_first_controls_the_robot() {
    let e = emulator();
    let addr = e.local_addr();
    let mut first = Robot::connect_with(addr, ProtocolVersion::V10, options()).unwrap();
    let q0 = first.read_once().unwrap().q;
    let attempts = std::thread::spawn(move || {
        let mut refused = 0;
        for _ in 0..10 {
            match Robot::connect_with(addr, ProtocolVersion::V10, options()) {
                Err(FrankaError::ConnectionRefused { .. }) => refused += 1,
                Err(other) => panic!("second client: {other}"),
                Ok(_) => panic!("a second client took control"),
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        refused
    });
    let mut n = 0;
    let summary = first
        .control_torques(|s, _| {
            n += 1;
            Torques {
                tau_j: hold_torque(&q0, &s.q, &s.dq),
                finished: n >= 1500,
            }
        })
        .expect("the first client is unaffected");
    assert_eq!(summary.cycles, 1500);
    assert_eq!(attempts.join().unwrap(), 10);
    for j in 0..7 {
        assert!((first.read_once().unwrap().q[j] - READY_POSE[j]).abs() < 1e-3);
    }
    drop(first);
    // Free again: the next client gets control.
    let (mut second, _) = connect_when_free(addr, Duration::from_secs(2));
    hold(&mut second);
    drop(second);
    let report = e.stop().unwrap();
    assert_eq!(report.sessions.len(), 2);
    for s in &report.sessions {
        assert!(s.reflexes.is_empty(), "{:?}", s.reflexes);
        assert!(s.success_rate >= MIN_SUCCESS_RATE, "{}", s.to_json());
    }
}
