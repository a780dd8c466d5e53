//! The emulated robot's behaviour, independent of sockets: answers TCP requests, accepts
//! real-time commands, runs the motion generator and the controller once per 1 ms cycle, steps
//! the plant, raises reflexes like the robot and builds the state it streams.
//!
//! Rules (docs/hardware.md A.1-A.4, B.4; docs/fci.md 6):
//! * Move is answered MotionStarted at once and the modes switch in the next state. Any
//!   generator (joint position / velocity, Cartesian pose / velocity, or none for torque-only
//!   control in v10) runs with the external controller (the client's torques) or with the
//!   robot's joint or Cartesian impedance controller ([`super::controller`]); the asynchronous
//!   joint-position generator takes targets at any rate.
//! * A command counts only if it echoes the `message_id` of the newest state sent; a missed one
//!   holds the last torque and extrapolates the generator. 20 misses in a row abort with
//!   `communication_constraints_violation`.
//! * The generator's checks ([`super::generator`]) abort with libfranka's error names; an
//!   external torque with `|d tau_d/dt| > 1000 N m/s` (backward difference, f64 command values)
//!   with `controller_torque_discontinuity`, `|tau_d| > tau_max` or a non-finite torque with
//!   `tau_J_range_violation`; the measured joints leaving their position / velocity limits with
//!   `joint_position_limits_violation` / `joint_velocity_violation`.
//! * A reflex sets robot mode Reflex, modes Idle, the flags in `errors` and `reflex_reason`, and
//!   answers the Move ReflexAborted. AutomaticErrorRecovery clears it.
//! * A finished flag ends the motion: robot mode Idle, then Move Success (the asynchronous
//!   generator first comes to rest).
//! * Setters are refused while a motion runs or a reflex is active (CommandNotPossibleRejected)
//!   and when their values are not finite or not a proper transform (InvalidArgumentRejected).

#![allow(clippy::needless_range_loop)] // seven joints indexed in parallel arrays

use super::contact::{
    thresholds, ContactModel, ExternalEstimate, NewCollision, ACCELERATION_PHASE,
};
use super::controller::{cartesian_impedance, joint_impedance, CartesianTarget, ImpedanceGains};
use super::drives::JointDrives;
use super::generator::{elbow_sign, Context, Generator, GeneratorKind};
use super::kinematics::{
    compose, is_proper_transform, rotation_of, shift_jacobian, translation_of, FlangePose, IDENTITY,
};
use super::link_stats::LinkStats;
use super::payload::{EndEffector, FlangeBody};
use super::plant::Plant;
use crate::franka::limits::{JointLimits, MotionLimits, DELTA_T, PANDA_MOTION_LIMITS};
use crate::franka::wire::errors::index;
use crate::franka::wire::status::{
    ModelStatus, MoveStatus, RecoveryStatus, SetterStatus, StopMoveStatus,
};
use crate::franka::wire::tcp::{
    CollisionBehavior, Command, MoveControllerMode, MoveMotionGeneratorMode, MoveRequest, Request,
};
use crate::franka::wire::{
    ControllerModeState, ErrorFlags, MotionGeneratorState, ProtocolVersion, RobotCommand,
    RobotMode, RobotState, ERROR_NAMES,
};
use coop_agents::{MechanicalModel, Vector};

/// Joint 4 angle where the elbow flips (rad), docs/hardware.md A.2.
pub const Q_ELBOW_FLIP: f64 = -0.467002423653011;

/// Misses in a row that abort the motion (docs/hardware.md A.3).
pub const COMMUNICATION_VIOLATION_MISSES: u32 = 20;

/// A TCP reply the server must send.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reply {
    pub command: Command,
    pub command_id: u32,
    pub status: u8,
    /// GetRobotModel: append the URDF.
    pub with_urdf: bool,
}

#[derive(Clone, Debug)]
struct Motion {
    move_id: u32,
    controller: MoveControllerMode,
    state_generator: MotionGeneratorState,
    /// `None` for torque-only control (v10 generator None).
    generator: Option<Generator>,
    /// message_id of the state that expects the next command.
    expecting: Option<u64>,
    /// A command for `expecting` arrived this cycle (asynchronous generator: the newest one).
    received: Option<RobotCommand>,
}

