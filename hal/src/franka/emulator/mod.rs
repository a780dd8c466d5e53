//! An FCI server that the real libfranka (and coop's client) can drive: protocol versions 5 and
//! 10, a simulated 7-dof arm at 1 kHz with the robot's gravity compensation and its joints'
//! drives, every motion generator with the robot's impedance controllers or the client's torques,
//! reflexes like the robot's with libfranka's names, one controlling client at a time, and the
//! command success rate in the state and in a final report.
//!
//! ```no_run
//! # use coop_hal::franka::emulator::{spawn, EmulatorConfig, FlangePose};
//! # fn demo<M: coop_agents::MechanicalModel<7, 7, 2> + FlangePose + Clone + Send + 'static>(model: M) {
//! let handle = spawn(EmulatorConfig::loopback(0), model).unwrap();
//! let addr = handle.local_addr(); // connect a client here
//! let report = handle.stop().unwrap();
//! println!("{}", report.summary_json());
//! # }
//! ```

pub mod connection;
pub mod contact;
pub mod controller;
pub mod drives;
pub mod generator;
pub mod gripper;
pub mod kinematics;
pub mod link_stats;
pub mod payload;
pub mod plant;
pub mod port;
pub mod robot;
pub mod server;

use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use coop_agents::MechanicalModel;

pub use connection::ConnectionLimits;
pub use contact::ContactModel;
pub use drives::JointDrives;
pub use gripper::GripperConfig;
pub use kinematics::FlangePose;
pub use payload::{EndEffector, FlangeBody};
pub use port::PortCounters;
pub use server::LiveCounters;

use super::limits::{JointLimits, PANDA_LIMITS};
use super::wire::ProtocolVersion;

/// The URDF served in reply to GetRobotModel (v10).
pub const PANDA_FCI_URDF: &str = include_str!("panda_fci.urdf");

/// The Panda arm of the URDF the emulator serves (franka_description inertials, no end
/// effector): the model to give the emulator, which adds the configured end effector and load.
pub fn panda_arm(
) -> Result<coop_agents::models::panda::PandaModel, coop_agents::models::panda::PandaModelError> {
    coop_agents::models::panda::PandaModel::from_urdf_str(PANDA_FCI_URDF, "panda_fci.urdf")
}

/// The simulated Panda with the Franka Hand on its flange: the rigid-body dynamics of the
/// emulator's default plant ([`panda_arm`] carrying [`EndEffector::franka_hand`]).
pub fn panda_model(
) -> Result<coop_agents::models::panda::PandaModel, coop_agents::models::panda::PandaModelError> {
    Ok(panda_arm()?.with_flange_payload(&EndEffector::franka_hand().body.rigid_body()))
}

/// libfranka's communication-test start pose (docs/hardware.md A.3), rad.
pub const READY_POSE: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_4,
    0.0,
    -3.0 * std::f64::consts::FRAC_PI_4,
    0.0,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_4,
];

/// Which client versions the emulator accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VersionPolicy {
    /// Like a real robot: one server version; other clients get IncompatibleLibraryVersion.
    Fixed(ProtocolVersion),
    /// Accept version 5 or 10 and answer in the client's version.
    Auto,
}

/// Emulator settings.
#[derive(Clone, Debug)]
pub struct EmulatorConfig {
    /// Address to bind TCP and UDP on.
    pub bind: IpAddr,
    /// TCP command port (the real robot uses 1337; libfranka always connects there).
    pub port: u16,
    pub version: VersionPolicy,
    /// Initial joint configuration (rad).
    pub q_start: [f64; 7],
    pub limits: JointLimits,
    /// Stop by itself after this long.
    pub duration: Option<Duration>,
    /// Bounds of every TCP connection (handshake and stall deadlines, buffer caps).
    pub connection: ConnectionLimits,
    /// Reflected motor inertia and joint friction of the plant.
    pub drives: JointDrives,
    /// The end effector configured for the robot (added to the model given to [`spawn`]).
    pub end_effector: EndEffector,
    /// An environment the end effector meets (a plane or a spring), if any.
    pub contact: Option<ContactModel>,
    /// The Franka Hand's server (only with a hand), on its own port.
    pub gripper: Option<GripperConfig>,
}

