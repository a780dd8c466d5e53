//! The Unix-datagram link to an emulator server, the external UDP pose feed, and the USB
//! transport's error when no station is plugged in.

use std::net::UdpSocket;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use coop_agents::Vector;
use coop_hal::elisa3::backend::{Elisa3Backend, Elisa3Config};
use coop_hal::elisa3::command_packet::{encode_command_packet, RobotAddress, RobotCommand};
use coop_hal::elisa3::emulator::{EmulatedBaseStation, EmulatorConfig};
use coop_hal::elisa3::linearisation::Pose2;
use coop_hal::elisa3::pose_feed::{
    decode_pose_datagram, encode_pose_datagram, PoseDatagram, PoseFeedError,
};
use coop_hal::elisa3::reply_packet::{decode_reply_packet, ReplyBlock};
use coop_hal::elisa3::socket_link::{SocketLink, SocketServer};
use coop_hal::elisa3::speed::WheelSpeed;
use coop_hal::elisa3::station::{PoseSource, Station, StationConfig};
use coop_hal::elisa3::transport::{BaseStationTransport, StationLinkError};
use coop_hal::elisa3::usb::UsbBaseStation;
use coop_hal::{JointCommand, RobotBackend};

fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    cond()
}

fn socket_path(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!(
        "coop-elisa3-test-{tag}-{}.sock",
        std::process::id()
    ))
}

