//! `coop emulate elisa3`: the GCtronic radio base station with N simulated Elisa-3 robots, as a
//! process. Controllers reach it through `coop_hal::elisa3::socket_link::SocketLink`: a Unix
//! datagram socket carrying exactly the 64-byte USB packets (format in that module's docs), so
//! the same `BaseStationTransport` trait serves the real station and this emulator.
//!
//! Optionally it also plays the camera: `--pose-feed 127.0.0.1:47000` sends every robot's true
//! pose in the EPOS UDP format (`coop_hal::elisa3::pose_feed`) at `--pose-rate-hz`.
//! Ctrl-C (SIGINT) or SIGTERM ends it cleanly and prints the counters.

use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use coop_hal::elisa3::command_packet::RobotAddress;
use coop_hal::elisa3::emulator::{
    EmulatedBaseStation, EmulatorClock, EmulatorConfig, EmulatorView,
};
use coop_hal::elisa3::interrupt::{install_interrupt_handler, interrupted};
use coop_hal::elisa3::linearisation::Pose2;
use coop_hal::elisa3::pose_feed::{encode_pose_datagram, PoseDatagram};
use coop_hal::elisa3::robot_sim::RobotSimParams;
use coop_hal::elisa3::socket_link::{SocketServer, DEFAULT_SOCKET_PATH};

/// Arguments of `coop emulate elisa3`.
#[derive(clap::Args, Debug, Clone)]
pub struct EmulateElisa3Args {
    /// Unix datagram socket of the emulated USB link.
    #[arg(long, default_value = DEFAULT_SOCKET_PATH)]
    pub socket: PathBuf,
    /// Robot addresses (the robots' 4-digit numbers), comma separated.
    #[arg(long, value_delimiter = ',', default_value = "3533")]
    pub robots: Vec<u16>,
    /// True start pose "x,y,theta" (m, m, rad) per robot, in the order of --robots; repeat the
    /// option. Default: on a line along y, 0.1 m apart, heading +x.
    #[arg(long = "start", allow_hyphen_values = true)]
    pub starts: Vec<String>,
    /// Probability that one robot's command is lost on the radio (0..1).
    #[arg(long, default_value_t = 0.0)]
    pub radio_loss: f64,
    /// Relative standard deviation of each wheel's measured travel in the onboard odometry.
    #[arg(long, default_value_t = 0.02)]
    pub odometry_noise: f64,
    /// Seed of the odometry noise and radio loss.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also send the true poses as an external pose feed (EPOS over UDP) to this address.
    #[arg(long)]
    pub pose_feed: Option<SocketAddr>,
    /// Rate of the pose feed (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub pose_rate_hz: f64,
}

fn parse_pose(text: &str) -> anyhow::Result<Pose2> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--start {text:?}: expected \"x,y,theta\"");
    }
    let mut v = [0.0; 3];
    for (slot, (name, part)) in v.iter_mut().zip(["x", "y", "theta"].iter().zip(&parts)) {
        *slot = part
            .parse::<f64>()
            .with_context(|| format!("--start {text:?}: {name} = {part:?} is not a number"))?;
        if !slot.is_finite() {
            bail!("--start {text:?}: {name} is not finite");
        }
    }
    Ok(Pose2 {
        x_m: v[0],
        y_m: v[1],
        theta_rad: v[2],
    })
}

/// Check the arguments and build the emulator configuration.
pub fn emulator_config(args: &EmulateElisa3Args) -> anyhow::Result<EmulatorConfig> {
    if args.robots.is_empty() {
        bail!("--robots: at least one robot address is needed");
    }
    if !args.starts.is_empty() && args.starts.len() != args.robots.len() {
        bail!(
            "--start given {} times for {} robots",
            args.starts.len(),
            args.robots.len()
        );
    }
    if !(0.0..=1.0).contains(&args.radio_loss) {
        bail!("--radio-loss {} outside 0..1", args.radio_loss);
    }
    if !(args.odometry_noise.is_finite() && args.odometry_noise >= 0.0) {
        bail!("--odometry-noise {} must be >= 0", args.odometry_noise);
    }
    if !(args.pose_rate_hz.is_finite() && args.pose_rate_hz > 0.0 && args.pose_rate_hz <= 1000.0) {
        bail!("--pose-rate-hz {} outside (0, 1000]", args.pose_rate_hz);
    }
    let mut robots = Vec::with_capacity(args.robots.len());
    for (i, &a) in args.robots.iter().enumerate() {
        let address =
            RobotAddress::new(a).context("--robots: address 0 is reserved for an empty slot")?;
        let pose = match args.starts.get(i) {
            Some(text) => parse_pose(text)?,
            None => Pose2 {
                x_m: 0.0,
                y_m: 0.1 * i as f64,
                theta_rad: 0.0,
            },
        };
        robots.push((address, pose));
    }
    Ok(EmulatorConfig {
        robots,
        sim: RobotSimParams {
            odometry_noise: args.odometry_noise,
            ..RobotSimParams::default()
        },
        radio_loss: args.radio_loss,
        seed: args.seed,
        clock: EmulatorClock::WallClock,
    })
}