impl EmulatorConfig {
    /// The Panda digital twin on 127.0.0.1:`port`: [`EmulatorConfig::loopback`] with the
    /// Panda's drives ([`JointDrives::PANDA`]) and the Franka Hand. Give it [`panda_arm`].
    pub fn panda(port: u16) -> Self {
        EmulatorConfig {
            drives: JointDrives::PANDA,
            end_effector: EndEffector::franka_hand(),
            // libfranka's gripper port is the arm's plus one (1337, 1338).
            gripper: Some(GripperConfig {
                port: if port == 0 { 0 } else { port.saturating_add(1) },
                object_width: None,
            }),
            ..Self::loopback(port)
        }
    }

    /// 127.0.0.1:`port` (0 = any free port), both versions, ready pose, Panda limits, a rigid
    /// plant and no end effector beyond the model given (the model's rigid-body dynamics alone,
    /// for tests with other arms).
    pub fn loopback(port: u16) -> Self {
        EmulatorConfig {
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port,
            version: VersionPolicy::Auto,
            q_start: READY_POSE,
            limits: PANDA_LIMITS,
            duration: None,
            connection: ConnectionLimits::default(),
            drives: JointDrives::RIGID,
            end_effector: EndEffector::none(),
            contact: None,
            gripper: None,
        }
    }
}

/// What one client session did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SessionReport {
    /// Protocol version agreed in Connect (`None` if Connect never succeeded).
    pub version: Option<u16>,
    pub duration: Duration,
    pub states_sent: u64,
    /// Cycles in which a command was expected (a motion was running).
    pub commands_expected: u64,
    pub commands_on_time: u64,
    pub commands_late: u64,
    pub datagrams_malformed: u64,
    pub worst_miss_run: u32,
    /// `commands_on_time / commands_expected` (1 when nothing was expected).
    pub success_rate: f64,
    pub motions_started: u64,
    pub motions_finished: u64,
    pub reflexes: Vec<String>,
    /// How the session ended (`PeerClosed`, `NotReading`, `ProtocolErrors`, ...).
    pub close_reason: String,
}

impl SessionReport {
    fn from_robot<M>(
        robot: &robot::EmulatedRobot<M>,
        version: Option<ProtocolVersion>,
        duration: Duration,
        states_sent: u64,
    ) -> Self {
        SessionReport {
            version: version.map(|v| v.number()),
            duration,
            states_sent,
            commands_expected: robot.stats.expected,
            commands_on_time: robot.stats.on_time,
            commands_late: robot.stats.late,
            datagrams_malformed: robot.stats.malformed,
            worst_miss_run: robot.stats.worst_miss_run,
            success_rate: robot.stats.total_rate(),
            motions_started: robot.motions_started,
            motions_finished: robot.motions_finished,
            reflexes: robot.reflexes.clone(),
            close_reason: String::new(),
        }
    }

    /// One JSON object (no external serializer needed).
    pub fn to_json(&self) -> String {
        let reflexes: Vec<String> = self.reflexes.iter().map(|r| format!("\"{r}\"")).collect();
        format!(
            "{{\"version\":{},\"duration_s\":{:.3},\"states_sent\":{},\"commands_expected\":{},\"commands_on_time\":{},\"commands_late\":{},\"datagrams_malformed\":{},\"worst_miss_run\":{},\"success_rate\":{:.5},\"motions_started\":{},\"motions_finished\":{},\"reflexes\":[{}],\"close_reason\":\"{}\"}}",
            self.version.map_or("null".to_string(), |v| v.to_string()),
            self.duration.as_secs_f64(),
            self.states_sent,
            self.commands_expected,
            self.commands_on_time,
            self.commands_late,
            self.datagrams_malformed,
            self.worst_miss_run,
            self.success_rate,
            self.motions_started,
            self.motions_finished,
            reflexes.join(","),
            self.close_reason
        )
    }
}

