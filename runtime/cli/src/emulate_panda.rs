//! `coop emulate panda`: an FCI server backed by the simulated Panda (its joints' reflected
//! inertia and friction included unless `--drives rigid`), for libfranka (v10, e.g. pylibfranka
//! 0.21) or coop's client (v5 or v10): torque control and every motion generator. Prints the
//! JSON report when it ends (after --duration, or on SIGINT / SIGTERM).
//!
//! Use a release build (`cargo run --release --bin coop -- emulate panda`): in a debug
//! build one RK4 step of the Panda model takes longer than 1 ms, and the emulator then stretches
//! its period (reported as `overrun_cycles`) rather than drop the client's commands.

use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;

use crate::commands::Failure;
use coop_hal::elisa3::interrupt::{install_interrupt_handler, interrupted};
use coop_hal::franka::emulator::{
    panda_arm, run_on_until, ContactModel, EmulatorConfig, EndEffector, JointDrives, VersionPolicy,
};
use coop_hal::franka::ProtocolVersion;

/// Arguments of `coop emulate panda`.
#[derive(clap::Args, Debug)]
pub struct EmulatePandaArgs {
    /// Address to bind (libfranka connects to <address>:1337).
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// TCP command port.
    #[arg(long, default_value_t = 1337)]
    pub port: u16,
    /// Protocol version to speak: 5 (Panda, libfranka 0.9.x) or 10 (FR3, libfranka 0.21).
    /// Without it, the emulator answers each client in the version it asks for.
    #[arg(long, value_parser = ["5", "10"])]
    pub version: Option<String>,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Joint drives of the plant: `panda` (reflected motor inertia and Gaz et al.'s joint
    /// friction, as the real arm) or `rigid` (the rigid-body model alone).
    #[arg(long, default_value = "panda", value_parser = ["panda", "rigid"])]
    pub drives: String,
    /// End effector configured for the robot: `hand` (the Franka Hand; its gripper is served
    /// on the next port) or `none` (the bare flange).
    #[arg(long, default_value = "hand", value_parser = ["hand", "none"])]
    pub end_effector: String,
    /// An environment the end effector meets: `plane:z=Z[,k=N/m][,d=Ns/m]` (a horizontal plane
    /// at height Z m) or `spring:x=X,y=Y,z=Z[,k=..][,d=..]` (a spring to that point).
    #[arg(long)]
    pub contact: Option<String>,
    /// TCP port of the Franka Hand's server (libfranka connects to 1338); default: --port + 1.
    #[arg(long)]
    pub gripper_port: Option<u16>,
    /// Width (m) of an object between the simulated fingers, for grasps to find.
    #[arg(long)]
    pub gripper_object: Option<f64>,
}

/// Run the emulator; the report goes to stdout as one JSON line.
pub fn run(args: &EmulatePandaArgs) -> Result<(), Failure> {
    let mut config = EmulatorConfig::panda(args.port);
    if args.drives == "rigid" {
        config.drives = JointDrives::RIGID;
    }
    if args.end_effector == "none" {
        config.end_effector = EndEffector::none();
        config.gripper = None;
    }
    if let Some(g) = config.gripper.as_mut() {
        if let Some(p) = args.gripper_port {
            g.port = p;
        }
        if let Some(w) = args.gripper_object {
            if !(w.is_finite() && w > 0.0 && w <= coop_hal::franka::emulator::gripper::MAX_WIDTH) {
                return Err(Failure::BadInput(anyhow::anyhow!(
                    "--gripper-object must be a width in (0, 0.08] m, got {w}"
                )));
            }
            g.object_width = Some(w);
        }
    }
    if let Some(text) = &args.contact {
        config.contact = Some(ContactModel::parse(text).map_err(|e| Failure::BadInput(e.into()))?);
    }
    config.bind = args.bind;
    config.version = match args.version.as_deref() {
        Some("5") => VersionPolicy::Fixed(ProtocolVersion::V5),
        Some("10") => VersionPolicy::Fixed(ProtocolVersion::V10),
        _ => VersionPolicy::Auto,
    };
    if let Some(s) = args.duration {
        if !(s.is_finite() && s > 0.0) {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "--duration must be a positive number of seconds, got {s}"
            )));
        }
        config.duration = Some(Duration::from_secs_f64(s));
    }
    let model = panda_arm().context("loading the bundled Panda URDF")?;
    let want = std::net::SocketAddr::new(args.bind, args.port);
    let listener = std::net::TcpListener::bind(want)
        .with_context(|| format!("binding the FCI port {want}"))?;
    // Said once bound, with the real port (`--port 0` picks a free one).
    let at = listener.local_addr().context("the bound FCI address")?;
    if let Some(g) = config.gripper {
        eprintln!(
            "coop: Franka Hand server on {}:{} (object {})",
            args.bind,
            if g.port == 0 {
                "<free port>".to_string()
            } else {
                g.port.to_string()
            },
            g.object_width
                .map_or("none".to_string(), |w| format!("{w} m wide"))
        );
    }
    eprintln!(
        "coop: FCI emulator (simulated Panda, {}, drives {}, end effector {}) listening on {at}, version {}",
        coop_agents::MechanicalModel::kind(&model),
        config.drives.name(),
        config.end_effector.name,
        args.version.as_deref().unwrap_or("5 or 10")
    );
    // SIGINT / SIGTERM end the run like --duration does: the report is still printed.
    install_interrupt_handler().context("installing the SIGINT/SIGTERM handler")?;
    let stop = Arc::new(AtomicBool::new(false));
    let watcher = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                if interrupted() {
                    stop.store(true, Ordering::Relaxed);
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        })
    };
    let report = run_on_until(config, model, listener, &stop);
    stop.store(true, Ordering::Relaxed);
    let _ = watcher.join();
    let report = report.context("FCI emulator")?;
    println!("{}", report.summary_json());
    Ok(())
}
