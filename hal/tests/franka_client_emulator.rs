//! coop's FCI client against the FCI emulator over real loopback sockets, both versions.

#![allow(clippy::needless_range_loop, clippy::err_expect)]

mod franka_support;

use std::time::Duration;

use coop_hal::franka::emulator::{spawn, EmulatorConfig, VersionPolicy, READY_POSE};
use coop_hal::franka::{ConnectOptions, FrankaError, ProtocolVersion, Robot, Torques};
use franka_support::{hold_torque, options, TestArm, MIN_SUCCESS_RATE};

fn tolerance(version: ProtocolVersion) -> f64 {
    match version {
        ProtocolVersion::V5 => 0.0,
        ProtocolVersion::V10 => 1e-6, // f32 on the wire
    }
}

fn hold_for(robot: &mut Robot, cycles: u64) -> coop_hal::franka::ControlSummary {
    let q0 = robot.last_state().q;
    let mut n = 0;
    robot
        .control_torques(|s, _period| {
            n += 1;
            Torques {
                tau_j: hold_torque(&q0, &s.q, &s.dq),
                finished: n >= cycles,
            }
        })
        .expect("torque loop")
}

#[test]
fn client_holds_pose_over_v5_and_v10() {
    let emulator = spawn(EmulatorConfig::loopback(0), TestArm::default()).unwrap();
    for version in [ProtocolVersion::V5, ProtocolVersion::V10] {
        assert!(emulator.wait_free(std::time::Duration::from_secs(2)));
        let mut robot = Robot::connect_with(emulator.local_addr(), version, options()).unwrap();
        assert_eq!(robot.server_version(), version.number());
        let s = robot.read_once().unwrap();
        for j in 0..7 {
            assert!(
                (s.q[j] - READY_POSE[j]).abs() <= tolerance(version),
                "{version}: q[{j}] = {}",
                s.q[j]
            );
        }
        let summary = hold_for(&mut robot, 1000);
        assert_eq!(summary.cycles, 1000);
        let after = robot.read_once().unwrap();
        for j in 0..7 {
            assert!(
                (after.q[j] - READY_POSE[j]).abs() < 1e-3,
                "{version}: drifted q[{j}] = {}",
                after.q[j]
            );
        }
        assert!(!robot.motion_active());
    }
    let report = emulator.stop().unwrap();
    println!("{}", report.summary_json());
    assert_eq!(report.sessions.len(), 2);
    for s in &report.sessions {
        assert!(s.reflexes.is_empty(), "{:?}", s.reflexes);
        assert_eq!(s.motions_finished, 1);
        assert!(
            s.success_rate >= MIN_SUCCESS_RATE,
            "success rate {}",
            s.success_rate
        );
    }
}

#[test]
fn version_mismatch_names_both_versions() {
    let mut config = EmulatorConfig::loopback(0);
    config.version = VersionPolicy::Fixed(ProtocolVersion::V10);
    let emulator = spawn(config, TestArm::default()).unwrap();
    let err = Robot::connect_with(emulator.local_addr(), ProtocolVersion::V5, options())
        .err()
        .expect("must fail");
    match &err {
        FrankaError::IncompatibleVersion {
            server: 10,
            library: 5,
        } => {}
        other => panic!("unexpected {other:?}"),
    }
    assert!(
        err.to_string().contains("version 10") && err.to_string().contains("version 5"),
        "{err}"
    );
    let report = emulator.stop().unwrap();
    assert_eq!(report.rejected_versions, vec![5]);
}

