//! A libfranka-style FCI client: connect with a version check, read states, run a 1 kHz torque
//! loop paced by the robot's state stream.
//!
//! Torque semantics (libfranka, docs/hardware.md A.4): `tau_J_d` is the desired link-side torque
//! **without gravity**; the robot adds its own gravity and friction compensation. A controller
//! written for the full model `M q_ddot + C q_dot + g = tau` must send `tau - g(q)`.
//!
//! Besides torque control, every motion generator of the robot runs through the same Move
//! ([`Robot::start_motion`], [`Robot::write_motion`], [`Robot::control_motion`]): joint position
//! or velocity, Cartesian pose or velocity, each with the robot's joint or Cartesian impedance
//! controller or with the client's torques (libfranka's `control(torque_cb, motion_cb)`).
//!
//! The 1 kHz path ([`Robot::read_control`], [`Robot::write_control`], [`Robot::write_motion`])
//! allocates nothing and makes only socket calls and clock reads.

use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use super::error::FrankaError;
use super::limits::{ControlDefaults, JointLimits, PANDA_LIMITS};
use super::motion::{ControllerChoice, GeneratorMode, MotionStep, MotionTarget};
use super::realtime::{set_current_thread_fifo, RealtimeConfig};
use super::tcp_channel::TcpChannel;
use super::torque_guard::{GuardStats, TorqueGuard};
use super::watchdog::{DeadlineWatchdog, WatchdogConfig};
use super::wire::status::{
    ConnectStatus, MoveStatus, RecoveryStatus, SetterStatus, StopMoveStatus,
};
use super::wire::tcp::{CollisionBehavior, Command, Load, MoveRequest, Request, ResponseHead};
use super::wire::{
    ControllerModeState, MotionGeneratorState, ProtocolVersion, RobotCommand, RobotMode,
    RobotState, MAX_STATE_SIZE,
};

/// What a torque callback returns each cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torques {
    /// Desired joint torques without gravity (N m).
    pub tau_j: [f64; 7],
    /// End the motion after this command.
    pub finished: bool,
}

/// Connection and control settings.
#[derive(Clone, Copy, Debug)]
pub struct ConnectOptions {
    /// TCP connect and response timeout.
    pub tcp_timeout: Duration,
    /// UDP receive timeout (libfranka: 1 s).
    pub udp_timeout: Duration,
    /// Limits checked before every command.
    pub limits: JointLimits,
    /// Filter and rate limiter; `None` = libfranka's defaults for the version.
    pub control: Option<ControlDefaults>,
    /// Deadline watchdog of the torque loop.
    pub watchdog: WatchdogConfig,
    /// Real-time priority of the thread that starts a torque motion.
    pub realtime: RealtimeConfig,
}

impl Default for ConnectOptions {
    fn default() -> Self {
        ConnectOptions {
            tcp_timeout: Duration::from_secs(5),
            udp_timeout: Duration::from_secs(1),
            limits: PANDA_LIMITS,
            control: None,
            watchdog: WatchdogConfig::default(),
            realtime: RealtimeConfig::Enforce,
        }
    }
}

/// Counts of one torque session.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlSummary {
    /// Commands sent.
    pub cycles: u64,
    /// States the loop never saw (sum of period - 1 ms).
    pub states_skipped: u64,
    /// The robot's `control_command_success_rate` in the last state of the motion.
    pub last_success_rate: f64,
    pub guard: GuardStats,
    /// Deadline misses counted by the watchdog.
    pub deadline_misses: u64,
}

#[derive(Clone, Copy, Debug)]
struct ActiveMotion {
    move_id: u32,
    generator: MotionGeneratorState,
    controller: ControllerModeState,
    /// The client's generator (`None` for torque-only control, also in v5 where the robot runs
    /// a zero joint-velocity generator for it).
    mode: Option<GeneratorMode>,
    external: bool,
    /// message_id of the previous control read; `None` before the first.
    last_read_id: Option<u64>,
    last_command: RobotCommand,
    summary: ControlSummary,
}

/// A connection to one robot.
pub struct Robot {
    version: ProtocolVersion,
    options: ConnectOptions,
    tcp: TcpChannel,
    udp: UdpSocket,
    robot_udp: SocketAddr,
    server_version: u16,
    state: RobotState,
    rx: [u8; MAX_STATE_SIZE + 1],
    tx: [u8; 371],
    guard: TorqueGuard,
    watchdog: DeadlineWatchdog,
    motion: Option<ActiveMotion>,
}

