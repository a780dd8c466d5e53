//! The checks that talk to robots, against the emulators: the FCI session against coop's FCI
//! emulator (a simulated Panda behind the real wire protocol, 1 kHz over UDP), the Elisa-3
//! firmware exchange against the emulated base station, in process and over its socket.

mod support;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use coop_doctor::*;
use coop_hal::elisa3::emulator::{EmulatedBaseStation, EmulatorConfig as StationConfig};
use coop_hal::elisa3::socket_link::SocketServer;
use coop_hal::franka::emulator::{panda_model, spawn, EmulatorConfig};
use support::*;

#[test]
fn the_fci_state_stream_of_the_emulator() {
    for protocol in [5, 10] {
        // One emulator per probe: it serves one controlling client at a time, and a probe that
        // reconnects at once can find the previous connection not yet released.
        let emulator = spawn(EmulatorConfig::loopback(0), panda_model().unwrap()).unwrap();
        let m = FciProbe::measure(
            &System,
            emulator.local_addr(),
            protocol,
            Duration::from_secs(1),
            false,
        )
        .unwrap();
        assert_eq!(m.server_version, protocol);
        assert_eq!(m.robot_mode, "Idle");
        // One state per ms is sent; a busy 2-core machine may make the client miss some.
        assert!(m.states >= 500, "{m:?}");
        // Every id in the span was either read or counted lost (libfranka's count).
        assert_eq!(m.states + m.lost, m.span_ms, "{m:?}");
        assert!(
            (300_000..3_000_000).contains(&m.interval_p50_ns),
            "median gap {} ns",
            m.interval_p50_ns
        );
        assert!(m.interval_p99_ns >= m.interval_p50_ns && m.interval_max_ns >= m.interval_p99_ns);
        assert!(m.success_avg.is_none());
        assert!(m.connect_ms > 0.0);
        let report = emulator.stop().unwrap();
        assert_eq!(report.sessions.len(), 1);
        assert!(report.sessions.iter().all(|s| s.motions_started == 0));
    }
}

#[test]
fn the_zero_torque_motion_reads_the_success_rate() {
    let emulator = spawn(EmulatorConfig::loopback(0), panda_model().unwrap()).unwrap();
    let m = FciProbe::measure(
        &System,
        emulator.local_addr(),
        5,
        Duration::from_secs(1),
        true,
    )
    .unwrap();
    let avg = m.success_avg.expect("a motion reports the success rate");
    assert!(
        (0.0..=1.0).contains(&avg) && m.success_min.unwrap() <= avg,
        "{m:?}"
    );
    assert!(m.states >= 500, "{m:?}");
    let report = emulator.stop().unwrap();
    let s = &report.sessions[0];
    assert_eq!((s.motions_started, s.motions_finished), (1, 1), "{s:?}");
    assert!(s.reflexes.is_empty(), "{:?}", s.reflexes);
    // The robot counted the commands the doctor sent.
    assert!(s.commands_on_time > 0);
}

#[test]
fn a_closed_fci_port_is_a_failed_check() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let err = FciProbe::measure(&System, port, 5, Duration::from_millis(100), false).unwrap_err();
    assert!(err.0.contains("refused"), "{err}");
    let err = FciProbe::measure(&System, port, 7, Duration::from_millis(100), false).unwrap_err();
    assert!(err.0.contains("protocol 7"), "{err}");
}

#[test]
fn the_panda_family_against_the_emulator() {
    let emulator = spawn(EmulatorConfig::loopback(0), panda_model().unwrap()).unwrap();
    let addr = emulator.local_addr();
    let mut needs = lab_run();
    needs.agents.truncate(1);
    needs.agents[0].robot = RobotNeed::PandaFci {
        robot: addr,
        protocol: 5,
    };
    let t = lab_pc();
    let lab = Lab::healthy();
    let probes = Probes {
        fci: &System,
        nic: &System,
        ..lab.probes()
    };
    let r = coop_doctor::examine(&t.host(), &needs, &quick(), &probes);
    let route = get(&r, "panda.route[127.0.0.1]");
    assert_eq!(route.status, Status::Pass);
    assert!(route.measured.contains("loopback"));
    assert_eq!(get(&r, "cpus.nic_irq[127.0.0.1]").status, Status::Pass);
    // Loopback has no link or coalescing to check.
    assert!(r.checks.iter().all(|c| !c.id.starts_with("panda.link")));
    let fci = get(&r, "panda.fci[127.0.0.1]");
    assert!(fci.measured.contains("states/s"), "{}", fci.measured);
    assert!(fci.figures["states"] >= 1000.0, "{:?}", fci.figures);
    assert!(fci.figures["received"] > 0.5);
    drop(r);
    emulator.stop().unwrap();
}

#[test]
fn the_emulated_station_answers_for_its_robot_only() {
    let mut station = EmulatedBaseStation::new(StationConfig::line(1, 3533)).unwrap();
    let m = elisa3::firmware::exchange(&mut station, 3533, 20).unwrap();
    assert_eq!((m.exchanges, m.acknowledged), (20, 20), "{m:?}");
    let m = elisa3::firmware::exchange(&mut station, 3600, 20).unwrap();
    assert_eq!((m.exchanges, m.acknowledged), (20, 0), "{m:?}");
    assert!(elisa3::firmware::exchange(&mut station, 0, 1).is_err());
}

#[test]
fn the_elisa3_family_over_the_emulators_socket() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("elisa3.sock");
    let server = SocketServer::bind(&path).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let serving = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let station = EmulatedBaseStation::new(StationConfig::line(1, 3533)).unwrap();
            server
                .serve(&station, || stop.load(Ordering::Relaxed), |_| {})
                .unwrap()
        })
    };
    let mut needs = lab_run();
    needs.agents.remove(0);
    needs.agents[0].robot = RobotNeed::Elisa3 {
        station: Elisa3Station::Socket(path.clone()),
        address: 3533,
    };
    let t = lab_pc();
    let lab = Lab::healthy();
    let probes = Probes {
        station: &System,
        ..lab.probes()
    };
    let r = coop_doctor::examine(&t.host(), &needs, &quick(), &probes);
    let f = get(&r, "elisa3.firmware[3533]");
    assert_eq!(f.status, Status::Pass, "{}", f.measured);
    assert!(
        f.measured.contains("50 of 50 exchanges acknowledged"),
        "{}",
        f.measured
    );
    // No USB station in this run: its checks do not apply.
    assert!(r.checks.iter().all(|c| c.id != "elisa3.station"));
    // A robot the station does not know.
    needs.agents[0].robot = RobotNeed::Elisa3 {
        station: Elisa3Station::Socket(path.clone()),
        address: 3600,
    };
    let r = coop_doctor::examine(&t.host(), &needs, &quick(), &probes);
    assert_eq!(get(&r, "elisa3.firmware[3600]").status, Status::Fail);
    stop.store(true, Ordering::Relaxed);
    let served = serving.join().unwrap();
    assert_eq!(served.exchanges, 100);
    // No emulator at all.
    needs.agents[0].robot = RobotNeed::Elisa3 {
        station: Elisa3Station::Socket(dir.path().join("none.sock")),
        address: 3533,
    };
    let r = coop_doctor::examine(&t.host(), &needs, &quick(), &probes);
    let f = get(&r, "elisa3.firmware[3533]");
    assert_eq!(f.status, Status::Fail);
    assert!(
        f.measured.contains("is `coop emulate elisa3` running?"),
        "{}",
        f.measured
    );
}