/// The camera: true poses of every robot to `target` every `period`, until `should_stop()`.
fn publish_poses(
    view: EmulatorView,
    target: SocketAddr,
    period: Duration,
    should_stop: StopFlag,
) -> std::io::Result<()> {
    let socket = UdpSocket::bind(if target.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    })?;
    let addresses = view.addresses();
    let mut sequence = 0u64;
    let mut next = Instant::now();
    while !should_stop() {
        sequence += 1;
        for &a in &addresses {
            if let Some(p) = view.probe(a) {
                let d = PoseDatagram {
                    address: a.get(),
                    sequence,
                    pose: p.true_pose,
                };
                // A camera does not care whether anyone listens.
                let _ = socket.send_to(&encode_pose_datagram(&d), target);
            }
        }
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now;
        }
    }
    Ok(())
}

/// Run the emulator until SIGINT / SIGTERM.
pub fn run(args: EmulateElisa3Args) -> anyhow::Result<()> {
    install_interrupt_handler().context("installing the Ctrl-C handler")?;
    serve_until(args, Arc::new(interrupted))
}

/// Polled stop condition shared with the camera thread.
pub type StopFlag = Arc<dyn Fn() -> bool + Send + Sync>;

/// The emulator process's body: serve until `should_stop()` returns true.
pub fn serve_until(args: EmulateElisa3Args, should_stop: StopFlag) -> anyhow::Result<()> {
    let config = emulator_config(&args)?;
    let station = EmulatedBaseStation::new(config.clone())?;
    let server = SocketServer::bind(&args.socket)
        .with_context(|| format!("binding the emulated USB link at {}", args.socket.display()))?;
    let robots: Vec<String> = config.robots.iter().map(|(a, _)| a.to_string()).collect();
    eprintln!(
        "coop emulate elisa3: base station with robots [{}] on {} (radio loss {}, odometry noise {}, seed {})",
        robots.join(", "),
        args.socket.display(),
        args.radio_loss,
        args.odometry_noise,
        args.seed
    );
    let camera = match args.pose_feed {
        Some(target) => {
            let view = station.view();
            let period = Duration::from_secs_f64(1.0 / args.pose_rate_hz);
            eprintln!(
                "coop emulate elisa3: true poses to {target} at {} Hz",
                args.pose_rate_hz
            );
            let stop = should_stop.clone();
            Some(std::thread::spawn(move || {
                publish_poses(view, target, period, stop)
            }))
        }
        None => None,
    };
    let mut refused_shown = 0u32;
    let stats = server.serve(
        &station,
        || should_stop(),
        |why| {
            if refused_shown < 10 {
                eprintln!("coop emulate elisa3: refused a datagram: {why}");
                refused_shown += 1;
            }
        },
    )?;
    if let Some(c) = camera {
        match c.join() {
            Ok(r) => r.context("pose feed")?,
            Err(_) => bail!("pose feed thread panicked"),
        }
    }
    eprintln!(
        "coop emulate elisa3: stopped after {} exchanges, {} refused datagrams, {} answers dropped (client not reading)",
        stats.exchanges, stats.refused, stats.replies_dropped
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: EmulateElisa3Args,
    }

    fn parse(argv: &[&str]) -> EmulateElisa3Args {
        Cli::try_parse_from(std::iter::once("emulate").chain(argv.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn arguments_build_the_emulator() {
        let args = parse(&[
            "--robots",
            "3533,3534",
            "--start",
            "0.5,0.2,1.0",
            "--start",
            "-0.3,0,0",
            "--radio-loss",
            "0.1",
        ]);
        let c = emulator_config(&args).unwrap();
        assert_eq!(c.robots.len(), 2);
        assert_eq!(c.robots[1].0.get(), 3534);
        assert_eq!(
            c.robots[0].1,
            Pose2 {
                x_m: 0.5,
                y_m: 0.2,
                theta_rad: 1.0
            }
        );
        assert_eq!(c.robots[1].1.x_m, -0.3);
        assert_eq!(c.radio_loss, 0.1);
        let default = emulator_config(&parse(&[])).unwrap();
        assert_eq!(default.robots[0].0.get(), 3533);
        assert_eq!(args.socket, PathBuf::from(DEFAULT_SOCKET_PATH));
    }

    /// The process body end to end: a controller reaches it through the socket link, drives a
    /// robot, and the camera feed delivers the true pose.
    #[test]
    fn serves_a_station_and_a_camera_until_stopped() {
        use coop_hal::elisa3::backend::{Elisa3Backend, Elisa3Config};
        use coop_hal::elisa3::pose_feed::decode_pose_datagram;
        use coop_hal::elisa3::socket_link::SocketLink;
        use coop_hal::elisa3::station::{Station, StationConfig};
        use coop_hal::{JointCommand, RobotBackend};
        use std::sync::atomic::{AtomicBool, Ordering};

        let socket =
            std::env::temp_dir().join(format!("coop-emulate-test-{}.sock", std::process::id()));
        let camera = UdpSocket::bind("127.0.0.1:0").unwrap();
        camera
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        let camera_addr = camera.local_addr().unwrap().to_string();
        let socket_arg = socket.to_str().unwrap().to_string();
        let args = parse(&[
            "--socket",
            &socket_arg,
            "--robots",
            "3533,3534",
            "--pose-feed",
            &camera_addr,
        ]);
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = stop.clone();
        let process = std::thread::spawn(move || {
            serve_until(args, Arc::new(move || stop2.load(Ordering::Relaxed)))
        });

        let link = (0..200)
            .find_map(|_| {
                std::thread::sleep(Duration::from_millis(5));
                SocketLink::connect(&socket).ok()
            })
            .expect("emulator socket did not appear");
        let a = RobotAddress::new(3534).unwrap();
        let station = Station::start(
            StationConfig::new(&[RobotAddress::new(3533).unwrap(), a]),
            Box::new(link),
        )
        .unwrap();
        let mut robot = Elisa3Backend::new(&station, Elisa3Config::new(a)).unwrap();
        robot.configure().unwrap();
        let q0 = robot.activate().unwrap().q;
        for _ in 0..30 {
            robot.read().unwrap();
            robot
                .write(&JointCommand {
                    tau: coop_agents::Vector::<2>::new(0.5, 0.0),
                })
                .unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        let q1 = robot.read().unwrap().q;
        assert!(q1[0] - q0[0] > 0.01, "robot did not move: {q0:?} -> {q1:?}");

        let mut buf = [0u8; 64];
        let n = camera.recv(&mut buf).unwrap();
        let d = decode_pose_datagram(&buf[..n]).unwrap();
        assert!(d.address == 3533 || d.address == 3534);

        drop(robot);
        assert_eq!(station.close().unwrap().unconfirmed, vec![]);
        stop.store(true, Ordering::Relaxed);
        process.join().unwrap().unwrap();
        assert!(!socket.exists());
    }

    /// `--socket PATH` never deletes what is not a stale socket of its own.
    #[test]
    fn socket_option_refuses_a_regular_file_and_keeps_it() {
        let file =
            std::env::temp_dir().join(format!("coop-emulate-regular-{}", std::process::id()));
        std::fs::write(&file, b"not a socket").unwrap();
        let args = parse(&["--socket", file.to_str().unwrap()]);
        let err = serve_until(args, Arc::new(|| true)).unwrap_err();
        let text = format!("{err:#}");
        assert!(
            text.contains(file.to_str().unwrap()) && text.contains("regular file"),
            "{text}"
        );
        assert_eq!(std::fs::read(&file).unwrap(), b"not a socket");
        std::fs::remove_file(&file).unwrap();
    }

    #[test]
    fn bad_arguments_name_the_option_and_value() {
        let e = |argv: &[&str]| emulator_config(&parse(argv)).unwrap_err().to_string();
        assert!(e(&["--robots", "0"]).contains("address 0"));
        assert!(e(&["--robots", "1,2", "--start", "0,0,0"])
            .contains("--start given 1 times for 2 robots"));
        assert!(e(&["--start", "0,zero,0"]).contains("y = \"zero\""));
        assert!(e(&["--start", "0,0"]).contains("x,y,theta"));
        assert!(e(&["--radio-loss", "1.5"]).contains("--radio-loss 1.5"));
        assert!(e(&["--odometry-noise=-1"]).contains("--odometry-noise"));
        assert!(e(&["--pose-rate-hz", "0"]).contains("--pose-rate-hz"));
    }
}