impl Robot {
    /// Connect to `addr` (e.g. `"172.16.0.2:1337"`) speaking `version`.
    pub fn connect(
        addr: impl ToSocketAddrs,
        version: ProtocolVersion,
    ) -> Result<Robot, FrankaError> {
        Self::connect_with(addr, version, ConnectOptions::default())
    }

    /// Connect with explicit options: TCP connect, UDP bind, Connect with version check, first
    /// state (docs/hardware.md A.1).
    pub fn connect_with(
        addr: impl ToSocketAddrs,
        version: ProtocolVersion,
        options: ConnectOptions,
    ) -> Result<Robot, FrankaError> {
        let addr = addr
            .to_socket_addrs()
            .map_err(FrankaError::net("resolving the robot address"))?
            .next()
            .ok_or(FrankaError::WrongState(
                "the robot address resolved to nothing",
            ))?;
        let stream =
            TcpStream::connect_timeout(&addr, options.tcp_timeout).map_err(|e| match e.kind() {
                std::io::ErrorKind::ConnectionRefused => FrankaError::ConnectionRefused { addr },
                _ => FrankaError::Network {
                    context: "connecting TCP to the robot",
                    source: e,
                },
            })?;
        stream
            .set_nodelay(true)
            .map_err(FrankaError::net("setting TCP_NODELAY"))?;
        stream
            .set_read_timeout(Some(options.tcp_timeout))
            .map_err(FrankaError::net("setting the TCP timeout"))?;
        let bind: SocketAddr = if addr.is_ipv4() {
            "0.0.0.0:0"
        } else {
            "[::]:0"
        }
        .parse()
        .expect("literal address");
        let udp = UdpSocket::bind(bind).map_err(FrankaError::net("binding the UDP socket"))?;
        udp.set_read_timeout(Some(options.udp_timeout))
            .map_err(FrankaError::net("setting the UDP timeout"))?;
        let udp_port = udp
            .local_addr()
            .map_err(FrankaError::net("reading the UDP port"))?
            .port();

        let mut tcp = TcpChannel::new(stream, version);
        let id = tcp.send(&Request::Connect {
            version: version.number(),
            udp_port,
        })?;
        let head = tcp.wait(Command::Connect, id, options.tcp_timeout, || Ok(()))?;
        let server = head.server_version.unwrap_or(0);
        match ConnectStatus::from_u8(head.status, version)? {
            ConnectStatus::Success if server == version.number() => {}
            _ => {
                return Err(FrankaError::IncompatibleVersion {
                    server,
                    library: version.number(),
                })
            }
        }
        tcp.set_nonblocking(true)?;

        let defaults = options
            .control
            .unwrap_or(ControlDefaults::for_version(version));
        let mut robot = Robot {
            version,
            options,
            tcp,
            udp,
            robot_udp: addr,
            server_version: server,
            state: RobotState::default(),
            rx: [0; MAX_STATE_SIZE + 1],
            tx: [0; 371],
            guard: TorqueGuard::new(options.limits, defaults),
            watchdog: DeadlineWatchdog::new(options.watchdog),
            motion: None,
        };
        robot.receive_state(None)?;
        Ok(robot)
    }

    /// Protocol version spoken.
    pub fn version(&self) -> ProtocolVersion {
        self.version
    }

    /// Version the server announced in Connect.
    pub fn server_version(&self) -> u16 {
        self.server_version
    }

    /// Newest state received.
    pub fn last_state(&self) -> &RobotState {
        &self.state
    }

    /// The torques of the newest command of the running torque motion (N m, gravity excluded),
    /// as sent: after the guard's filter, rate limiter and torque limits. `None` outside a
    /// torque motion or before its first command.
    pub fn last_sent_torques(&self) -> Option<[f64; 7]> {
        self.motion
            .as_ref()
            .filter(|m| m.mode.is_none() && m.summary.cycles > 0)
            .map(|m| m.last_command.control.tau_J_d)
    }

    /// True while a motion started by this client runs.
    pub fn motion_active(&self) -> bool {
        self.motion.is_some()
    }