impl Motion {
    fn is_async(&self) -> bool {
        self.generator.as_ref().is_some_and(|g| g.is_async())
    }
}

/// The end-effector frames of the state: flange -> nominal EE (`F_T_NE`, set in Desk), nominal
/// EE -> EE (`NE_T_EE`, SetNEToEE), EE -> stiffness frame (`EE_T_K`, SetEEToK).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frames {
    pub f_t_ne: [f64; 16],
    pub ne_t_ee: [f64; 16],
    pub ee_t_k: [f64; 16],
}

impl Default for Frames {
    fn default() -> Self {
        Frames {
            f_t_ne: IDENTITY,
            ne_t_ee: IDENTITY,
            ee_t_k: IDENTITY,
        }
    }
}

impl Frames {
    /// `F_T_EE = F_T_NE NE_T_EE`.
    pub fn f_t_ee(&self) -> [f64; 16] {
        compose(&self.f_t_ne, &self.ne_t_ee)
    }
}

/// The emulated robot.
pub struct EmulatedRobot<M> {
    pub plant: Plant<M>,
    /// The arm without end effector and load (the plant's model is this one carrying both).
    arm: M,
    end_effector: EndEffector,
    load: FlangeBody,
    /// The environment, if any.
    pub contact: Option<ContactModel>,
    estimate: ExternalEstimate,
    pub version: ProtocolVersion,
    pub limits: JointLimits,
    pub motion_limits: MotionLimits,
    pub gains: ImpedanceGains,
    /// Last SetCollisionBehavior (`None`: the robot's own defaults).
    pub collision: Option<CollisionBehavior>,
    pub frames: Frames,
    mode: RobotMode,
    motion: Option<Motion>,
    errors: ErrorFlags,
    reflex_reason: ErrorFlags,
    /// Torque held (last accepted command or the internal controller's), N m, gravity excluded.
    tau_d: [f64; 7],
    tau_j_last: [f64; 7],
    /// Commanded end-effector twist of the last cycle (for its rate in joint generators).
    twist_c_last: [f64; 6],
    message_id: u64,
    state: RobotState,
    pub stats: LinkStats,
    /// Reflexes raised this session (names).
    pub reflexes: Vec<String>,
    /// Motions started / finished cleanly this session.
    pub motions_started: u64,
    pub motions_finished: u64,
    /// Motions ended by any means since the emulator started (never reset).
    pub motions_ended_total: u64,
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl<M: MechanicalModel<7, 7, 2> + FlangePose + Clone> EmulatedRobot<M> {
    /// A rigid robot (no drive model, no end effector beyond the model) at rest at `q_start`.
    pub fn new(model: M, q_start: [f64; 7], version: ProtocolVersion, limits: JointLimits) -> Self {
        Self::with_drives(model, JointDrives::RIGID, q_start, version, limits)
    }

    /// A robot whose joints have the given drives.
    pub fn with_drives(
        model: M,
        drives: JointDrives,
        q_start: [f64; 7],
        version: ProtocolVersion,
        limits: JointLimits,
    ) -> Self {
        let mut robot = EmulatedRobot {
            arm: model.clone(),
            end_effector: EndEffector::none(),
            load: FlangeBody::NONE,
            contact: None,
            estimate: ExternalEstimate::default(),
            plant: Plant::with_drives(model, drives, q_start),
            version,
            limits,
            motion_limits: PANDA_MOTION_LIMITS,
            gains: ImpedanceGains::default(),
            collision: None,
            frames: Frames::default(),
            mode: RobotMode::Idle,
            motion: None,
            errors: ErrorFlags::NONE,
            reflex_reason: ErrorFlags::NONE,
            tau_d: [0.0; 7],
            tau_j_last: [0.0; 7],
            twist_c_last: [0.0; 6],
            message_id: 0,
            state: RobotState::default(),
            stats: LinkStats::default(),
            reflexes: Vec::new(),
            motions_started: 0,
            motions_finished: 0,
            motions_ended_total: 0,
        };
        robot.tau_j_last = robot.plant.gravity().into();
        robot.refresh_state();
        robot
    }

    /// The robot with `end_effector` configured (as in Desk): its body on the flange of the
    /// plant and in the state, its frame as `F_T_NE`. Only models that can carry a payload
    /// ([`FlangePose::carrying`]) change their dynamics; others report it only.
    pub fn with_end_effector(mut self, end_effector: EndEffector) -> Self {
        self.end_effector = end_effector;
        self.frames.f_t_ne = end_effector.f_t_ne;
        self.rebuild_payload();
        self.tau_j_last = self.plant.gravity().into();
        self.refresh_state();
        self
    }

    /// The robot in front of `contact` (a plane or a spring at its end effector).
    pub fn with_contact(mut self, contact: Option<ContactModel>) -> Self {
        self.contact = contact;
        self.update_estimate(&mut Vec::new());
        self.refresh_state();
        self
    }

    /// The end effector configured.
    pub fn end_effector(&self) -> &EndEffector {
        &self.end_effector
    }

    /// The plant's model: the arm carrying end effector and load.
    fn rebuild_payload(&mut self) {
        let total = self.end_effector.body.merged(&self.load);
        if let Some(m) = self.arm.carrying(&total) {
            self.plant.model = m;
        }
    }

    /// Robot mode now.
    pub fn mode(&self) -> RobotMode {
        self.mode
    }

    /// The state most recently built by [`EmulatedRobot::cycle`].
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// True if the model gives the flange pose (Cartesian motions possible).
    fn has_kinematics(&self) -> bool {
        let q: [f64; 7] = self.plant.q.into();
        self.plant.model.flange_pose(&q).is_some()
    }

    /// End-effector pose at `q` (column-major): the flange pose times `F_T_EE`, or for models
    /// without kinematics the cooperative coordinates `z = (x, y)` as translation.
    fn ee_pose(&self, q: &[f64; 7], f_t_ee: &[f64; 16]) -> [f64; 16] {
        match self.plant.model.flange_pose(q) {
            Some(f) => compose(&f, f_t_ee),
            None => {
                let z = self.plant.model.end_effector(&Vector::<7>::from(*q));
                let mut t = IDENTITY;
                t[12] = z[0];
                t[13] = z[1];
                t
            }
        }
    }

    /// Geometric Jacobian (rows `v; w`, base axes) of a frame at `offset` from the flange
    /// origin, or `None` without kinematics.
    fn frame_jacobian(&self, q: &[f64; 7], point: &[f64; 16]) -> Option<coop_agents::Matrix<6, 7>> {
        let f = self.plant.model.flange_pose(q)?;
        let j = self.plant.model.flange_jacobian(q)?;
        Some(shift_jacobian(
            &j,
            &(translation_of(point) - translation_of(&f)),
        ))
    }

    fn start_motion(&mut self, command_id: u32, m: &MoveRequest) -> MoveStatus {
        use MoveControllerMode as C;
        use MoveMotionGeneratorMode as G;
        if self.motion.is_some() || self.mode != RobotMode::Idle {
            return MoveStatus::CommandNotPossibleRejected;
        }
        let kind = match m.motion_generator_mode {
            G::JointPosition => Some(GeneratorKind::JointPosition),
            G::JointVelocity => Some(GeneratorKind::JointVelocity),
            G::CartesianPosition => Some(GeneratorKind::CartesianPose),
            G::CartesianVelocity => Some(GeneratorKind::CartesianVelocity),
            G::None => None,
        };
        let cartesian = matches!(
            kind,
            Some(GeneratorKind::CartesianPose | GeneratorKind::CartesianVelocity)
        ) || m.controller_mode == C::CartesianImpedance;
        if kind.is_none() && m.controller_mode != C::ExternalController {
            // An internal controller needs a generator to track.
            return MoveStatus::InvalidArgumentRejected;
        }
        if m.use_async_motion_generator
            && (kind != Some(GeneratorKind::JointPosition)
                || m.controller_mode == C::ExternalController
                || !finite(&m.maximum_velocity))
        {
            return MoveStatus::InvalidArgumentRejected;
        }
        if cartesian && !self.has_kinematics() {
            return MoveStatus::CommandNotPossibleRejected;
        }
        let q: [f64; 7] = self.plant.q.into();
        let pose = self.ee_pose(&q, &self.frames.f_t_ee());
        let generator = kind.map(|k| {
            Generator::new(
                k,
                q,
                pose,
                m.use_async_motion_generator.then_some(m.maximum_velocity),
            )
        });
        let state_generator = match m.motion_generator_mode {
            G::JointPosition => MotionGeneratorState::JointPosition,
            G::JointVelocity => MotionGeneratorState::JointVelocity,
            G::CartesianPosition => MotionGeneratorState::CartesianPosition,
            G::CartesianVelocity => MotionGeneratorState::CartesianVelocity,
            G::None => MotionGeneratorState::None,
        };
        self.motion = Some(Motion {
            move_id: command_id,
            controller: m.controller_mode,
            state_generator,
            generator,
            expecting: None,
            received: None,
        });
        self.mode = RobotMode::Move;
        self.tau_d = [0.0; 7];
        self.reflex_reason = ErrorFlags::NONE;
        self.stats.restart_window();
        self.motions_started += 1;
        MoveStatus::MotionStarted
    }

    /// Answer one TCP request (Connect is the server's job). Replies go into `out`.
    pub fn handle_request(&mut self, command_id: u32, request: &Request, out: &mut Vec<Reply>) {
        let v = self.version;
        let reply = |command: Command, status: u8| Reply {
            command,
            command_id,
            status,
            with_urdf: false,
        };
        let busy = self.mode != RobotMode::Idle || self.motion.is_some();
        let setter = |ok: bool| {
            if busy {
                SetterStatus::CommandNotPossibleRejected
            } else if !ok {
                SetterStatus::InvalidArgumentRejected
            } else {
                SetterStatus::Success
            }
        };
        match request {
            Request::Connect { .. } => {}
            Request::Move(m) => {
                let status = self.start_motion(command_id, m);
                out.push(reply(
                    Command::Move,
                    status.to_u8_or(v, MoveStatus::CommandNotPossibleRejected),
                ));
            }
            Request::StopMove => {
                out.push(reply(
                    Command::StopMove,
                    StopMoveStatus::Success.to_u8_or(v, StopMoveStatus::Success),
                ));
                if let Some(motion) = self.motion.take() {
                    self.mode = RobotMode::Idle;
                    self.plant.hold();
                    self.motions_ended_total += 1;
                    out.push(Reply {
                        command: Command::Move,
                        command_id: motion.move_id,
                        status: MoveStatus::Aborted.to_u8_or(v, MoveStatus::Aborted),
                        with_urdf: false,
                    });
                }
            }
            Request::AutomaticErrorRecovery => {
                let status = match self.mode {
                    RobotMode::Reflex | RobotMode::Idle => {
                        self.mode = RobotMode::Idle;
                        self.errors = ErrorFlags::NONE;
                        self.estimate.clear_collisions();
                        RecoveryStatus::Success
                    }
                    _ => RecoveryStatus::CommandNotPossibleRejected,
                };
                out.push(reply(
                    Command::AutomaticErrorRecovery,
                    status.to_u8_or(v, RecoveryStatus::Aborted),
                ));
            }
            Request::GetRobotModel => out.push(Reply {
                command: Command::GetRobotModel,
                command_id,
                status: ModelStatus::Success.to_u8_or(v, ModelStatus::Success),
                with_urdf: true,
            }),
            Request::LoadModelLibrary { .. } => {
                // Franka's closed-source model library cannot be served; status 1 = Error.
                out.push(reply(Command::LoadModelLibrary, 1));
            }
            other => {
                let status = match other {
                    Request::SetLoad(load) => {
                        let body = FlangeBody {
                            mass: load.m_load,
                            com: load.F_x_Cload,
                            inertia: load.I_load,
                        };
                        let s = setter(body.is_valid());
                        if s == SetterStatus::Success {
                            // The load is now on the flange: the plant carries it and the
                            // robot compensates its gravity.
                            self.load = body;
                            self.rebuild_payload();
                        }
                        s
                    }
                    Request::SetEEToK { ee_t_k } => {
                        let s = setter(is_proper_transform(ee_t_k, 1e-5));
                        if s == SetterStatus::Success {
                            self.frames.ee_t_k = *ee_t_k;
                        }
                        s
                    }
                    Request::SetNEToEE { ne_t_ee } => {
                        let s = setter(is_proper_transform(ne_t_ee, 1e-5));
                        if s == SetterStatus::Success {
                            self.frames.ne_t_ee = *ne_t_ee;
                        }
                        s
                    }
                    Request::SetJointImpedance { k_theta } => {
                        let s = setter(k_theta.iter().all(|k| k.is_finite() && *k >= 0.0));
                        if s == SetterStatus::Success {
                            self.gains.joint = *k_theta;
                        }
                        s
                    }
                    Request::SetCartesianImpedance { k_x } => {
                        let s = setter(k_x.iter().all(|k| k.is_finite() && *k >= 0.0));
                        if s == SetterStatus::Success {
                            self.gains.cartesian = *k_x;
                        }
                        s
                    }
                    Request::SetCollisionBehavior(c) => {
                        let all = [
                            &c.lower_torque_thresholds_acceleration[..],
                            &c.upper_torque_thresholds_acceleration,
                            &c.lower_torque_thresholds_nominal,
                            &c.upper_torque_thresholds_nominal,
                            &c.lower_force_thresholds_acceleration,
                            &c.upper_force_thresholds_acceleration,
                            &c.lower_force_thresholds_nominal,
                            &c.upper_force_thresholds_nominal,
                        ];
                        let s = setter(
                            all.iter()
                                .all(|a| a.iter().all(|x| x.is_finite() && *x >= 0.0)),
                        );
                        if s == SetterStatus::Success {
                            self.collision = Some(*c);
                        }
                        s
                    }
                    _ => setter(true),
                };
                out.push(reply(
                    other.command(),
                    status.to_u8_or(v, SetterStatus::CommandNotPossibleRejected),
                ));
            }
        }
    }

    /// A real-time command arrived. Only an echo of the newest state counts; the asynchronous
    /// generator takes the newest command of any earlier state.
    pub fn on_command(&mut self, command: RobotCommand) {
        let Some(motion) = self.motion.as_mut() else {
            return;
        };
        let asynchronous = motion.is_async();
        match motion.expecting {
            Some(id) if asynchronous && command.message_id <= id => motion.received = Some(command),
            Some(id) if command.message_id == id && motion.received.is_none() => {
                motion.received = Some(command)
            }
            Some(id) if command.message_id < id => self.stats.late += 1,
            _ => {}
        }
    }

    /// A datagram that did not decode.
    pub fn on_malformed(&mut self) {
        self.stats.malformed += 1;
    }

    /// The client went away: a running motion stops.
    pub fn on_disconnect(&mut self) {
        if self.motion.take().is_some() {
            self.mode = RobotMode::Idle;
            self.plant.hold();
            self.motions_ended_total += 1;
        }
    }

    fn reflex(&mut self, flag: usize, out: &mut Vec<Reply>) {
        let Some(motion) = self.motion.take() else {
            return;
        };
        self.errors.set(flag);
        self.reflex_reason.set(flag);
        self.mode = RobotMode::Reflex;
        self.plant.hold();
        self.motions_ended_total += 1;
        self.reflexes.push(ERROR_NAMES[flag].to_string());
        out.push(Reply {
            command: Command::Move,
            command_id: motion.move_id,
            status: MoveStatus::ReflexAborted.to_u8_or(self.version, MoveStatus::Aborted),
            with_urdf: false,
        });
    }

    fn finish(&mut self, out: &mut Vec<Reply>) {
        if let Some(motion) = self.motion.take() {
            self.mode = RobotMode::Idle;
            self.plant.hold();
            self.motions_finished += 1;
            self.motions_ended_total += 1;
            out.push(Reply {
                command: Command::Move,
                command_id: motion.move_id,
                status: MoveStatus::Success.to_u8_or(self.version, MoveStatus::Success),
                with_urdf: false,
            });
        }
    }

    /// One 1 ms cycle: account the command for the last state, run the generator and the
    /// controller, step the plant, check the limits, build the next state. Final Move replies go
    /// into `out`.
    pub fn cycle(&mut self, out: &mut Vec<Reply>) {
        if let Some(mut motion) = self.motion.take() {
            let running = self.run_motion(&mut motion, out);
            if running {
                self.motion = Some(motion);
            }
        }
        if self.motion.is_some() {
            let f_t_ee = self.frames.f_t_ee();
            let contact = self.contact;
            let stepped = self
                .plant
                .step_with(&self.tau_d, DELTA_T, |m, q, dq| match &contact {
                    Some(c) => c.joint_torque(m, &f_t_ee, q, dq).0,
                    None => Vector::<7>::zeros(),
                });
            if !stepped {
                self.reflex(index::INSTABILITY_DETECTED, out);
            }
            self.check_limits(out);
        }
        self.update_estimate(out);
        self.message_id += 1;
        if let Some(motion) = self.motion.as_mut() {
            motion.expecting = Some(self.message_id);
        }
        self.refresh_state();
    }

    /// This cycle of a running motion (taken out of `self.motion`); false when it ended.
    fn run_motion(&mut self, motion: &mut Motion, out: &mut Vec<Reply>) -> bool {
        let asynchronous = motion.is_async();
        let mut command = None;
        if motion.expecting.is_some() {
            let received = motion.received.take();
            if !asynchronous {
                self.stats.record(received.is_some());
                if received.is_none() && self.stats.miss_run >= COMMUNICATION_VIOLATION_MISSES {
                    self.motion = Some(motion.clone());
                    self.reflex(index::COMMUNICATION_CONSTRAINTS_VIOLATION, out);
                    return false;
                }
            }
            command = received;
        }
        let finished = command.is_some_and(|c| match self.version {
            ProtocolVersion::V5 => c.motion.motion_generation_finished,
            ProtocolVersion::V10 => {
                c.control.torque_command_finished || c.motion.motion_generation_finished
            }
        });

        // 1. The generator: this cycle's desired signal (missed commands extrapolated).
        if let Some(generator) = motion.generator.as_mut() {
            let f_t_ee = self.frames.f_t_ee();
            let cx = Context {
                model: &self.plant.model,
                f_t_ee: &f_t_ee,
                joint: &self.limits,
                motion: &self.motion_limits,
            };
            let result = if finished && generator.is_async() {
                generator.async_finish();
                generator.step(None, &cx)
            } else if motion.expecting.is_some() {
                generator.step(command.as_ref().map(|c| &c.motion), &cx)
            } else {
                Ok(())
            };
            if let Err(flag) = result {
                self.motion = Some(motion.clone());
                self.reflex(flag, out);
                return false;
            }
        }

        // 2. The torque: the client's, or the internal controller's.
        if motion.controller == MoveControllerMode::ExternalController {
            if let Some(c) = command {
                let tau = c.control.tau_J_d;
                for j in 0..7 {
                    if !tau[j].is_finite() || tau[j].abs() > self.limits.tau_max[j] {
                        self.motion = Some(motion.clone());
                        self.reflex(index::TAU_J_RANGE_VIOLATION, out);
                        return false;
                    }
                    if ((tau[j] - self.tau_d[j]) / DELTA_T).abs() > self.limits.dtau_max[j] {
                        self.motion = Some(motion.clone());
                        self.reflex(index::CONTROLLER_TORQUE_DISCONTINUITY, out);
                        return false;
                    }
                }
                self.tau_d = tau;
            }
        } else if let Some(generator) = motion.generator.as_ref() {
            let tau = self.internal_torque(motion.controller, generator);
            // The robot's own controller stays within the torque and torque-rate limits.
            for j in 0..7 {
                let rate = self.limits.dtau_max[j] * DELTA_T;
                let t = tau[j].clamp(-self.limits.tau_max[j], self.limits.tau_max[j]);
                self.tau_d[j] = if t.is_finite() {
                    t.clamp(self.tau_d[j] - rate, self.tau_d[j] + rate)
                } else {
                    self.tau_d[j]
                };
            }
        }

        // 3. The end of the motion.
        if finished && !asynchronous {
            self.motion = Some(motion.clone());
            self.finish(out);
            return false;
        }
        if asynchronous && motion.generator.as_ref().is_some_and(|g| g.async_stopped()) {
            self.motion = Some(motion.clone());
            self.finish(out);
            return false;
        }
        true
    }

    /// Torque of the internal impedance controller tracking the generator's desired signal.
    /// The command of this cycle says where the arm shall be when the cycle ends (the state
    /// reports `q` then, next to `q_d`): during the cycle the reference runs from the previous
    /// desired position, `q_d - dq_d dt`, at `dq_d`.
    fn internal_torque(&self, controller: MoveControllerMode, g: &Generator) -> [f64; 7] {
        let (q, dq) = (self.plant.q, self.plant.dq);
        let inertia = self.plant.inertia(&q);
        let bias = self.plant.bias(&q, &dq);
        let mut reference = g.d;
        for j in 0..7 {
            reference.q[j] -= g.d.dq[j] * DELTA_T;
        }
        let reference = &reference;
        let joint =
            || joint_impedance(&inertia, &bias, &q, &dq, reference, &self.gains.joint).into();
        if controller != MoveControllerMode::CartesianImpedance {
            return joint();
        }
        let qa: [f64; 7] = q.into();
        let f_t_k = compose(&self.frames.f_t_ee(), &self.frames.ee_t_k);
        let pose_k = self.ee_pose(&qa, &f_t_k);
        let pose_k_d = self.ee_pose(&reference.q, &f_t_k);
        let Some(jacobian) = self.frame_jacobian(&qa, &pose_k) else {
            return joint();
        };
        let target = CartesianTarget {
            position: translation_of(&pose_k),
            rotation: rotation_of(&pose_k),
            position_d: translation_of(&pose_k_d),
            rotation_d: rotation_of(&pose_k_d),
            jacobian,
        };
        match cartesian_impedance(
            &inertia,
            &bias,
            &q,
            &dq,
            &g.d,
            &target,
            &self.gains.cartesian,
        ) {
            Some(t) => t.into(),
            None => joint(), // singular Jacobian: hold in joint space
        }
    }

    /// The robot's estimate of the external torque and wrench, its contact and collision flags,
    /// and the collision reflexes during a motion.
    fn update_estimate(&mut self, out: &mut Vec<Reply>) {
        let Some(contact) = self.contact else {
            return;
        };
        let f_t_ee = self.frames.f_t_ee();
        let (tau_ext, _) =
            contact.joint_torque(&self.plant.model, &f_t_ee, &self.plant.q, &self.plant.dq);
        let q: [f64; 7] = self.plant.q.into();
        let f_t_k = compose(&f_t_ee, &self.frames.ee_t_k);
        let pose_k = self.ee_pose(&q, &f_t_k);
        let j_k = self.frame_jacobian(&q, &pose_k);
        let accelerating = self
            .motion
            .as_ref()
            .and_then(|m| m.generator.as_ref())
            .is_some_and(|g| g.d.ddq.iter().any(|a| a.abs() > ACCELERATION_PHASE));
        // The robot sees what the arm exerts on the environment: -tau_ext.
        let new = self.estimate.update(
            &(-tau_ext),
            j_k.as_ref(),
            &rotation_of(&pose_k),
            &thresholds(&self.collision),
            accelerating,
            DELTA_T,
        );
        match new {
            NewCollision::Joint => self.reflex(index::JOINT_REFLEX, out),
            NewCollision::Cartesian => self.reflex(index::CARTESIAN_REFLEX, out),
            NewCollision::None => {}
        }
    }

    fn check_limits(&mut self, out: &mut Vec<Reply>) {
        for j in 0..7 {
            let q = self.plant.q[j];
            if q < self.limits.q_min[j] || q > self.limits.q_max[j] {
                return self.reflex(index::JOINT_POSITION_LIMITS_VIOLATION, out);
            }
            if self.plant.dq[j].abs() > self.limits.dq_max[j] {
                return self.reflex(index::JOINT_VELOCITY_VIOLATION, out);
            }
        }
    }

    fn refresh_state(&mut self) {
        let q: [f64; 7] = self.plant.q.into();
        let dq: [f64; 7] = self.plant.dq.into();
        let g: [f64; 7] = self.plant.gravity().into();
        let f_t_ee = self.frames.f_t_ee();
        let pose = self.ee_pose(&q, &f_t_ee);
        let generator = self.motion.as_ref().and_then(|m| m.generator.as_ref());
        // Desired joints: the generator's, else where the arm is (idle, torque-only control).
        let (q_d, dq_d, ddq_d) = match generator {
            Some(g) => (g.d.q, g.d.dq, g.d.ddq),
            None => (q, dq, [0.0; 7]),
        };
        let pose_d = match generator {
            Some(_) => self.ee_pose(&q_d, &f_t_ee),
            None => pose,
        };
        let twist_d: [f64; 6] = match (generator, self.frame_jacobian(&q_d, &pose_d)) {
            (Some(_), Some(j)) => (j * Vector::<7>::from(dq_d)).into(),
            _ => [0.0; 6],
        };
        let cartesian_generator = generator.filter(|g| {
            matches!(
                g.kind,
                GeneratorKind::CartesianPose | GeneratorKind::CartesianVelocity
            )
        });
        let (pose_c, twist_c, accel_c, elbow_c) = match cartesian_generator {
            Some(g) => (g.c_pose.pose, g.c_pose.twist, g.c_pose.accel, g.c_elbow),
            None => {
                let mut accel = [0.0; 6];
                if generator.is_some() {
                    for i in 0..6 {
                        accel[i] = (twist_d[i] - self.twist_c_last[i]) / DELTA_T;
                    }
                }
                let elbow = super::generator::ElbowSignals {
                    elbow: [q_d[2], elbow_sign(q_d[3])],
                    delbow: [dq_d[2], 0.0],
                    ddelbow: [ddq_d[2], 0.0],
                };
                (pose_d, twist_d, accel, elbow)
            }
        };
        self.twist_c_last = twist_c;
        let b = self.plant.drives.reflected_inertia;
        let ddq = self.plant.ddq;
        let s = &mut self.state;
        s.message_id = self.message_id;
        s.q = q;
        s.q_d = q_d;
        s.dq = dq;
        s.dq_d = dq_d;
        s.ddq_d = ddq_d;
        s.theta = q;
        s.dtheta = dq;
        s.tau_J_d = self.tau_d;
        for j in 0..7 {
            // The sensor sits between motor and link: the motor's torque minus what accelerates
            // the motor's own reflected inertia.
            let tau_j = self.tau_d[j] + g[j] - b[j] * ddq[j];
            s.dtau_J[j] = (tau_j - self.tau_j_last[j]) / DELTA_T;
            s.tau_J[j] = tau_j;
        }
        self.tau_j_last = s.tau_J;
        s.elbow = [q[2], elbow_sign(q[3])];
        s.elbow_d = [q_d[2], elbow_sign(q_d[3])];
        s.elbow_c = elbow_c.elbow;
        s.delbow_c = elbow_c.delbow;
        s.ddelbow_c = elbow_c.ddelbow;
        s.O_T_EE = pose;
        s.O_T_EE_d = pose_d;
        s.O_T_EE_c = pose_c;
        s.O_dP_EE_d = twist_d;
        s.O_dP_EE_c = twist_c;
        s.O_ddP_EE_c = accel_c;
        s.m_ee = self.end_effector.body.mass;
        s.F_x_Cee = self.end_effector.body.com;
        s.I_ee = self.end_effector.body.inertia;
        s.m_load = self.load.mass;
        s.F_x_Cload = self.load.com;
        s.I_load = self.load.inertia;
        s.F_T_NE = self.frames.f_t_ne;
        s.NE_T_EE = self.frames.ne_t_ee;
        s.F_T_EE = f_t_ee;
        s.EE_T_K = self.frames.ee_t_k;
        s.robot_mode = self.mode;
        match &self.motion {
            Some(m) => {
                s.motion_generator_mode = m.state_generator;
                s.controller_mode = match m.controller {
                    MoveControllerMode::JointImpedance => ControllerModeState::JointImpedance,
                    MoveControllerMode::CartesianImpedance => {
                        ControllerModeState::CartesianImpedance
                    }
                    MoveControllerMode::ExternalController => {
                        ControllerModeState::ExternalController
                    }
                };
                s.control_command_success_rate = if m.is_async() {
                    0.0
                } else {
                    self.stats.window_rate()
                };
            }
            None => {
                s.motion_generator_mode = MotionGeneratorState::Idle;
                s.controller_mode = ControllerModeState::JointImpedance;
                s.control_command_success_rate = 0.0;
            }
        }
        let e = &self.estimate;
        s.tau_ext_hat_filtered = e.tau;
        s.O_F_ext_hat_K = e.o_f_k;
        s.K_F_ext_hat_K = e.k_f_k;
        s.joint_contact = e.joint_contact;
        s.cartesian_contact = e.cartesian_contact;
        s.joint_collision = e.joint_collision;
        s.cartesian_collision = e.cartesian_collision;
        s.errors = self.errors;
        s.reflex_reason = self.reflex_reason;
    }
}