#[test]
fn refused_connection_is_named() {
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let err = Robot::connect(("127.0.0.1", port), ProtocolVersion::V5)
        .err()
        .expect("must fail");
    assert!(
        matches!(err, FrankaError::ConnectionRefused { .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("refused"), "{err}");
}

#[test]
fn udp_silence_is_a_timeout() {
    // A TCP peer that answers Connect but never streams states.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let server = std::thread::spawn(move || {
        use std::io::{Read, Write};
        let (mut s, _) = listener.accept().unwrap();
        let mut req = [0u8; 16];
        s.read_exact(&mut req).unwrap();
        let mut reply = vec![0, 0, 0, 0, 0, 0, 0, 0, 15, 0, 0, 0, 0];
        reply.extend_from_slice(&5u16.to_le_bytes());
        s.write_all(&reply).unwrap();
        let mut rest = Vec::new();
        let _ = s.read_to_end(&mut rest); // until the client closes
    });
    let options = ConnectOptions {
        udp_timeout: Duration::from_millis(200),
        ..ConnectOptions::default()
    };
    let err = Robot::connect_with(addr, ProtocolVersion::V5, options)
        .err()
        .expect("must fail");
    assert!(matches!(err, FrankaError::UdpTimeout { .. }), "{err:?}");
    assert!(err.to_string().contains("UDP"), "{err}");
    server.join().unwrap();
}

#[test]
fn reflex_is_reported_and_recovered() {
    let emulator = spawn(EmulatorConfig::loopback(0), TestArm::default()).unwrap();
    let mut robot =
        Robot::connect_with(emulator.local_addr(), ProtocolVersion::V10, options()).unwrap();
    // Full torque on joint 7 spins it past its velocity limit: the robot aborts.
    let err = robot
        .control_torques(|_, _| {
            let mut tau = [0.0; 7];
            tau[6] = 12.0;
            Torques {
                tau_j: tau,
                finished: false,
            }
        })
        .err()
        .expect("reflex");
    match &err {
        FrankaError::Reflex { reasons, .. } => {
            assert!(reasons.contains("joint_velocity_violation"), "{reasons}")
        }
        FrankaError::Guard(_) => {} // coop's own velocity check may fire first
        other => panic!("unexpected {other:?}"),
    }
    robot.automatic_error_recovery().unwrap();
    let summary = hold_for(&mut robot, 200);
    assert_eq!(summary.cycles, 200);
    drop(robot);
    let report = emulator.stop().unwrap();
    println!("{}", report.summary_json());
}

#[test]
fn nan_never_reaches_the_wire_and_stops_the_motion() {
    let emulator = spawn(EmulatorConfig::loopback(0), TestArm::default()).unwrap();
    let mut robot =
        Robot::connect_with(emulator.local_addr(), ProtocolVersion::V5, options()).unwrap();
    let mut n = 0;
    let err = robot
        .control_torques(|_, _| {
            n += 1;
            let mut tau = [0.0; 7];
            if n == 50 {
                tau[3] = f64::NAN;
            }
            Torques {
                tau_j: tau,
                finished: false,
            }
        })
        .err()
        .expect("NaN refused");
    assert!(err.to_string().contains("not finite"), "{err}");
    assert!(!robot.motion_active());
    drop(robot);
    let report = emulator.stop().unwrap();
    let s = &report.sessions[0];
    assert!(
        s.reflexes.is_empty(),
        "the robot never saw the NaN: {:?}",
        s.reflexes
    );
    assert_eq!(s.motions_started, 1);
}

#[test]
fn watchdog_stops_a_controller_that_overruns() {
    let emulator = spawn(EmulatorConfig::loopback(0), TestArm::default()).unwrap();
    let mut robot =
        Robot::connect_with(emulator.local_addr(), ProtocolVersion::V10, options()).unwrap();
    let err = robot
        .control_torques(|_, _| {
            // Simulated heavy computation: 700 us of work against a 500 us budget.
            let t = std::time::Instant::now();
            while t.elapsed() < Duration::from_micros(700) {
                std::hint::spin_loop();
            }
            Torques {
                tau_j: [0.0; 7],
                finished: false,
            }
        })
        .err()
        .expect("watchdog");
    assert!(matches!(err, FrankaError::DeadlineMissed { .. }), "{err:?}");
    assert!(!robot.motion_active());
    drop(robot);
    emulator.stop().unwrap();
}