    /// Receive datagrams until one newer than `after` arrived, then drain the queue and keep the
    /// newest (libfranka's receive rule).
    fn receive_state(&mut self, after: Option<u64>) -> Result<(), FrankaError> {
        let start = Instant::now();
        let mut got = false;
        loop {
            let blocking = !got;
            if !blocking {
                self.udp
                    .set_nonblocking(true)
                    .map_err(FrankaError::net("setting UDP non-blocking"))?;
            }
            let result = self.udp.recv_from(&mut self.rx);
            if !blocking {
                self.udp
                    .set_nonblocking(false)
                    .map_err(FrankaError::net("setting UDP blocking"))?;
            }
            match result {
                Ok((n, from)) => {
                    let state = RobotState::decode(&self.rx[..n], self.version)?;
                    let newest = if got {
                        Some(self.state.message_id)
                    } else {
                        after
                    };
                    if newest.is_none_or(|id| state.message_id > id) {
                        self.state = state;
                        self.robot_udp = from;
                        got = true;
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && got => return Ok(()),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Err(FrankaError::UdpTimeout {
                        waited_ms: start.elapsed().as_millis() as u64,
                    })
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(FrankaError::Network {
                        context: "receiving a robot state",
                        source: e,
                    })
                }
            }
            if !got && start.elapsed() > self.options.udp_timeout {
                return Err(FrankaError::UdpTimeout {
                    waited_ms: start.elapsed().as_millis() as u64,
                });
            }
        }
    }

    /// Wait for a response while keeping the state stream drained.
    fn wait_response(&mut self, command: Command, id: u32) -> Result<ResponseHead, FrankaError> {
        let start = Instant::now();
        loop {
            self.tcp.poll()?;
            if let Some(h) = self.tcp.take(command, id) {
                return Ok(h);
            }
            if start.elapsed() >= self.options.tcp_timeout {
                return Err(FrankaError::ResponseTimeout {
                    command: command.name(),
                    waited_ms: start.elapsed().as_millis() as u64,
                });
            }
            self.receive_state(Some(self.state.message_id))?;
        }
    }

    /// Read the newest state (blocks for one newer than the last read).
    pub fn read_once(&mut self) -> Result<RobotState, FrankaError> {
        self.tcp.poll()?;
        self.receive_state(Some(self.state.message_id))?;
        Ok(self.state)
    }

    fn mode_name(&self) -> &'static str {
        self.state.robot_mode.name()
    }

    fn setter(&mut self, request: Request) -> Result<(), FrankaError> {
        let command = request.command();
        let id = self.tcp.send(&request)?;
        let head = self.wait_response(command, id)?;
        match SetterStatus::from_u8(head.status, self.version)? {
            SetterStatus::Success => Ok(()),
            s => Err(FrankaError::CommandRejected {
                command: command.name(),
                status: s.name(),
                mode: self.mode_name(),
            }),
        }
    }

    /// SetCollisionBehavior with the same thresholds for the acceleration and nominal phases.
    pub fn set_collision_behavior(
        &mut self,
        lower_torque: [f64; 7],
        upper_torque: [f64; 7],
        lower_force: [f64; 6],
        upper_force: [f64; 6],
    ) -> Result<(), FrankaError> {
        self.setter(Request::SetCollisionBehavior(CollisionBehavior {
            lower_torque_thresholds_acceleration: lower_torque,
            upper_torque_thresholds_acceleration: upper_torque,
            lower_torque_thresholds_nominal: lower_torque,
            upper_torque_thresholds_nominal: upper_torque,
            lower_force_thresholds_acceleration: lower_force,
            upper_force_thresholds_acceleration: upper_force,
            lower_force_thresholds_nominal: lower_force,
            upper_force_thresholds_nominal: upper_force,
        }))
    }

    /// SetJointImpedance (N m/rad), used by the robot's internal joint impedance controller.
    pub fn set_joint_impedance(&mut self, k_theta: [f64; 7]) -> Result<(), FrankaError> {
        self.setter(Request::SetJointImpedance { k_theta })
    }

    /// SetCartesianImpedance (N/m, N m/rad).
    pub fn set_cartesian_impedance(&mut self, k_x: [f64; 6]) -> Result<(), FrankaError> {
        self.setter(Request::SetCartesianImpedance { k_x })
    }

