//! The station, watchdog and backend against the emulated base station (real packets through
//! the transport trait; the emulator runs the firmware's behaviour).

use std::time::{Duration, Instant};

use coop_agents::Vector;
use coop_hal::elisa3::backend::{Elisa3Backend, Elisa3Config};
use coop_hal::elisa3::command_packet::RobotAddress;
use coop_hal::elisa3::emulator::{EmulatedBaseStation, EmulatorConfig, EmulatorView};
use coop_hal::elisa3::linearisation::point_position;
use coop_hal::elisa3::speed::WheelSpeed;
use coop_hal::elisa3::station::{Station, StationConfig, StationError};
use coop_hal::{BackendError, JointCommand, Lifecycle, RobotBackend};

const FIRST: u16 = 3533;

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

struct Rig {
    view: EmulatorView,
    station: Station,
    robots: Vec<Elisa3Backend>,
}

/// `n` emulated robots (noise-free odometry with the true wheel base), one backend each, active.
/// Watchdog 250 ms so that scheduling stalls on a loaded machine do not trip it; the watchdog
/// test uses [`rig_with_watchdog`] with the 50 ms default.
fn rig(n: usize) -> Rig {
    rig_with_watchdog(n, Duration::from_millis(250))
}

fn rig_with_watchdog(n: usize, watchdog: Duration) -> Rig {
    let mut emu = EmulatorConfig::line(n, FIRST);
    emu.sim.odometry_noise = 0.0;
    emu.sim.odometry_wheel_base_m = emu.sim.true_wheel_base_m;
    let starts = emu.robots.clone();
    let station_emulator = EmulatedBaseStation::new(emu).unwrap();
    let view = station_emulator.view();
    let addresses: Vec<RobotAddress> = starts.iter().map(|r| r.0).collect();
    let mut config = StationConfig::new(&addresses);
    config.watchdog_timeout = watchdog;
    let station = Station::start(config, Box::new(station_emulator)).unwrap();
    let robots = starts
        .iter()
        .map(|&(a, pose)| {
            let mut c = Elisa3Config::new(a);
            c.odometry_origin = pose;
            let mut b = Elisa3Backend::new(&station, c).unwrap();
            b.configure().unwrap();
            b.activate().unwrap();
            b
        })
        .collect();
    Rig {
        view,
        station,
        robots,
    }
}

fn stopped(view: &EmulatorView, a: RobotAddress) -> bool {
    view.probe(a).unwrap().set_points == (WheelSpeed::ZERO, WheelSpeed::ZERO)
}

fn moving(view: &EmulatorView, a: RobotAddress) -> bool {
    !stopped(view, a)
}

