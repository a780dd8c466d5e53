//! [`RobotBackend<7, 7>`] for a Panda (or FR3) over FCI.
//!
//! Lifecycle mapped to the robot:
//! * `configure`: TCP Connect with version check, first UDP state (robot Idle, brakes open,
//!   held by its internal controller) -> Configured.
//! * `activate`: Move with the external controller (torque control) -> Active.
//! * `read`: blocks for the next 1 kHz state ([`ClockSource::Backend`]).
//! * `write`: limits and checks, then one command for the newest state.
//! * `stop`: finish the motion the libfranka way (the robot returns to Idle and holds) -> Stopped.
//! * a reflex or a broken link -> Error; [`PandaFci::recover`] sends AutomaticErrorRecovery.
//!
//! **Gravity.** `JointCommand::tau` is sent as `tau_J_d`, which libfranka defines **without
//! gravity**: the robot adds `g(q)` (and friction compensation) itself. An agent whose model is
//! `M q_ddot + C q_dot + dV/dq = tau` with `V` including gravity must command
//! `tau - g(q)`; equivalently, run the control law on the model with the gravitational part of
//! `V` removed (only the shaping potentials remain).

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use coop_agents::Vector;

use super::client::{ConnectOptions, Robot};
use super::error::FrankaError;
use super::wire::{ProtocolVersion, RobotState};
use crate::backend::{
    BackendError, ClockSource, JointCommand, JointState, Lifecycle, RobotBackend,
};

const NAME: &str = "panda-fci";

/// A Panda over FCI as a coop backend.
pub struct PandaFci {
    addr: SocketAddr,
    version: ProtocolVersion,
    options: ConnectOptions,
    robot: Option<Robot>,
    lifecycle: Lifecycle,
    /// When the last state was handed to the controller, and its period.
    read_at: Option<(Instant, Duration)>,
    /// Why the backend is in Error.
    pub last_error: Option<String>,
}

fn joint_state(s: &RobotState) -> JointState<7> {
    JointState {
        t_s: s.message_id as f64 * 1e-3,
        q: Vector::<7>::from(s.q),
        q_dot: Vector::<7>::from(s.dq),
    }
}

impl PandaFci {
    /// A backend for the robot at `addr` (e.g. `172.16.0.2:1337`); nothing is opened yet.
    pub fn new(addr: SocketAddr, version: ProtocolVersion, options: ConnectOptions) -> Self {
        PandaFci {
            addr,
            version,
            options,
            robot: None,
            lifecycle: Lifecycle::Unconfigured,
            read_at: None,
            last_error: None,
        }
    }

    /// The client, once configured.
    pub fn robot(&mut self) -> Option<&mut Robot> {
        self.robot.as_mut()
    }

    fn fail(&mut self, e: FrankaError) -> BackendError {
        self.lifecycle = Lifecycle::Error;
        self.last_error = Some(e.to_string());
        match e {
            FrankaError::UdpTimeout { waited_ms } => BackendError::LinkSilent {
                backend: NAME,
                silent_ms: waited_ms as f64,
                limit_ms: 1000.0,
            },
            FrankaError::Network { source, .. } => BackendError::Io {
                backend: NAME,
                source,
            },
            FrankaError::Guard(g) => BackendError::CommandRejected {
                backend: NAME,
                reason: g.to_string(),
            },
            other => BackendError::Fault {
                backend: NAME,
                reason: other.to_string(),
            },
        }
    }

    fn robot_or(&mut self, action: &'static str) -> Result<&mut Robot, BackendError> {
        let state = self.lifecycle;
        self.robot.as_mut().ok_or(BackendError::WrongState {
            backend: NAME,
            action,
            state,
        })
    }

    /// AutomaticErrorRecovery after a reflex: Error -> Stopped.
    pub fn recover(&mut self) -> Result<(), BackendError> {
        let robot = self.robot_or("recover")?;
        match robot.automatic_error_recovery() {
            Ok(()) => {
                self.lifecycle = Lifecycle::Stopped;
                self.last_error = None;
                Ok(())
            }
            Err(e) => Err(self.fail(e)),
        }
    }
}