    /// SetLoad: external load mass (kg), centre of mass in the flange frame (m), inertia (kg m^2).
    pub fn set_load(&mut self, load: Load) -> Result<(), FrankaError> {
        self.setter(Request::SetLoad(load))
    }

    /// AutomaticErrorRecovery: clears a reflex so motions are accepted again.
    pub fn automatic_error_recovery(&mut self) -> Result<(), FrankaError> {
        let id = self.tcp.send(&Request::AutomaticErrorRecovery)?;
        let head = self.wait_response(Command::AutomaticErrorRecovery, id)?;
        match RecoveryStatus::from_u8(head.status, self.version)? {
            RecoveryStatus::Success => Ok(()),
            s => Err(FrankaError::CommandRejected {
                command: "AutomaticErrorRecovery",
                status: s.name(),
                mode: self.mode_name(),
            }),
        }
    }

    /// StopMove outside a control loop (libfranka's `stop()`).
    pub fn stop(&mut self) -> Result<(), FrankaError> {
        if self.motion.is_some() {
            return self.cancel_motion();
        }
        let id = self.tcp.send(&Request::StopMove)?;
        let head = self.wait_response(Command::StopMove, id)?;
        match StopMoveStatus::from_u8(head.status, self.version)? {
            StopMoveStatus::Success => Ok(()),
            s => Err(FrankaError::CommandRejected {
                command: "StopMove",
                status: s.name(),
                mode: self.mode_name(),
            }),
        }
    }

    /// Start torque-only control: Move (external controller; v5 zero joint-velocity generator,
    /// v10 generator None), wait for MotionStarted and for the state to show the modes.
    /// Returns the first state of the motion.
    pub fn start_torque_control(&mut self) -> Result<RobotState, FrankaError> {
        let request = MoveRequest::torque_control(self.version);
        let generator = match self.version {
            ProtocolVersion::V5 => MotionGeneratorState::JointVelocity,
            ProtocolVersion::V10 => MotionGeneratorState::None,
        };
        self.start_move(
            request,
            generator,
            ControllerModeState::ExternalController,
            None,
        )
    }

    /// Start a motion generator with the robot's impedance controller or the client's torques
    /// (`ControllerChoice::External`). Returns the first state of the motion.
    pub fn start_motion(
        &mut self,
        generator: GeneratorMode,
        controller: ControllerChoice,
    ) -> Result<RobotState, FrankaError> {
        let request = MoveRequest {
            controller_mode: controller.request(),
            motion_generator_mode: generator.request(),
            ..MoveRequest::torque_control(self.version)
        };
        self.start_move(
            request,
            generator.state(),
            controller.state(),
            Some(generator),
        )
    }

    fn start_move(
        &mut self,
        request: MoveRequest,
        generator: MotionGeneratorState,
        controller: ControllerModeState,
        mode: Option<GeneratorMode>,
    ) -> Result<RobotState, FrankaError> {
        if self.motion.is_some() {
            return Err(FrankaError::WrongState("a motion is already running"));
        }
        // Like libfranka's control loop: the thread that runs the motion goes SCHED_FIFO.
        if let Err(e) = set_current_thread_fifo(0) {
            if self.options.realtime == RealtimeConfig::Enforce {
                return Err(FrankaError::Realtime { source: e });
            }
        }
        let move_id = self.tcp.send(&Request::Move(request))?;
        let head = self.wait_response(Command::Move, move_id)?;
        match MoveStatus::from_u8(head.status, self.version)? {
            MoveStatus::MotionStarted => {}
            s => {
                return Err(FrankaError::CommandRejected {
                    command: "Move",
                    status: s.name(),
                    mode: self.mode_name(),
                })
            }
        }
        let start = Instant::now();
        loop {
            self.receive_state(Some(self.state.message_id))?;
            let s = &self.state;
            if s.robot_mode == RobotMode::Move
                && s.motion_generator_mode == generator
                && s.controller_mode == controller
            {
                break;
            }
            self.tcp.poll()?;
            if let Some(h) = self.tcp.take(Command::Move, move_id) {
                let status = MoveStatus::from_u8(h.status, self.version)?;
                return Err(self.motion_error(status));
            }
            if start.elapsed() > self.options.tcp_timeout {
                return Err(FrankaError::ResponseTimeout {
                    command: "Move (state never showed the motion)",
                    waited_ms: start.elapsed().as_millis() as u64,
                });
            }
        }
        self.watchdog.reset();
        self.motion = Some(ActiveMotion {
            move_id,
            generator,
            controller,
            mode,
            external: controller == ControllerModeState::ExternalController,
            last_read_id: None,
            last_command: RobotCommand::default(),
            summary: ControlSummary::default(),
        });
        Ok(self.state)
    }

