//! The decisive FCI test: the real libfranka 0.21.3 (PyPI `pylibfranka`, protocol v10) connects
//! to coop's FCI emulator, reads its state and runs a 5 s joint-impedance torque loop at 1 kHz;
//! then coop's own client does the same over v5 and v10 against the same emulator. The emulated
//! arm is coop's Panda model (`PandaModel`, franka_description inertials).
//!
//! Runs the project's Python (`scripts/python-env.sh` installs `pylibfranka` into `.venv/`).

#[path = "../../hal/tests/franka_support/mod.rs"]
mod franka_support;

use std::net::{IpAddr, Ipv4Addr};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::Duration;

use coop_hal::franka::emulator::{
    panda_arm, spawn, EmulatorConfig, EmulatorHandle, VersionPolicy, READY_POSE,
};
use coop_hal::franka::{ProtocolVersion, Robot, Torques};
use franka_support::{hold_torque, options, MIN_SUCCESS_RATE};

/// A start pose no other server would report: the test knows the state came from here.
fn start_pose() -> [f64; 7] {
    let mut q = READY_POSE;
    q[0] += 0.0123;
    q[4] -= 0.0456;
    q
}

/// libfranka always connects to port 1337; take 127.0.0.1 or, if another process holds it,
/// another loopback address.
fn spawn_on_1337() -> EmulatorHandle {
    spawn_on_1337_with(|_| {})
}

/// As [`spawn_on_1337`], with the configuration adjusted by `adjust`.
fn spawn_on_1337_with(adjust: impl Fn(&mut EmulatorConfig)) -> EmulatorHandle {
    let mut last = None;
    for host in [1u8, 37, 38, 39, 40] {
        let mut config = EmulatorConfig::panda(1337);
        config.bind = IpAddr::V4(Ipv4Addr::new(127, 0, 0, host));
        config.version = VersionPolicy::Auto;
        config.q_start = start_pose();
        adjust(&mut config);
        match spawn(config, panda_arm().expect("bundled Panda URDF")) {
            Ok(h) => return h,
            Err(e) => last = Some(e),
        }
    }
    panic!("cannot bind an FCI emulator on any loopback :1337: {last:?}");
}

fn script(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("python")
        .join(name)
}

/// Run the pylibfranka client; bounded by `timeout`.
fn run_pylibfranka(ip: &str, seconds: f64, timeout: Duration) -> serde_json::Value {
    run_script(
        "fci_pylibfranka_client.py",
        &["--ip", ip, "--seconds", &seconds.to_string()],
        timeout,
    )
}

/// Run one of the project's pylibfranka scripts; its last stdout line is JSON.
fn run_script(name: &str, args: &[&str], timeout: Duration) -> serde_json::Value {
    let mut child = Command::new(coop_tests::python())
        .arg(script(name))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the project's Python (scripts/python-env.sh)");
    let pid = child.id();
    let stdout = child.stdout.take().unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        use std::io::Read;
        let (mut out, mut err) = (String::new(), String::new());
        let _ = { stdout }.read_to_string(&mut out);
        let _ = { stderr }.read_to_string(&mut err);
        let _ = tx.send((out, err));
    });
    let Ok((out, err)) = rx.recv_timeout(timeout) else {
        let _ = child.kill();
        panic!("pylibfranka client (pid {pid}) did not finish within {timeout:?}");
    };
    let status = child.wait().unwrap();
    let line = out.lines().last().unwrap_or("");
    let value: serde_json::Value = serde_json::from_str(line)
        .unwrap_or_else(|e| panic!("no JSON from the client ({e}); stdout {out:?} stderr {err:?}"));
    assert!(
        status.success() && value.get("error").is_none(),
        "pylibfranka failed: {value} stderr {err}"
    );
    value
}

fn coop_client_session(emulator: &EmulatorHandle, version: ProtocolVersion, cycles: u64) -> f64 {
    let mut robot = Robot::connect_with(emulator.local_addr(), version, options())
        .expect("coop client connects");
    let q0 = robot.read_once().unwrap().q;
    let mut n = 0;
    let mut rate = 0.0;
    let summary = robot
        .control_torques(|s, _| {
            n += 1;
            rate = s.control_command_success_rate;
            Torques {
                tau_j: hold_torque(&q0, &s.q, &s.dq),
                finished: n >= cycles,
            }
        })
        .expect("coop torque loop");
    assert_eq!(summary.cycles, cycles);
    rate
}