/// The emulator's final report.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EmulatorReport {
    pub duration: Duration,
    pub sessions: Vec<SessionReport>,
    /// Connect versions refused (the first [`server::KEPT_PROTOCOL_ERRORS`]).
    pub rejected_versions: Vec<u16>,
    /// Requests that did not decode: the first [`server::KEPT_PROTOCOL_ERRORS`] texts.
    pub protocol_errors: Vec<String>,
    /// Requests that did not decode, all counted.
    pub protocol_errors_total: u64,
    /// What the command port did with connections.
    pub connections: PortCounters,
    /// The gripper server: connections, commands answered (`None` without a hand).
    pub gripper: Option<(PortCounters, u64)>,
    /// Joint configuration at the end (rad).
    pub final_q: [f64; 7],
    /// Cycles that took longer than one period (the emulator then stretched its period; in a
    /// debug build the Panda's RK4 alone can exceed 1 ms).
    pub overrun_cycles: u64,
}

impl EmulatorReport {
    /// Success rate over all sessions' expected commands (1 when none).
    pub fn success_rate(&self) -> f64 {
        let expected: u64 = self.sessions.iter().map(|s| s.commands_expected).sum();
        let on_time: u64 = self.sessions.iter().map(|s| s.commands_on_time).sum();
        if expected == 0 {
            1.0
        } else {
            on_time as f64 / expected as f64
        }
    }

    /// JSON summary for the command line and the tests.
    pub fn summary_json(&self) -> String {
        let sessions: Vec<String> = self.sessions.iter().map(|s| s.to_json()).collect();
        let errors: Vec<String> = self
            .protocol_errors
            .iter()
            .map(|e| format!("{e:?}"))
            .collect();
        format!(
            "{{\"duration_s\":{:.3},\"success_rate\":{:.5},\"overrun_cycles\":{},\"sessions\":[{}],\"rejected_versions\":{:?},\"protocol_errors\":[{}],\"protocol_errors_total\":{},\"connections\":{},\"gripper\":{}}}",
            self.duration.as_secs_f64(),
            self.success_rate(),
            self.overrun_cycles,
            sessions.join(","),
            self.rejected_versions,
            errors.join(","),
            self.protocol_errors_total,
            self.connections.to_json(),
            self.gripper.map_or("null".to_string(), |(c, n)| format!(
                "{{\"connections\":{},\"commands\":{n}}}",
                c.to_json()
            ))
        )
    }
}

/// Why the emulator could not start or failed.
#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    #[error("cannot bind the FCI emulator to {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        #[source]
        source: std::io::Error,
    },
    #[error("FCI emulator I/O: {0}")]
    Io(#[from] std::io::Error),
    #[error("FCI emulator thread panicked")]
    Panicked,
}

/// A running emulator thread.
pub struct EmulatorHandle {
    addr: SocketAddr,
    gripper_addr: Option<SocketAddr>,
    stop: Arc<AtomicBool>,
    live: Arc<LiveCounters>,
    thread: JoinHandle<std::io::Result<EmulatorReport>>,
}

impl EmulatorHandle {
    /// TCP address of the gripper server, if the robot has a hand.
    pub fn gripper_addr(&self) -> Option<SocketAddr> {
        self.gripper_addr
    }

    /// TCP address clients connect to.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Counters readable while it runs.
    pub fn live(&self) -> &LiveCounters {
        &self.live
    }