    fn motion_error(&self, status: MoveStatus) -> FrankaError {
        match status {
            MoveStatus::ReflexAborted => FrankaError::Reflex {
                reasons: self.state.reflex_reason.to_string(),
                status: status.name(),
                success_rate: self.state.control_command_success_rate,
            },
            MoveStatus::Success => {
                FrankaError::Unexpected("unexpected Success reply to a running Move")
            }
            s => FrankaError::MotionAborted {
                status: s.name(),
                detail: "the robot ended the motion",
            },
        }
    }

    /// 1 kHz read inside a torque motion: newest state and the period since the previous read
    /// (0 on the first). Fails with the robot's reason when the motion stopped.
    pub fn read_control(&mut self) -> Result<(RobotState, Duration), FrankaError> {
        let motion = self
            .motion
            .ok_or(FrankaError::WrongState("no torque motion is running"))?;
        self.receive_state(Some(self.state.message_id))?;
        self.tcp.poll()?;
        let s = self.state;
        if s.robot_mode != RobotMode::Move
            || s.motion_generator_mode != motion.generator
            || s.controller_mode != motion.controller
        {
            self.motion = None;
            let head = self.wait_response(Command::Move, motion.move_id)?;
            let status = MoveStatus::from_u8(head.status, self.version)?;
            return Err(self.motion_error(status));
        }
        if let Some(h) = self.tcp.take(Command::Move, motion.move_id) {
            self.motion = None;
            return Err(self.motion_error(MoveStatus::from_u8(h.status, self.version)?));
        }
        let period_ms = motion
            .last_read_id
            .map_or(0, |id| s.message_id.saturating_sub(id));
        if let Some(m) = self.motion.as_mut() {
            m.last_read_id = Some(s.message_id);
            m.summary.states_skipped += period_ms.saturating_sub(1);
            m.summary.last_success_rate = s.control_command_success_rate;
        }
        Ok((s, Duration::from_millis(period_ms)))
    }

    /// 1 kHz write inside a torque motion: checks the state against the joint limits, filters,
    /// limits and checks `tau` (N m, gravity excluded), and sends it for the newest state.
    pub fn write_control(&mut self, tau: &[f64; 7], finished: bool) -> Result<(), FrankaError> {
        match self.motion {
            None => return Err(FrankaError::WrongState("no torque motion is running")),
            Some(m) if m.mode.is_some() => {
                return Err(FrankaError::WrongState(
                    "a motion generator runs: use write_motion",
                ))
            }
            Some(_) => {}
        }
        self.guard.check_state(&self.state)?;
        let tau = self.guard.apply(tau, &self.state)?;
        let mut command = RobotCommand {
            message_id: self.state.message_id,
            ..RobotCommand::default()
        };
        command.control.tau_J_d = tau;
        command.control.torque_command_finished = finished;
        command.motion.motion_generation_finished = finished && self.version == ProtocolVersion::V5;
        self.send_command(&command)?;
        if let Some(m) = self.motion.as_mut() {
            m.last_command = command;
            m.summary.cycles += 1;
            m.summary.guard = self.guard.stats;
        }
        Ok(())
    }

    /// 1 kHz write inside a motion-generator motion: the target (checked as libfranka checks it)
    /// and, with the external controller, the torques (filtered, limited and checked as in
    /// [`Robot::write_control`]); both parts are required together, like libfranka's "partial
    /// robot command" rule.
    pub fn write_motion(
        &mut self,
        target: &MotionTarget,
        tau: Option<&[f64; 7]>,
        finished: bool,
    ) -> Result<(), FrankaError> {
        let Some(motion) = self.motion else {
            return Err(FrankaError::WrongState("no motion is running"));
        };
        let Some(mode) = motion.mode else {
            return Err(FrankaError::WrongState(
                "torque-only control runs: use write_control",
            ));
        };
        let mut command = RobotCommand {
            message_id: self.state.message_id,
            motion: target.encode(mode)?,
            ..RobotCommand::default()
        };
        match (motion.external, tau) {
            (true, Some(tau)) => {
                self.guard.check_state(&self.state)?;
                command.control.tau_J_d = self.guard.apply(tau, &self.state)?;
            }
            (true, None) => {
                return Err(FrankaError::WrongState(
                    "the external controller needs torques with every motion command",
                ))
            }
            (false, Some(_)) => {
                return Err(FrankaError::WrongState(
                    "torques can only be commanded with the external controller",
                ))
            }
            (false, None) => {}
        }
        command.motion.motion_generation_finished = finished;
        self.send_command(&command)?;
        if let Some(m) = self.motion.as_mut() {
            m.last_command = command;
            m.summary.cycles += 1;
            m.summary.guard = self.guard.stats;
        }
        Ok(())
    }