fn require_pylibfranka() {
    let probe = Command::new(coop_tests::python())
        .args(["-c", "import pylibfranka"])
        .output()
        .expect("the project's Python (scripts/python-env.sh)");
    assert!(
        probe.status.success(),
        "pylibfranka is not installed (pip install pylibfranka): {}",
        String::from_utf8_lossy(&probe.stderr)
    );
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// pylibfranka drives every motion generator with both internal controllers, torque control
/// with libfranka's model, the asynchronous position handler, and meets the robot's reflex for a
/// jump by name; everything it reads is the emulator's.
#[test]
fn pylibfranka_drives_every_control_mode() {
    require_pylibfranka();
    let emulator = spawn_on_1337();
    let ip = emulator.local_addr().ip().to_string();
    let out = run_script(
        "fci_pylibfranka_modes.py",
        &["--ip", &ip],
        Duration::from_secs(120),
    );
    let report = emulator.stop().unwrap();
    println!("pylibfranka: {out}");
    println!("emulator: {}", report.summary_json());
    for (got, want) in numbers(&out["initial_q"]).iter().zip(start_pose()) {
        assert!((got - want).abs() < 1e-6, "q {got} vs {want}");
    }
    assert!(out["model"]["gravity_error"].as_f64().unwrap() < 1e-4);
    let modes = out["modes"].as_object().unwrap();
    assert_eq!(modes.len(), 9);
    for (name, m) in modes {
        assert!(m.get("error").is_none(), "{name}: {m}");
        assert!(m["cycles"].as_u64().unwrap() >= 900, "{name}: {m}");
        if name == "torque" {
            assert!(m["max_q_error"].as_f64().unwrap() < 1e-3, "{name}: {m}");
            continue;
        }
        assert!(m["robot_ms"].as_f64().unwrap() >= 999.0, "{name}: {m}");
        assert_eq!(m["final_robot_mode"], "RobotMode.Idle", "{name}");
        assert!(
            m["max_ee_tracking_error"].as_f64().unwrap() < 2e-3,
            "{name}: {m}"
        );
        // libfranka's EE Jacobian (its model of the served URDF and the state's F_T_EE) moves
        // the EE as the emulator's O_T_EE moves.
        assert!(
            m["max_jacobian_velocity_error"].as_f64().unwrap() < 5e-3,
            "{name}: {m}"
        );
        let q_d = numbers(&m["q_d_moved"]);
        let ee_d = numbers(&m["ee_d_moved"]);
        let ee = numbers(&m["ee_moved"]);
        if name.starts_with("joint_velocity") {
            for j in 3..7 {
                assert!((q_d[j] - 0.15).abs() < 1e-3, "{name}: {q_d:?}");
            }
        } else if name.starts_with("cartesian_velocity") {
            assert!((ee_d[2] - 0.05).abs() < 1e-4, "{name}: {ee_d:?}");
        } else {
            // Out and back.
            assert!(q_d.iter().all(|x| x.abs() < 1e-5), "{name}: {q_d:?}");
        }
        for i in 0..3 {
            assert!(
                (ee[i] - ee_d[i]).abs() < 2e-3,
                "{name}: measured {ee:?} desired {ee_d:?}"
            );
        }
    }
    let jump = out["jump"]["text"].as_str().unwrap();
    assert!(
        jump.contains("[\"joint_motion_generator_velocity_discontinuity\"]"),
        "{jump}"
    );
    assert_eq!(out["jump"]["mode"], "RobotMode.Reflex");
    assert_eq!(out["recovered_mode"], "RobotMode.Idle");
    let a = &out["async"];
    assert!(a.get("error").is_none(), "{a}");
    assert!(a["reached_after_s"].as_f64().is_some(), "{a}");
    assert_eq!(a["final_robot_mode"], "RobotMode.Idle");
    for moved in numbers(&a["q_moved"]) {
        assert!((moved - 0.1).abs() < 3e-3, "{a}");
    }
    // End effector and load as the robot has them.
    let p = &out["payload"];
    assert_eq!(p["m_ee"].as_f64().unwrap(), 0.73_f32 as f64, "{p}");
    assert!((numbers(&p["F_T_NE"])[14] - 0.1034).abs() < 1e-6, "{p}");
    assert!((p["m_load"].as_f64().unwrap() - 1.5).abs() < 1e-6);
    assert!((p["m_total"].as_f64().unwrap() - 2.23).abs() < 1e-5);
    assert!((numbers(&p["NE_T_EE"])[14] - 0.05).abs() < 1e-6);
    assert!((numbers(&p["EE_T_K"])[12] - 0.01).abs() < 1e-6);
    // libfranka's model (URDF + m_ee + m_load of the state) and the server's compensation agree
    // with the load on: the plant carries it.
    assert!(p["gravity_error"].as_f64().unwrap() < 1e-4, "{p}");
    assert!(
        numbers(&p["tau_J_change"]).iter().any(|t| t.abs() > 0.5),
        "{p}"
    );
    assert!(p["ee_offset_error"].as_f64().unwrap() < 1e-6, "{p}");
    let m = &p["motion"];
    assert!(m.get("error").is_none(), "{m}");
    assert!(
        m["max_jacobian_velocity_error"].as_f64().unwrap() < 5e-3,
        "{m}"
    );
    assert!(m["max_ee_tracking_error"].as_f64().unwrap() < 2e-3, "{m}");
    let s = &report.sessions[0];
    assert_eq!(
        s.reflexes,
        vec!["joint_motion_generator_velocity_discontinuity"]
    );
    assert_eq!(s.motions_finished, 11, "{}", s.to_json());
}

/// pylibfranka presses the end effector on the emulator's plane: the robot's wrench estimate
/// reads the force it exerts, the contact flag is set, and a low threshold is the
/// cartesian_reflex by name.
#[test]
fn pylibfranka_reads_the_contact_estimates() {
    require_pylibfranka();
    // The plane 2 cm below the end effector at the start pose.
    let ee_z = coop_hal::franka::emulator::robot::EmulatedRobot::with_drives(
        panda_arm().unwrap(),
        coop_hal::franka::emulator::JointDrives::PANDA,
        start_pose(),
        ProtocolVersion::V10,
        coop_hal::franka::limits::PANDA_LIMITS,
    )
    .with_end_effector(coop_hal::franka::emulator::EndEffector::franka_hand())
    .state()
    .O_T_EE[14];
    let plane = coop_hal::franka::emulator::ContactModel::Plane {
        z: ee_z - 0.02,
        stiffness: 5000.0,
        damping: 100.0,
    };
    let emulator = spawn_on_1337_with(|c| c.contact = Some(plane));
    let ip = emulator.local_addr().ip().to_string();
    let out = run_script(
        "fci_pylibfranka_contact.py",
        &["--ip", &ip],
        Duration::from_secs(60),
    );
    let report = emulator.stop().unwrap();
    println!("pylibfranka: {out}");
    let p = &out["press"];
    assert!(p.get("error").is_none(), "{p}");
    let f = numbers(&p["O_F_ext_hat_K"]);
    // About 3000 N/m x 1.9 cm of remaining target against 5000 N/m: 56 N, pressing down.
    assert!(f[2] < -40.0 && f[2] > -70.0, "{p}");
    assert!(f[0].abs() < 2.0 && f[1].abs() < 2.0, "{p}");
    assert!(
        numbers(&p["K_F_ext_hat_K"])[2] > 40.0,
        "K's z points down: {p}"
    );
    assert_eq!(numbers(&p["cartesian_contact"])[2], 1.0, "{p}");
    assert!(numbers(&p["cartesian_collision"]).iter().all(|c| *c == 0.0));
    assert!(numbers(&p["tau_ext_hat_filtered"])
        .iter()
        .any(|t| t.abs() > 5.0));
    assert_eq!(p["mode"], "RobotMode.Idle");
    assert!(out["back"].get("error").is_none(), "{}", out["back"]);
    let r = out["reflex"]["error"].as_str().unwrap_or_default();
    assert!(r.contains("[\"cartesian_reflex\"]"), "{}", out["reflex"]);
    assert_eq!(out["reflex"]["mode"], "RobotMode.Reflex");
    assert_eq!(out["recovered"], "RobotMode.Idle");
    assert_eq!(report.sessions[0].reflexes, vec!["cartesian_reflex"]);
}

/// pylibfranka's Gripper against the emulator's Franka Hand on port 1338.
#[test]
fn pylibfranka_drives_the_gripper() {
    require_pylibfranka();
    let emulator = spawn_on_1337_with(|c| {
        c.gripper = Some(coop_hal::franka::emulator::GripperConfig {
            port: 1338,
            object_width: Some(0.03),
        })
    });
    let ip = emulator.local_addr().ip().to_string();
    let out = run_script(
        "fci_pylibfranka_gripper.py",
        &["--ip", &ip, "--object-width", "0.03"],
        Duration::from_secs(60),
    );
    let report = emulator.stop().unwrap();
    println!("pylibfranka: {out}");
    assert_eq!(out["server_version"], 3);
    assert_eq!(out["homing"], true);
    assert!((out["after_homing"]["max_width"].as_f64().unwrap() - 0.08).abs() < 1e-9);
    assert_eq!(out["grasp"], true);
    assert_eq!(out["after_grasp"]["is_grasped"], true);
    assert!((out["after_grasp"]["width"].as_f64().unwrap() - 0.03).abs() < 1e-9);
    assert_eq!(out["move"], true);
    assert_eq!(out["after_move"]["is_grasped"], false);
    assert!((out["after_move"]["width"].as_f64().unwrap() - 0.07).abs() < 1e-9);
    assert_eq!(
        out["grasp_miss"], false,
        "a grasp at a third of the object's width"
    );
    assert_eq!(out["grasp_again"], true);
    assert_eq!(out["stop"], true);
    assert_eq!(out["after_stop"]["is_grasped"], false);
    assert_eq!(out["after_stop"]["temperature"], 30);
    assert!(
        out["invalid_force"]
            .as_str()
            .unwrap()
            .contains("Command failed"),
        "{out}"
    );
    assert_eq!(out["time_increases"], true);
    assert_eq!(report.gripper.unwrap().1, 7, "homing, 4 grasps, move, stop");
}

#[test]
fn pylibfranka_drives_the_emulator_and_coop_client_too() {
    require_pylibfranka();
    let emulator = spawn_on_1337();
    let ip = emulator.local_addr().ip().to_string();

    let py = run_pylibfranka(&ip, 5.0, Duration::from_secs(60));
    println!("pylibfranka: {py}");
    // The state libfranka read is this emulator's (distinctive start pose, f32 on the wire).
    let q: Vec<f64> = py["initial_q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for (j, (got, want)) in q.iter().zip(start_pose()).enumerate() {
        assert!(
            (got - want).abs() < 1e-6,
            "q[{j}]: libfranka read {got}, emulator holds {want}"
        );
    }
    let g: Vec<f64> = py["initial_O_ddP_O"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!((g[2] + 9.81).abs() < 1e-5, "O_ddP_O {g:?}");
    // libfranka's own model of the served URDF agrees with the gravity the emulator compensates.
    assert!(
        py["gravity_error"].as_f64().unwrap() < 1e-4,
        "gravity mismatch {}",
        py["gravity_error"]
    );
    assert!(py["robot_ms"].as_f64().unwrap() >= 5000.0);
    assert!(
        py["count"].as_u64().unwrap() >= 4750,
        "cycles {}",
        py["count"]
    );
    assert!(
        py["max_abs_q_error"].as_f64().unwrap() < 1e-3,
        "pose not held: {}",
        py["max_abs_q_error"]
    );

    // Let the emulator notice the first client left, then coop's client on both versions.
    assert!(emulator.wait_until(Duration::from_secs(5), |l| l
        .sessions_done
        .load(Ordering::Relaxed)
        >= 1));
    let rate_v5 = coop_client_session(&emulator, ProtocolVersion::V5, 5000);
    assert!(emulator.wait_free(Duration::from_secs(5)));
    let rate_v10 = coop_client_session(&emulator, ProtocolVersion::V10, 5000);

    let report = emulator.stop().unwrap();
    println!("emulator report: {}", report.summary_json());
    println!("robot-side success rate seen by coop's client at the end: v5 {rate_v5:.3}, v10 {rate_v10:.3}");
    assert_eq!(report.sessions.len(), 3, "{}", report.summary_json());
    let versions: Vec<Option<u16>> = report.sessions.iter().map(|s| s.version).collect();
    assert_eq!(versions, vec![Some(10), Some(5), Some(10)]);
    for s in &report.sessions {
        assert!(s.reflexes.is_empty(), "reflex: {:?}", s.reflexes);
        assert_eq!(s.motions_finished, 1);
        assert!(
            s.success_rate >= MIN_SUCCESS_RATE,
            "success rate {} in {}",
            s.success_rate,
            s.to_json()
        );
    }
    assert!(
        py["success_rate_mean"].as_f64().unwrap() >= MIN_SUCCESS_RATE,
        "robot-reported rate {}",
        py["success_rate_mean"]
    );
}