#[test]
fn socket_link_carries_exact_packets_and_drives_a_robot() {
    let path = socket_path("drive");
    let emulator = EmulatedBaseStation::new(EmulatorConfig::line(2, 3533)).unwrap();
    let view = emulator.view();
    let server = SocketServer::bind(&path).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = stop.clone();
    let serving = std::thread::spawn(move || {
        server
            .serve(&emulator, || stop2.load(Ordering::Relaxed), |_| {})
            .unwrap()
    });

    // Raw exchange: one block to robot 3533, the reply has its status in block 0.
    let a = RobotAddress::new(3533).unwrap();
    let mut link = SocketLink::connect(&path).unwrap();
    let mut c = RobotCommand::stopped(a);
    c.left = WheelSpeed::from_units_clamped(10);
    c.right = WheelSpeed::from_units_clamped(10);
    let mut out = [0u8; 64];
    encode_command_packet(&[Some(c), None, None, None], 1, &mut out);
    let mut reply = [0u8; 64];
    link.exchange(&out, &mut reply, Duration::from_millis(500))
        .unwrap();
    let blocks = decode_reply_packet(&reply).unwrap();
    assert_eq!(
        blocks[0],
        ReplyBlock::AckEmpty,
        "first ACK carries the not-yet-prepared payload"
    );
    assert_eq!(blocks[1], ReplyBlock::NoAck);
    assert_eq!(view.probe(a).unwrap().set_points.0.units(), 10);

    // A malformed datagram gets no answer: the client times out with a clear error.
    let mut bad = out;
    bad[0] = 0x28;
    match link.exchange(&bad, &mut reply, Duration::from_millis(50)) {
        Err(StationLinkError::Timeout { stage, .. }) => assert_eq!(stage, "receive"),
        other => panic!("{other:?}"),
    }
    // Short messages are refused too.
    let mut raw = coop_hal::elisa3::socket_link::connect_seqpacket(&path).unwrap();
    std::io::Write::write_all(&mut raw, &[0x27; 10]).unwrap();

    // Through the station and backend.
    let station = Station::start(StationConfig::new(&[a]), Box::new(link)).unwrap();
    let mut robot = Elisa3Backend::new(&station, Elisa3Config::new(a)).unwrap();
    robot.configure().unwrap();
    robot.activate().unwrap();
    for _ in 0..20 {
        robot.read().unwrap();
        robot
            .write(&JointCommand {
                tau: Vector::<2>::new(0.3, 0.0),
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(view.probe(a).unwrap().set_points.0.units() > 0);
    drop(robot);
    let report = station.close().unwrap();
    assert_eq!(report.confirmed, vec![a]);
    assert_eq!(
        view.probe(a).unwrap().set_points,
        (WheelSpeed::ZERO, WheelSpeed::ZERO)
    );

    stop.store(true, Ordering::Relaxed);
    let stats = serving.join().unwrap();
    assert!(stats.refused >= 2, "{stats:?}");
    assert!(!path.exists(), "socket file removed on drop");
}

#[test]
fn socket_link_without_emulator_is_a_clear_error() {
    let e = SocketLink::connect(&socket_path("absent")).err().unwrap();
    assert!(e.to_string().contains("coop emulate elisa3"), "{e}");
}

#[test]
fn pose_datagram_format() {
    let d = PoseDatagram {
        address: 3533,
        sequence: 7,
        pose: Pose2 {
            x_m: 0.5,
            y_m: -0.25,
            theta_rad: 1.0,
        },
    };
    let b = encode_pose_datagram(&d);
    assert_eq!(&b[0..4], b"EPOS");
    assert_eq!(b[4], 1);
    assert_eq!(&b[6..8], &3533u16.to_le_bytes());
    assert_eq!(&b[8..16], &7u64.to_le_bytes());
    assert_eq!(&b[16..24], &0.5f64.to_le_bytes());
    assert_eq!(&b[24..32], &(-0.25f64).to_le_bytes());
    assert_eq!(&b[32..40], &1.0f64.to_le_bytes());
    assert_eq!(decode_pose_datagram(&b), Ok(d));
    assert_eq!(
        decode_pose_datagram(&b[..39]),
        Err(PoseFeedError::Length { got: 39 })
    );
    let mut bad = b;
    bad[0] = b'X';
    assert!(matches!(
        decode_pose_datagram(&bad),
        Err(PoseFeedError::Magic { .. })
    ));
    let mut bad = b;
    bad[4] = 2;
    assert_eq!(
        decode_pose_datagram(&bad),
        Err(PoseFeedError::Version { got: 2 })
    );
    let mut bad = b;
    bad[24..32].copy_from_slice(&f64::NAN.to_le_bytes());
    let e = decode_pose_datagram(&bad).unwrap_err();
    assert!(e.to_string().contains("field y"), "{e}");
}

#[test]
fn external_pose_feed_drives_the_state_and_counts_bad_packets() {
    let a = RobotAddress::new(3533).unwrap();
    let emulator = EmulatedBaseStation::new(EmulatorConfig::line(1, 3533)).unwrap();
    let mut config = StationConfig::new(&[a]);
    config.robots[0].pose_source = PoseSource::External;
    config.pose_feed = Some("127.0.0.1:0".parse().unwrap());
    let station = Station::start(config, Box::new(emulator)).unwrap();
    let feed = station.pose_feed_addr().unwrap();
    let mut robot = Elisa3Backend::new(&station, Elisa3Config::new(a)).unwrap();

    let camera = UdpSocket::bind("127.0.0.1:0").unwrap();
    let pose = Pose2 {
        x_m: 1.0,
        y_m: 2.0,
        theta_rad: std::f64::consts::FRAC_PI_2,
    };
    camera
        .send_to(
            &encode_pose_datagram(&PoseDatagram {
                address: 3533,
                sequence: 5,
                pose,
            }),
            feed,
        )
        .unwrap();
    camera
        .send_to(
            &encode_pose_datagram(&PoseDatagram {
                address: 3533,
                sequence: 5,
                pose,
            }),
            feed,
        )
        .unwrap();
    camera
        .send_to(
            &encode_pose_datagram(&PoseDatagram {
                address: 9999,
                sequence: 1,
                pose,
            }),
            feed,
        )
        .unwrap();
    camera.send_to(b"garbage", feed).unwrap();

    robot.configure().unwrap();
    let s = robot.read().unwrap();
    let d = Elisa3Config::new(a).linearisation.point_offset_m;
    assert!(
        (s.q - Vector::<2>::new(1.0, 2.0 + d)).norm() < 1e-9,
        "{:?}",
        s.q
    );
    assert!(wait_until(Duration::from_secs(1), || station
        .stats()
        .pose_feed
        .refused()
        == 3));
    let c = station.stats().pose_feed;
    assert_eq!(
        (c.accepted, c.stale, c.unknown_robot, c.length),
        (1, 1, 1, 1)
    );
    assert!(station.stats().last_error.unwrap().contains("pose"));
}

#[test]
fn usb_without_a_station_says_so() {
    match UsbBaseStation::open() {
        // A station is plugged in and accessible on this machine: nothing to check here.
        Ok(station) => assert!(station.describe().contains("1915:0101")),
        Err(e @ StationLinkError::NotFound { .. }) => {
            assert!(e.to_string().contains("1915:0101"), "{e}")
        }
        Err(e @ StationLinkError::PermissionDenied { .. }) => {
            assert!(e.to_string().contains("udev"), "{e}")
        }
        Err(e @ StationLinkError::NoUsb { .. }) => assert!(e.to_string().contains("USB"), "{e}"),
        Err(other) => panic!("unexpected error: {other}"),
    }
}