fn drive(robots: &mut [Elisa3Backend], tau: Vector<2>, steps: usize) {
    for _ in 0..steps {
        for r in robots.iter_mut() {
            r.read().unwrap();
            r.write(&JointCommand { tau }).unwrap();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn point_follows_commanded_acceleration_through_the_station() {
    let mut rig = rig(1);
    let a = rig.robots[0].address();
    let offset = 0.03;
    let tau = Vector::<2>::new(0.08, 0.06);
    let s0 = rig.robots[0].read().unwrap();
    let p_true0 = point_position(&rig.view.probe(a).unwrap().true_pose, offset);
    assert!(
        (s0.q - p_true0).norm() < 2e-3,
        "estimate {:?} vs truth {:?}",
        s0.q,
        p_true0
    );
    let t0 = Instant::now();
    let mut worst = 0.0f64;
    // 100 Hz for 1.2 s, tau integrated by the backend.
    for _ in 0..120 {
        let s = rig.robots[0].read().unwrap();
        rig.robots[0].write(&JointCommand { tau }).unwrap();
        let t = t0.elapsed().as_secs_f64();
        let p_true = point_position(&rig.view.probe(a).unwrap().true_pose, offset);
        let expected = p_true0 + tau * (0.5 * t * t);
        let err = (p_true - expected).norm();
        worst = worst.max(err);
        // Quantisation (<= 6.2 mm/s of point speed) plus one control period and one radio
        // exchange of lag (tau t * 14 ms), plus 3 mm for odometry's 1 mm rounding and timing.
        let bound = 0.0062 * t + tau.norm() * t * 0.014 + 0.003;
        assert!(
            err < bound,
            "t {t:.3}: point error {err:.4} m > {bound:.4} m"
        );
        assert!(
            (s.q - p_true).norm() < 0.01,
            "estimate off by {}",
            (s.q - p_true).norm()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    println!("worst point error {:.2} mm over 1.2 s", worst * 1e3);
}

#[test]
fn controller_silence_stops_every_robot() {
    // 100 ms rather than the 50 ms default so that a scheduling stall of this test thread on a
    // loaded machine does not trip a healthy controller first; the example measures at 50 ms.
    assert_eq!(
        coop_hal::elisa3::station::DEFAULT_WATCHDOG_TIMEOUT,
        Duration::from_millis(50)
    );
    let mut rig = rig_with_watchdog(6, Duration::from_millis(100));
    let tau = Vector::<2>::new(0.3, 0.0);
    drive(&mut rig.robots, tau, 20);
    let addresses: Vec<_> = rig.robots.iter().map(|r| r.address()).collect();
    assert!(addresses.iter().all(|&a| moving(&rig.view, a)));

    // Robot 0's controller goes silent after this write; the others keep writing.
    rig.robots[0].write(&JointCommand { tau }).unwrap();
    let last_write = Instant::now();
    let mut first_error = None;
    let all_stopped = wait_until(Duration::from_secs(2), || {
        for r in rig.robots[1..].iter_mut() {
            if let Err(e) = r.write(&JointCommand { tau }) {
                first_error.get_or_insert(e);
            }
        }
        addresses.iter().all(|&a| stopped(&rig.view, a))
    });
    assert!(all_stopped, "watchdog did not stop every robot");
    let err = first_error.expect("the healthy controllers were not told");
    assert!(err.to_string().contains("watchdog"), "{err}");
    assert!(
        err.to_string().contains(&addresses[0].to_string()),
        "names the silent robot: {err}"
    );
    let latency = addresses
        .iter()
        .map(|&a| rig.view.probe(a).unwrap().stopped_at.unwrap() - last_write)
        .max()
        .unwrap();
    assert!(
        latency >= Duration::from_millis(100),
        "stopped before the 100 ms timeout: {latency:?}"
    );
    println!(
        "controller-silence stop latency (last write -> last robot at zero): {:.1} ms",
        latency.as_secs_f64() * 1e3
    );

    assert!(matches!(
        rig.robots[1].write(&JointCommand { tau }),
        Err(BackendError::WrongState { .. })
    ));
    assert_eq!(rig.robots[1].lifecycle(), Lifecycle::Error);
    match rig.robots[1].station().link(addresses[1]) {
        Err(StationError::AlreadyLinked(_)) => {}
        other => panic!("second link: {:?}", other.err()),
    }

    // Recovery: stop, activate, drive again.
    rig.robots[1].stop().unwrap();
    rig.robots[1].activate().unwrap();
    rig.robots[1].write(&JointCommand { tau }).unwrap();
}

#[test]
fn radio_silence_trips_and_zero_goes_out_when_it_returns() {
    let mut rig = rig(2);
    let tau = Vector::<2>::new(0.3, 0.0);
    drive(&mut rig.robots, tau, 15);
    rig.view.set_radio_loss(1.0);
    let mut seen = None;
    assert!(wait_until(Duration::from_secs(2), || {
        for r in rig.robots.iter_mut() {
            if let Err(e) = r.write(&JointCommand { tau }) {
                seen = Some(e);
                return true;
            }
        }
        false
    }));
    match seen.unwrap() {
        BackendError::LinkSilent {
            silent_ms,
            limit_ms,
            ..
        } => assert!(silent_ms > limit_ms),
        other => panic!("expected LinkSilent, got {other}"),
    }
    // The robots cannot hear us yet: they still drive (no firmware watchdog, part D) ...
    assert!(moving(&rig.view, rig.robots[0].address()));
    // ... and get the zero as soon as the radio is back.
    rig.view.set_radio_loss(0.0);
    let addrs: Vec<_> = rig.robots.iter().map(|r| r.address()).collect();
    assert!(wait_until(Duration::from_secs(1), || addrs
        .iter()
        .all(|&a| stopped(&rig.view, a))));
}

#[test]
fn dropping_backends_and_station_sends_zero_to_every_group() {
    let mut rig = rig(7);
    rig.robots[6].set_leds(100, 50, 250, 0b1010_0101);
    drive(&mut rig.robots, Vector::<2>::new(0.2, 0.1), 15);
    let lit = rig
        .view
        .probe(rig.robots[6].address())
        .unwrap()
        .last_command
        .unwrap();
    assert_eq!(
        (lit.red, lit.green, lit.blue, lit.small_leds),
        (100, 50, 100, 0b1010_0101)
    );
    let addrs: Vec<_> = rig.robots.iter().map(|r| r.address()).collect();
    assert!(addrs.iter().all(|&a| moving(&rig.view, a)));
    let Rig {
        view,
        station,
        robots,
    } = rig;
    let station_probe = station.clone();
    drop(robots);
    drop(station);
    assert!(station_probe.running(), "a handle is still alive");
    drop(station_probe);
    // Dropping the last handle joined the radio thread after its zero round.
    assert!(addrs.iter().all(|&a| stopped(&view, a)));
    let off = view.probe(addrs[6]).unwrap().last_command.unwrap();
    assert_eq!((off.red, off.green, off.blue, off.small_leds), (0, 0, 0, 0));
}

#[test]
fn close_reports_which_robots_confirmed_the_zero() {
    let Rig {
        station, robots, ..
    } = rig(5);
    let addrs: Vec<_> = robots.iter().map(|r| r.address()).collect();
    let station = station
        .close()
        .expect_err("backends still hold the station");
    let stats = station.stats();
    assert!(stats.exchanges > 0);
    assert_eq!(stats.nominal_robot_rate_hz, 125.0);
    drop(robots);
    let report = station.close().expect("last handle");
    assert_eq!(report.confirmed, addrs);
    assert!(report.unconfirmed.is_empty());
    assert!(report.packets >= 2, "two groups");

    // With the radio dead, the report says who may still be moving.
    let mut dead = rig(2);
    drive(&mut dead.robots, Vector::<2>::new(0.3, 0.0), 10);
    dead.view.set_radio_loss(1.0);
    let Rig {
        station, robots, ..
    } = dead;
    drop(robots);
    let report = station.close().unwrap();
    assert_eq!(report.unconfirmed.len(), 2);
    assert_eq!(
        report.packets, 10,
        "stop_rounds zero packets to the one group"
    );
}

#[test]
fn panic_in_the_control_thread_stops_the_robots() {
    let mut emu = EmulatorConfig::line(3, FIRST);
    emu.sim.odometry_noise = 0.0;
    let station_emulator = EmulatedBaseStation::new(emu.clone()).unwrap();
    let view = station_emulator.view();
    let addrs: Vec<_> = emu.robots.iter().map(|r| r.0).collect();
    let a2 = addrs.clone();
    let v2 = view.clone();
    let result = std::thread::spawn(move || {
        let station = Station::start(StationConfig::new(&a2), Box::new(station_emulator)).unwrap();
        let mut robots: Vec<_> = a2
            .iter()
            .map(|&a| {
                let mut b = Elisa3Backend::new(&station, Elisa3Config::new(a)).unwrap();
                b.configure().unwrap();
                b.activate().unwrap();
                b
            })
            .collect();
        drive(&mut robots, Vector::<2>::new(0.3, 0.0), 15);
        assert!(a2.iter().all(|&a| moving(&v2, a)));
        panic!("controller bug");
    })
    .join();
    assert!(result.is_err());
    assert!(
        addrs.iter().all(|&a| stopped(&view, a)),
        "unwinding did not stop the robots"
    );
}

#[test]
fn bad_commands_and_states_are_refused() {
    let mut rig = rig(1);
    let a = rig.robots[0].address();
    let err = rig.robots[0]
        .write(&JointCommand {
            tau: Vector::<2>::new(f64::NAN, 0.0),
        })
        .unwrap_err();
    assert!(err.to_string().contains("not finite"), "{err}");
    assert_eq!(rig.robots[0].lifecycle(), Lifecycle::Error);
    assert!(wait_until(Duration::from_secs(1), || stopped(&rig.view, a)));
    assert!(matches!(
        rig.robots[0].activate(),
        Err(BackendError::WrongState { .. })
    ));
    rig.robots[0].stop().unwrap();
    rig.robots[0].activate().unwrap();
    // Huge tau is limited to 2 m/s^2 and the wheels to 120 units.
    for _ in 0..30 {
        rig.robots[0].read().unwrap();
        rig.robots[0]
            .write(&JointCommand {
                tau: Vector::<2>::new(1e6, 0.0),
            })
            .unwrap();
        let (l, r) = rig.robots[0].wheels();
        assert!(l.units().abs() <= 120 && r.units().abs() <= 120);
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(matches!(
        rig.station.link(RobotAddress::new(1).unwrap()),
        Err(StationError::UnknownRobot(_))
    ));
    assert!(rig.robots[0].read().is_ok());
}

#[test]
fn config_errors_are_clear() {
    let emu = EmulatedBaseStation::new(EmulatorConfig::line(1, FIRST)).unwrap();
    let a = RobotAddress::new(FIRST).unwrap();
    assert!(matches!(
        Station::start(StationConfig::new(&[]), Box::new(emu)),
        Err(StationError::NoRobots)
    ));
    let emu = EmulatedBaseStation::new(EmulatorConfig::line(1, FIRST)).unwrap();
    let e = Station::start(StationConfig::new(&[a, a]), Box::new(emu))
        .err()
        .unwrap();
    assert!(e.to_string().contains("3533"), "{e}");
}

/// Fault injection around the real emulator: the transport panics once, inside the radio thread.
struct PanicsOnce {
    inner: EmulatedBaseStation,
    exchanges_before_panic: u32,
}

impl coop_hal::elisa3::transport::BaseStationTransport for PanicsOnce {
    fn describe(&self) -> &str {
        "emulator that panics once"
    }
    fn exchange(
        &mut self,
        out: &[u8; 64],
        reply: &mut [u8; 64],
        timeout: Duration,
    ) -> Result<(), coop_hal::elisa3::transport::StationLinkError> {
        if self.exchanges_before_panic == 0 {
            self.exchanges_before_panic = u32::MAX;
            panic!("transport bug");
        }
        self.exchanges_before_panic -= 1;
        self.inner.exchange(out, reply, timeout)
    }
}

#[test]
fn panic_in_the_radio_thread_still_sends_zeros() {
    let emu = EmulatorConfig::line(5, FIRST);
    let addrs: Vec<_> = emu.robots.iter().map(|r| r.0).collect();
    let inner = EmulatedBaseStation::new(emu).unwrap();
    let view = inner.view();
    let transport = PanicsOnce {
        inner,
        exchanges_before_panic: 150,
    };
    let mut config = StationConfig::new(&addrs);
    config.watchdog_timeout = Duration::from_millis(250);
    let station = Station::start(config, Box::new(transport)).unwrap();
    let mut robots: Vec<_> = addrs
        .iter()
        .map(|&a| {
            let mut b = Elisa3Backend::new(&station, Elisa3Config::new(a)).unwrap();
            b.configure().unwrap();
            b.activate().unwrap();
            b
        })
        .collect();
    let tau = JointCommand {
        tau: Vector::<2>::new(0.3, 0.0),
    };
    // Until the radio thread has ended, an error may also be its watchdog: while the panic
    // unwinds (and prints a backtrace under RUST_BACKTRACE, slow on a loaded machine) no
    // exchange completes, so the control side sees a silent radio first. That is correct.
    let mut early_errors = Vec::new();
    let mut moved = false;
    assert!(wait_until(Duration::from_secs(5), || {
        for r in robots.iter_mut() {
            if let Err(e) = r.write(&tau) {
                early_errors.push(e.to_string());
            }
        }
        moved |= addrs.iter().all(|&a| moving(&view, a));
        std::thread::sleep(Duration::from_millis(5));
        !station.running()
    }));
    assert!(moved, "robots drove before the panic");
    for e in &early_errors {
        assert!(
            e.contains("radio thread has ended") || e.contains("silent"),
            "unexpected error before the end: {e}"
        );
    }
    // Once it has ended, that is what every robot is told: stopped and re-activated, too.
    for r in robots.iter_mut() {
        r.stop().unwrap();
        let e = r.activate().unwrap_err().to_string();
        assert!(e.contains("radio thread has ended"), "{e}");
    }
    assert!(!station.running());
    assert!(
        addrs.iter().all(|&a| stopped(&view, a)),
        "the guard's zero round did not run"
    );
    let report = station.shutdown_report().unwrap();
    assert_eq!(report.confirmed, addrs);
}

/// Fault injection around the real emulator: one exchange hangs for `stall`.
struct StallsOnce {
    inner: EmulatedBaseStation,
    exchanges_before_stall: u32,
    stall: Duration,
}

impl coop_hal::elisa3::transport::BaseStationTransport for StallsOnce {
    fn describe(&self) -> &str {
        "emulator that hangs once"
    }
    fn exchange(
        &mut self,
        out: &[u8; 64],
        reply: &mut [u8; 64],
        timeout: Duration,
    ) -> Result<(), coop_hal::elisa3::transport::StationLinkError> {
        if self.exchanges_before_stall == 0 {
            // Models a USB transfer that does not come back (the fault under test).
            std::thread::sleep(self.stall);
        }
        self.exchanges_before_stall = self.exchanges_before_stall.wrapping_sub(1);
        self.inner.exchange(out, reply, timeout)
    }
}

#[test]
fn a_hung_radio_thread_is_reported_to_the_controllers() {
    let emu = EmulatorConfig::line(1, FIRST);
    let a = emu.robots[0].0;
    let inner = EmulatedBaseStation::new(emu).unwrap();
    let view = inner.view();
    let transport = StallsOnce {
        inner,
        exchanges_before_stall: 100,
        stall: Duration::from_millis(600),
    };
    let mut config = StationConfig::new(&[a]);
    config.watchdog_timeout = Duration::from_millis(150);
    let station = Station::start(config, Box::new(transport)).unwrap();
    let mut robot = Elisa3Backend::new(&station, Elisa3Config::new(a)).unwrap();
    robot.configure().unwrap();
    robot.activate().unwrap();
    let tau = JointCommand {
        tau: Vector::<2>::new(0.3, 0.0),
    };
    let mut error = None;
    assert!(wait_until(Duration::from_secs(3), || {
        if let Err(e) = robot.write(&tau) {
            error = Some(e);
        }
        std::thread::sleep(Duration::from_millis(5));
        error.is_some()
    }));
    match error.unwrap() {
        BackendError::LinkSilent {
            silent_ms,
            limit_ms,
            ..
        } => assert!(silent_ms > limit_ms),
        other => panic!("expected LinkSilent, got {other}"),
    }
    // Once the transfer comes back, the robot gets its zero.
    assert!(wait_until(Duration::from_secs(2), || stopped(&view, a)));
}