    fn send_command(&mut self, command: &RobotCommand) -> Result<(), FrankaError> {
        let n = command.encode(self.version, &mut self.tx)?;
        self.udp
            .send_to(&self.tx[..n], self.robot_udp)
            .map_err(FrankaError::net("sending a robot command"))?;
        Ok(())
    }

    /// End the motion the libfranka way: repeat the last command flagged finished until the state
    /// shows no generator and no external controller, then read the final Move reply.
    pub fn finish_motion(&mut self) -> Result<ControlSummary, FrankaError> {
        let motion = self
            .motion
            .ok_or(FrankaError::WrongState("no torque motion is running"))?;
        let mut last = motion.last_command;
        if motion.mode.is_some() {
            // libfranka flags the motion part only when a generator runs.
            last.motion.motion_generation_finished = true;
        } else {
            last.control.torque_command_finished = true;
            last.motion.motion_generation_finished = self.version == ProtocolVersion::V5;
        }
        let start = Instant::now();
        while self.state.motion_generator_mode.running()
            || self.state.controller_mode == ControllerModeState::ExternalController
        {
            last.message_id = self.state.message_id;
            self.send_command(&last)?;
            self.receive_state(Some(self.state.message_id))?;
            if start.elapsed() > self.options.tcp_timeout {
                self.motion = None;
                return Err(FrankaError::ResponseTimeout {
                    command: "Move (finish)",
                    waited_ms: start.elapsed().as_millis() as u64,
                });
            }
        }
        self.motion = None;
        let head = self.wait_response(Command::Move, motion.move_id)?;
        match MoveStatus::from_u8(head.status, self.version)? {
            MoveStatus::Success => Ok(motion.summary),
            MoveStatus::ReflexAborted => Err(FrankaError::MotionAborted {
                status: "ReflexAborted",
                detail: "motion finished commanded, but the robot is still moving",
            }),
            s => Err(FrankaError::MotionAborted {
                status: s.name(),
                detail: "while finishing the motion",
            }),
        }
    }

    /// Cancel a running motion: StopMove, wait until the state shows no motion, ignore the Move
    /// reply (libfranka's `cancelMotion`).
    pub fn cancel_motion(&mut self) -> Result<(), FrankaError> {
        let Some(motion) = self.motion.take() else {
            return Ok(());
        };
        let id = self.tcp.send(&Request::StopMove)?;
        let head = self.wait_response(Command::StopMove, id)?;
        let status = StopMoveStatus::from_u8(head.status, self.version)?;
        let start = Instant::now();
        while self.state.motion_generator_mode.running()
            || self.state.controller_mode == ControllerModeState::ExternalController
        {
            self.receive_state(Some(self.state.message_id))?;
            if start.elapsed() > self.options.tcp_timeout {
                return Err(FrankaError::ResponseTimeout {
                    command: "StopMove (motion still running)",
                    waited_ms: start.elapsed().as_millis() as u64,
                });
            }
        }
        self.tcp.poll()?;
        let _ = self.tcp.take(Command::Move, motion.move_id);
        match status {
            StopMoveStatus::Success => Ok(()),
            s => Err(FrankaError::CommandRejected {
                command: "StopMove",
                status: s.name(),
                mode: self.mode_name(),
            }),
        }
    }

    /// Run a torque loop at the robot's 1 kHz: `callback(state, period)` returns the torques
    /// (gravity excluded) and whether to finish. Filter, rate limiter and limit checks apply to
    /// every command; the deadline watchdog stops the motion after repeated overruns. Any error,
    /// and a panic in the callback, sends StopMove before returning.
    pub fn control_torques<F>(&mut self, mut callback: F) -> Result<ControlSummary, FrankaError>
    where
        F: FnMut(&RobotState, Duration) -> Torques,
    {
        self.start_torque_control()?;
        let result = self.cycle_loop(&mut callback);
        self.stop_on_error(result)
    }

