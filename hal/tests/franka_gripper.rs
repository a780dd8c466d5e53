//! The Franka Hand's server of the emulator, over real sockets with a client written from the
//! wire codec: homing, grasp (success, a miss, invalid arguments), move, stop, the state stream,
//! and one controlling client at a time.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::time::Duration;

use coop_hal::franka::emulator::gripper::{MAX_WIDTH, STATE_PERIOD_CYCLES};
use coop_hal::franka::emulator::{panda_arm, spawn, EmulatorConfig, GripperConfig};
use coop_hal::franka::wire::gripper::{
    decode_response, GripperRequest, GripperState, GRIPPER_STATE_SIZE, GRIPPER_VERSION,
};

struct Client {
    tcp: TcpStream,
    udp: UdpSocket,
    next_id: u32,
}

impl Client {
    fn connect(addr: SocketAddr) -> std::io::Result<Client> {
        let tcp = TcpStream::connect(addr)?;
        tcp.set_read_timeout(Some(Duration::from_secs(20)))?;
        let udp = UdpSocket::bind("127.0.0.1:0")?;
        udp.set_read_timeout(Some(Duration::from_secs(2)))?;
        let mut c = Client {
            tcp,
            udp,
            next_id: 0,
        };
        let port = c.udp.local_addr()?.port();
        let (status, version) = c.call(&GripperRequest::Connect {
            version: GRIPPER_VERSION,
            udp_port: port,
        })?;
        assert_eq!((status, version), (0, Some(GRIPPER_VERSION)));
        Ok(c)
    }

    /// Send a request and block for its reply (as libfranka does): `(status, connect version)`.
    fn call(&mut self, r: &GripperRequest) -> std::io::Result<(u16, Option<u16>)> {
        let mut buf = Vec::new();
        let id = self.next_id;
        self.next_id += 1;
        r.encode(id, &mut buf);
        self.tcp.write_all(&buf)?;
        let mut head = [0u8; 10];
        self.tcp.read_exact(&mut head)?;
        let size = u32::from_le_bytes([head[6], head[7], head[8], head[9]]) as usize;
        let mut msg = head.to_vec();
        msg.resize(size, 0);
        self.tcp.read_exact(&mut msg[10..])?;
        let (command, got_id, status, version) = decode_response(&msg).unwrap();
        assert_eq!((command, got_id), (r.command(), id));
        Ok((status, version))
    }

    /// The newest state (libfranka's readOnce: drain, then wait for one).
    fn read_once(&mut self) -> GripperState {
        let mut b = [0u8; 64];
        self.udp.set_nonblocking(true).unwrap();
        while self.udp.recv(&mut b).is_ok() {}
        self.udp.set_nonblocking(false).unwrap();
        let n = self.udp.recv(&mut b).unwrap();
        assert_eq!(n, GRIPPER_STATE_SIZE);
        GripperState::decode(&b[..n]).unwrap()
    }
}

fn grasp(width: f64, force: f64) -> GripperRequest {
    GripperRequest::Grasp {
        width,
        epsilon_inner: 0.005,
        epsilon_outer: 0.005,
        speed: 0.1,
        force,
    }
}

#[test]
fn the_hand_homes_grasps_moves_and_stops() {
    let mut config = EmulatorConfig::panda(0);
    config.gripper = Some(GripperConfig {
        port: 0,
        object_width: Some(0.03),
    });
    let e = spawn(config, panda_arm().unwrap()).unwrap();
    let addr = e.gripper_addr().unwrap();
    let mut c = Client::connect(addr).unwrap();
    let s0 = c.read_once();
    assert_eq!(s0.width, MAX_WIDTH);
    assert_eq!(s0.temperature, 30);
    // States every 10 ms.
    let s1 = c.read_once();
    let s2 = c.read_once();
    assert!(s2.message_id > s1.message_id);
    let _ = STATE_PERIOD_CYCLES;

    // Homing blocks until the fingers closed and opened again (0.08 m at 0.05 m/s, twice).
    let t = std::time::Instant::now();
    assert_eq!(c.call(&GripperRequest::Homing).unwrap().0, 0);
    let took = t.elapsed().as_secs_f64();
    assert!((3.0..6.0).contains(&took), "homing took {took} s");
    assert_eq!(c.read_once().max_width, MAX_WIDTH);

    // A grasp of the 30 mm object at its width succeeds and holds it.
    assert_eq!(c.call(&grasp(0.03, 60.0)).unwrap().0, 0);
    let s = c.read_once();
    assert!(s.is_grasped);
    assert!((s.width - 0.03).abs() < 1e-9);
    // Move opens and releases.
    assert_eq!(
        c.call(&GripperRequest::Move {
            width: 0.07,
            speed: 0.1
        })
        .unwrap()
        .0,
        0
    );
    let s = c.read_once();
    assert!(!s.is_grasped && (s.width - 0.07).abs() < 1e-9);
    // A grasp expecting 10 mm meets the 30 mm object: Unsuccessful (libfranka returns false).
    assert_eq!(c.call(&grasp(0.01, 60.0)).unwrap().0, 2);
    assert!(!c.read_once().is_grasped);
    // Invalid arguments: Fail (libfranka throws "Command failed!").
    assert_eq!(c.call(&grasp(0.03, 500.0)).unwrap().0, 1);
    assert_eq!(
        c.call(&GripperRequest::Move {
            width: 0.2,
            speed: 0.1
        })
        .unwrap()
        .0,
        1
    );
    // Grasp again, then stop releases.
    assert_eq!(c.call(&grasp(0.03, 60.0)).unwrap().0, 0);
    assert!(c.read_once().is_grasped);
    assert_eq!(c.call(&GripperRequest::Stop).unwrap().0, 0);
    assert!(!c.read_once().is_grasped);

    // One controlling client: a second one is refused while the first is connected.
    assert!(Client::connect(addr).is_err());
    drop(c);
    std::thread::sleep(Duration::from_millis(50));
    let mut again = Client::connect(addr).unwrap();
    assert_eq!(again.call(&GripperRequest::Stop).unwrap().0, 0);
    drop(again);
    std::thread::sleep(Duration::from_millis(20));
    let report = e.stop().unwrap();
    let (counters, commands) = report.gripper.unwrap();
    println!("{}", report.summary_json());
    assert_eq!(commands, 9, "8 by the first client, 1 by the second");
    assert_eq!(counters.accepted, 2);
}

#[test]
fn without_a_hand_there_is_no_gripper() {
    let mut config = EmulatorConfig::panda(0);
    config.end_effector = coop_hal::franka::emulator::EndEffector::none();
    config.gripper = None;
    let e = spawn(config, panda_arm().unwrap()).unwrap();
    assert!(e.gripper_addr().is_none());
    assert!(e.stop().unwrap().gripper.is_none());
}