    /// Wait until `done()` holds for the live counters, at most `timeout`. True if it held.
    pub fn wait_until(&self, timeout: Duration, done: impl Fn(&LiveCounters) -> bool) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if done(&self.live) {
                return true;
            }
            if self.thread.is_finished() {
                return done(&self.live);
            }
            std::thread::park_timeout(Duration::from_millis(2));
        }
        done(&self.live)
    }

    /// Wait until no client controls the robot (a client that just disconnected is noticed
    /// within a cycle; until then a new client is refused), at most `timeout`.
    pub fn wait_free(&self, timeout: Duration) -> bool {
        self.wait_until(timeout, |l| !l.controlled.load(Ordering::Relaxed))
    }

    /// Stop and return the report.
    pub fn stop(self) -> Result<EmulatorReport, EmulatorError> {
        self.stop.store(true, Ordering::Relaxed);
        self.join()
    }

    /// Wait for a `duration`-limited emulator to end.
    pub fn join(self) -> Result<EmulatorReport, EmulatorError> {
        match self.thread.join() {
            Ok(r) => Ok(r?),
            Err(_) => Err(EmulatorError::Panicked),
        }
    }
}

/// Bind and run the emulator on its own thread.
pub fn spawn<M>(config: EmulatorConfig, model: M) -> Result<EmulatorHandle, EmulatorError>
where
    M: MechanicalModel<7, 7, 2> + FlangePose + Clone + Send + 'static,
{
    let want = SocketAddr::new(config.bind, config.port);
    let listener =
        TcpListener::bind(want).map_err(|source| EmulatorError::Bind { addr: want, source })?;
    let addr = listener.local_addr()?;
    let gripper = bind_gripper(&config)?;
    let gripper_addr = gripper.as_ref().map(|l| l.local_addr()).transpose()?;
    let stop = Arc::new(AtomicBool::new(false));
    let live = Arc::new(LiveCounters::default());
    let (stop2, live2) = (stop.clone(), live.clone());
    let thread = std::thread::Builder::new()
        .name("fci-emulator".into())
        .spawn(move || server::run(&config, model, listener, gripper, &stop2, &live2))?;
    Ok(EmulatorHandle {
        addr,
        gripper_addr,
        stop,
        live,
        thread,
    })
}

/// Bind and run on the calling thread until `config.duration` passes (the `coop emulate panda`
/// command).
pub fn run_blocking<M>(config: EmulatorConfig, model: M) -> Result<EmulatorReport, EmulatorError>
where
    M: MechanicalModel<7, 7, 2> + FlangePose + Clone,
{
    let want = SocketAddr::new(config.bind, config.port);
    let listener =
        TcpListener::bind(want).map_err(|source| EmulatorError::Bind { addr: want, source })?;
    run_on(config, model, listener)
}

/// Run on the calling thread on an already bound `listener` (so that the caller can say where,
/// e.g. after binding port 0) until `config.duration` passes.
pub fn run_on<M>(
    config: EmulatorConfig,
    model: M,
    listener: TcpListener,
) -> Result<EmulatorReport, EmulatorError>
where
    M: MechanicalModel<7, 7, 2> + FlangePose + Clone,
{
    run_on_until(config, model, listener, &AtomicBool::new(false))
}

/// [`run_on`] until `stop` is set (a signal handler's flag, say) or `config.duration` passes.
pub fn run_on_until<M>(
    config: EmulatorConfig,
    model: M,
    listener: TcpListener,
    stop: &AtomicBool,
) -> Result<EmulatorReport, EmulatorError>
where
    M: MechanicalModel<7, 7, 2> + FlangePose + Clone,
{
    let gripper = bind_gripper(&config)?;
    let live = Arc::new(LiveCounters::default());
    Ok(server::run(&config, model, listener, gripper, stop, &live)?)
}

/// The gripper server's listener, if the configuration has one.
pub fn bind_gripper(config: &EmulatorConfig) -> Result<Option<TcpListener>, EmulatorError> {
    config
        .gripper
        .map(|g| {
            let want = SocketAddr::new(config.bind, g.port);
            TcpListener::bind(want).map_err(|source| EmulatorError::Bind { addr: want, source })
        })
        .transpose()
}