    /// Run a motion generator at the robot's 1 kHz: `callback(state, period)` returns the
    /// target, the torques for the external controller and whether to finish. The same checks,
    /// watchdog and StopMove-on-error as [`Robot::control_torques`].
    pub fn control_motion<F>(
        &mut self,
        generator: GeneratorMode,
        controller: ControllerChoice,
        mut callback: F,
    ) -> Result<ControlSummary, FrankaError>
    where
        F: FnMut(&RobotState, Duration) -> MotionStep,
    {
        self.start_motion(generator, controller)?;
        let result = self.cycle_loop(&mut callback);
        self.stop_on_error(result)
    }

    /// A started motion's result; after an error the motion is stopped (StopMove) first.
    fn stop_on_error(
        &mut self,
        result: Result<ControlSummary, FrankaError>,
    ) -> Result<ControlSummary, FrankaError> {
        if result.is_err() {
            let _ = self.cancel_motion();
        }
        result
    }

    /// The 1 kHz cycle of every motion: read the state, call back, send what it returned, let
    /// the deadline watchdog judge the cycle, until the callback says finished. A panic in the
    /// callback stops the motion and goes on unwinding.
    fn cycle_loop<C, F>(&mut self, callback: &mut F) -> Result<ControlSummary, FrankaError>
    where
        C: CycleCommand,
        F: FnMut(&RobotState, Duration) -> C,
    {
        loop {
            let (state, period) = self.read_control()?;
            let t0 = Instant::now();
            let command = match catch_unwind(AssertUnwindSafe(|| callback(&state, period))) {
                Ok(c) => c,
                Err(panic) => {
                    let _ = self.cancel_motion();
                    resume_unwind(panic)
                }
            };
            command.send(self)?;
            // The first cycle has no period to be late against.
            if !period.is_zero() {
                self.watchdog_record(t0.elapsed(), period)?;
            }
            if let Some(m) = self.motion.as_mut() {
                m.summary.deadline_misses = self.watchdog.total_misses;
            }
            if command.finished() {
                return self.finish_motion();
            }
        }
    }

    /// SetNEToEE (libfranka `setEE`): nominal end effector to end effector, column-major.
    pub fn set_ee(&mut self, ne_t_ee: [f64; 16]) -> Result<(), FrankaError> {
        self.setter(Request::SetNEToEE { ne_t_ee })
    }

    /// SetEEToK (libfranka `setK`): end effector to stiffness frame, column-major.
    pub fn set_k(&mut self, ee_t_k: [f64; 16]) -> Result<(), FrankaError> {
        self.setter(Request::SetEEToK { ee_t_k })
    }

    /// Record one externally paced cycle in the watchdog (used by the backend).
    pub(crate) fn watchdog_record(
        &mut self,
        compute: Duration,
        period: Duration,
    ) -> Result<(), FrankaError> {
        self.watchdog
            .record(compute, period)
            .map_err(|consecutive| FrankaError::DeadlineMissed {
                consecutive,
                budget_us: self.watchdog.config.budget.as_micros() as u64,
            })
    }
}

impl Drop for Robot {
    /// Never leave a motion running: StopMove on exit.
    fn drop(&mut self) {
        if self.motion.is_some() {
            let _ = self.cancel_motion();
        }
    }
}

/// What a control callback returns each cycle: sent to the robot by [`Robot::cycle_loop`].
trait CycleCommand {
    fn send(&self, robot: &mut Robot) -> Result<(), FrankaError>;
    fn finished(&self) -> bool;
}

impl CycleCommand for Torques {
    fn send(&self, robot: &mut Robot) -> Result<(), FrankaError> {
        robot.write_control(&self.tau_j, self.finished)
    }
    fn finished(&self) -> bool {
        self.finished
    }
}

impl CycleCommand for MotionStep {
    fn send(&self, robot: &mut Robot) -> Result<(), FrankaError> {
        robot.write_motion(&self.target, self.tau.as_ref(), self.finished)
    }
    fn finished(&self) -> bool {
        self.finished
    }
}
