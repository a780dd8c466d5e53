//! Ctrl-C: a real SIGINT to this process sets the flag; every robot is commanded to zero and
//! stays tripped. Own test binary because the flag is process-wide.

use std::time::{Duration, Instant};

use coop_agents::Vector;
use coop_hal::elisa3::backend::{Elisa3Backend, Elisa3Config};
use coop_hal::elisa3::emulator::{EmulatedBaseStation, EmulatorConfig};
use coop_hal::elisa3::interrupt::{install_interrupt_handler, interrupted};
use coop_hal::elisa3::speed::WheelSpeed;
use coop_hal::elisa3::station::{Station, StationConfig};
use coop_hal::{JointCommand, RobotBackend};

#[test]
fn sigint_stops_every_robot_and_keeps_them_stopped() {
    let emu = EmulatorConfig::line(5, 3533);
    let addrs: Vec<_> = emu.robots.iter().map(|r| r.0).collect();
    let emulator = EmulatedBaseStation::new(emu).unwrap();
    let view = emulator.view();
    let mut config = StationConfig::new(&addrs);
    config.watchdog_timeout = Duration::from_millis(250);
    let station = Station::start(config, Box::new(emulator)).unwrap();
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
    for _ in 0..15 {
        for r in robots.iter_mut() {
            r.read().unwrap();
            r.write(&tau).unwrap();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let moving = |a| view.probe(a).unwrap().set_points != (WheelSpeed::ZERO, WheelSpeed::ZERO);
    assert!(addrs.iter().all(|&a| moving(a)));

    install_interrupt_handler().unwrap();
    // SAFETY: raising a signal whose handler only stores an atomic.
    assert_eq!(unsafe { libc::raise(libc::SIGINT) }, 0);
    assert!(interrupted());

    // The controllers keep writing, as a loop that ignores Ctrl-C would: the robots stop anyway.
    let start = Instant::now();
    let mut refused = 0;
    while addrs.iter().any(|&a| moving(a)) && start.elapsed() < Duration::from_secs(1) {
        for r in robots.iter_mut() {
            if r.write(&tau).is_err() {
                refused += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        addrs.iter().all(|&a| !moving(a)),
        "robots still moving after SIGINT"
    );
    assert!(refused > 0);
    println!(
        "SIGINT -> all 5 robots at zero in {:.1} ms",
        start.elapsed().as_secs_f64() * 1e3
    );

    // Re-activation is refused while the interrupt stands.
    let r = &mut robots[0];
    r.stop().unwrap();
    let e = r.activate().unwrap_err();
    assert!(e.to_string().contains("interrupted"), "{e}");
}
