//! Measures, on the emulated base station, the achieved radio exchange rate and per-robot
//! update rate with 1, 4 and 8 robots driven by 100 Hz control loops, and the watchdog's stop
//! latency (last controller write -> every robot's wheels at zero).
//!
//! ```text
//! cargo run -p coop-hal --example elisa3_rates                     # in-process emulator
//! cargo run -p coop-hal --example elisa3_rates -- --socket /tmp/coop-elisa3.sock
//!     # through `coop emulate elisa3 --robots 1,2,3,4,5,6,7,8` (rates only)
//! ```

use std::path::PathBuf;
use std::time::{Duration, Instant};

use coop_agents::Vector;
use coop_hal::elisa3::backend::{Elisa3Backend, Elisa3Config};
use coop_hal::elisa3::command_packet::RobotAddress;
use coop_hal::elisa3::emulator::{EmulatedBaseStation, EmulatorConfig, EmulatorView};
use coop_hal::elisa3::socket_link::SocketLink;
use coop_hal::elisa3::speed::WheelSpeed;
use coop_hal::elisa3::station::{Station, StationConfig};
use coop_hal::elisa3::transport::BaseStationTransport;
use coop_hal::{JointCommand, RobotBackend};

const RUN: Duration = Duration::from_secs(3);

fn start(
    n: usize,
    socket: Option<&PathBuf>,
) -> (Station, Vec<Elisa3Backend>, Option<EmulatorView>) {
    let emu = EmulatorConfig::line(n, 1);
    let addresses: Vec<RobotAddress> = emu.robots.iter().map(|r| r.0).collect();
    let (transport, view): (Box<dyn BaseStationTransport>, _) = match socket {
        Some(path) => (
            Box::new(SocketLink::connect(path).expect("connect to coop emulate elisa3")),
            None,
        ),
        None => {
            let e = EmulatedBaseStation::new(emu).unwrap();
            let v = e.view();
            (Box::new(e), Some(v))
        }
    };
    let station = Station::start(StationConfig::new(&addresses), transport).unwrap();
    let robots = addresses
        .iter()
        .map(|&a| {
            let mut b = Elisa3Backend::new(&station, Elisa3Config::new(a)).unwrap();
            b.configure().unwrap();
            b.activate().unwrap();
            b
        })
        .collect();
    (station, robots, view)
}

/// One 100 Hz loop step for every robot; a gentle circle so the wheels are never all zero.
/// Errors (a watchdog trip after a scheduling stall on a loaded machine) end the run.
fn step(robots: &mut [Elisa3Backend], k: usize) -> Result<(), coop_hal::BackendError> {
    let phase = k as f64 * 0.01;
    let tau = Vector::<2>::new(0.05 * phase.cos(), 0.05 * phase.sin());
    for r in robots.iter_mut() {
        r.read()?;
        r.write(&JointCommand { tau })?;
    }
    Ok(())
}

fn rates(n: usize, socket: Option<&PathBuf>) {
    let (station, mut robots, _) = start(n, socket);
    let before = station.stats();
    let t0 = Instant::now();
    let mut next = t0;
    let mut k = 0;
    while t0.elapsed() < RUN {
        if let Err(e) = step(&mut robots, k) {
            println!(
                "{n} robots: run ended early after {:.2} s: {e}",
                t0.elapsed().as_secs_f64()
            );
            return;
        }
        k += 1;
        next += Duration::from_millis(10);
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let loop_hz = k as f64 / t0.elapsed().as_secs_f64();
    let after = station.stats();
    let dt = after.elapsed_s - before.elapsed_s;
    let ex_hz = (after.exchanges - before.exchanges) as f64 / dt;
    let per_robot: Vec<f64> = after
        .robots
        .iter()
        .zip(&before.robots)
        .map(|(a, b)| (a.acks - b.acks) as f64 / dt)
        .collect();
    let min = per_robot.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = per_robot.iter().cloned().fold(0.0, f64::max);
    println!(
        "{n} robots: exchanges {ex_hz:.1} Hz (nominal 250), per-robot updates {min:.1}..{max:.1} Hz (nominal {:.1}), control loop {loop_hz:.1} Hz, failed exchanges {}",
        after.nominal_robot_rate_hz, after.failed_exchanges
    );
}

fn watchdog_latency(trials: usize) {
    let mut samples = Vec::with_capacity(trials);
    for _ in 0..trials {
        let (station, mut robots, view) = start(8, None);
        let view = view.unwrap();
        let mut k = 0;
        let mut healthy = true;
        for _ in 0..21 {
            healthy &= step(&mut robots, k).is_ok();
            k += 1;
            if k < 21 {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        if !healthy {
            println!("trial skipped: the watchdog tripped early (scheduling stall)");
            continue;
        }
        let last_write = Instant::now();
        let addrs: Vec<_> = robots.iter().map(|r| r.address()).collect();
        let zero = |a| view.probe(a).unwrap().set_points == (WheelSpeed::ZERO, WheelSpeed::ZERO);
        while !addrs.iter().all(|&a| zero(a)) {
            assert!(
                last_write.elapsed() < Duration::from_secs(2),
                "watchdog did not fire"
            );
            std::thread::sleep(Duration::from_micros(200));
        }
        let latency = addrs
            .iter()
            .map(|&a| view.probe(a).unwrap().stopped_at.unwrap() - last_write)
            .max()
            .unwrap();
        samples.push(latency.as_secs_f64() * 1e3);
        drop(robots);
        drop(station);
    }
    samples.sort_by(f64::total_cmp);
    if samples.is_empty() {
        println!("no watchdog trial completed");
        return;
    }
    let trials = samples.len();
    println!(
        "watchdog (50 ms, 8 robots, 2 groups): last write -> all wheels zero: min {:.1} ms, median {:.1} ms, max {:.1} ms over {trials} trials",
        samples[0],
        samples[trials / 2],
        samples[trials - 1]
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let socket = args
        .iter()
        .position(|a| a == "--socket")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from);
    for n in [1, 4, 8] {
        rates(n, socket.as_ref());
    }
    if socket.is_none() {
        watchdog_latency(20);
    }
}