impl RobotBackend<7, 7> for PandaFci {
    fn name(&self) -> &'static str {
        NAME
    }

    fn lifecycle(&self) -> Lifecycle {
        self.lifecycle
    }

    fn clock(&self) -> ClockSource {
        ClockSource::Backend { period_s: 0.001 }
    }

    fn configure(&mut self) -> Result<(), BackendError> {
        if self.lifecycle != Lifecycle::Unconfigured {
            return Err(BackendError::WrongState {
                backend: NAME,
                action: "configure",
                state: self.lifecycle,
            });
        }
        match Robot::connect_with(self.addr, self.version, self.options) {
            Ok(robot) => {
                self.robot = Some(robot);
                self.lifecycle = Lifecycle::Configured;
                Ok(())
            }
            Err(e) => {
                let err = self.fail(e);
                self.lifecycle = Lifecycle::Unconfigured;
                Err(err)
            }
        }
    }

    fn activate(&mut self) -> Result<JointState<7>, BackendError> {
        if !matches!(self.lifecycle, Lifecycle::Configured | Lifecycle::Stopped) {
            return Err(BackendError::WrongState {
                backend: NAME,
                action: "activate",
                state: self.lifecycle,
            });
        }
        let robot = self.robot_or("activate")?;
        match robot.start_torque_control() {
            Ok(s) => {
                self.lifecycle = Lifecycle::Active;
                self.read_at = None;
                Ok(joint_state(&s))
            }
            Err(e) => Err(self.fail(e)),
        }
    }

    fn read(&mut self) -> Result<JointState<7>, BackendError> {
        let active = self.lifecycle == Lifecycle::Active;
        let robot = self.robot_or("read")?;
        let result = if active {
            robot.read_control()
        } else {
            robot.read_once().map(|s| (s, Duration::ZERO))
        };
        match result {
            Ok((s, period)) => {
                if active {
                    self.read_at = Some((Instant::now(), period));
                }
                Ok(joint_state(&s))
            }
            Err(e) => Err(self.fail(e)),
        }
    }

    fn write(&mut self, command: &JointCommand<7>) -> Result<(), BackendError> {
        if self.lifecycle != Lifecycle::Active {
            return Err(BackendError::WrongState {
                backend: NAME,
                action: "write",
                state: self.lifecycle,
            });
        }
        let tau: [f64; 7] = command.tau.into();
        let read_at = self.read_at;
        let robot = self.robot_or("write")?;
        let mut result = robot.write_control(&tau, false);
        if result.is_ok() {
            if let Some((at, period)) = read_at {
                if !period.is_zero() {
                    result = robot.watchdog_record(at.elapsed(), period);
                }
            }
        }
        if let Err(e) = result {
            let _ = robot.cancel_motion();
            return Err(self.fail(e));
        }
        Ok(())
    }

    /// What the robot was sent last, after the client's filter and limits (gravity excluded,
    /// as sent: the robot adds it), so that a run reports the torques the arm got, as the
    /// simulated backend does.
    fn applied(&self) -> Option<JointCommand<7>> {
        let tau = self.robot.as_ref()?.last_sent_torques()?;
        Some(JointCommand {
            tau: Vector::<7>::from(tau),
        })
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        match self.lifecycle {
            Lifecycle::Active => {
                let robot = self.robot_or("stop")?;
                match robot.finish_motion() {
                    Ok(_) => {
                        self.lifecycle = Lifecycle::Stopped;
                        Ok(())
                    }
                    Err(e) => {
                        let _ = robot.cancel_motion();
                        Err(self.fail(e))
                    }
                }
            }
            // The robot stays in Reflex until recovered: stopping changes nothing.
            Lifecycle::Error => Ok(()),
            _ => {
                self.lifecycle = Lifecycle::Stopped;
                Ok(())
            }
        }
    }
}
