//! One feedback-linearised Elisa-3 as a [`RobotBackend<2, 2>`]: the 2-D point mass of paper
//! Section 7 (M = I_2). q = position of the point P a distance d ahead of the axle (m),
//! q_dot = its velocity (m/s), tau = commanded point acceleration (m/s^2). The caller paces the
//! loop ([`ClockSource::External`], 100 Hz in Section 7).
//!
//! State estimate: the newest pose (odometry every 5th acknowledged exchange, i.e. 50 Hz with up
//! to four robots, or the external feed) is propagated to now with the wheel speeds last sent;
//! q_dot = A(theta) (v, omega) of those speeds (quantised to 5 mm/s, what the robot drives).
//! Odometry poses are expressed in the world through `odometry_origin`.

use coop_agents::Vector;

use super::command_packet::RobotAddress;
use super::linearisation::{
    integrate_unicycle, point_jacobian, point_position, unicycle_from_wheels, LinearisationParams,
    PointMassLinearisation, Pose2,
};
use super::speed::WheelSpeed;
use super::station::{PoseSource, RobotLink, Station, StationError, Trip};
use crate::backend::{
    BackendError, ClockSource, JointCommand, JointState, Lifecycle, RobotBackend,
};

const NAME: &str = "elisa3";

/// Configuration of one robot's backend.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Elisa3Config {
    pub address: RobotAddress,
    pub linearisation: LinearisationParams,
    /// Nominal control period (s), used for the first step after activation (100 Hz: 0.01).
    pub control_period_s: f64,
    /// World pose of the odometry origin (where the robot was switched on or calibrated).
    pub odometry_origin: Pose2,
    /// How long `configure` waits for the first pose (s).
    pub configure_timeout_s: f64,
}

impl Elisa3Config {
    pub fn new(address: RobotAddress) -> Self {
        Elisa3Config {
            address,
            linearisation: LinearisationParams::default(),
            control_period_s: 0.01,
            odometry_origin: Pose2::default(),
            configure_timeout_s: 1.0,
        }
    }
}

/// The backend. Several share one base station through clones of the same [`Station`].
pub struct Elisa3Backend {
    link: RobotLink,
    config: Elisa3Config,
    pose_source: PoseSource,
    linearisation: PointMassLinearisation,
    lifecycle: Lifecycle,
    last_write_s: Option<f64>,
    theta_estimate: f64,
}

fn compose(origin: &Pose2, local: &Pose2) -> Pose2 {
    let (s, c) = origin.theta_rad.sin_cos();
    Pose2 {
        x_m: origin.x_m + c * local.x_m - s * local.y_m,
        y_m: origin.y_m + s * local.x_m + c * local.y_m,
        theta_rad: origin.theta_rad + local.theta_rad,
    }
}

fn trip_error(trip: Trip, limit_ms: f64) -> BackendError {
    match trip {
        Trip::ControllerSilent { robot, silent_ms } => BackendError::Fault {
            backend: NAME,
            reason: format!(
                "watchdog: controller of robot {robot} silent for {silent_ms:.1} ms (limit {limit_ms:.1} ms); all robots stopped"
            ),
        },
        Trip::RadioSilent { silent_ms, .. } => BackendError::LinkSilent { backend: NAME, silent_ms, limit_ms },
        Trip::Interrupted => BackendError::Fault {
            backend: NAME,
            reason: "interrupted (SIGINT/SIGTERM): all robots commanded to zero speed".into(),
        },
        Trip::StationDown => BackendError::Fault { backend: NAME, reason: "base-station radio thread has ended".into() },
    }
}

impl Elisa3Backend {
    /// A backend for `config.address` on `station` (one backend per robot).
    pub fn new(station: &Station, config: Elisa3Config) -> Result<Self, StationError> {
        let link = station.link(config.address)?;
        let pose_source = link.pose_source();
        Ok(Elisa3Backend {
            link,
            config,
            pose_source,
            linearisation: PointMassLinearisation::new(config.linearisation),
            lifecycle: Lifecycle::Unconfigured,
            last_write_s: None,
            theta_estimate: 0.0,
        })
    }

    pub fn address(&self) -> RobotAddress {
        self.config.address
    }

    pub fn station(&self) -> &Station {
        self.link.station()
    }

    /// Set the robot's LEDs (RGB 0..100 %, small green LEDs bit mask); turned off at exit.
    pub fn set_leds(&self, red: u8, green: u8, blue: u8, small_leds: u8) {
        self.link.set_leds(red, green, blue, small_leds);
    }

    /// The wheel set-point last sent.
    pub fn wheels(&self) -> (WheelSpeed, WheelSpeed) {
        self.link.wheels()
    }

    /// Estimated pose of the axle midpoint in the world, now.
    pub fn pose_estimate(&self) -> Option<(Pose2, f64)> {
        let sample = self.link.pose()?;
        let pose = match self.pose_source {
            PoseSource::Odometry => compose(&self.config.odometry_origin, &sample.pose),
            PoseSource::External => sample.pose,
        };
        let now = self.link.now_s();
        let (l, r) = self.link.wheels();
        let (v, w) = if self.lifecycle == Lifecycle::Active {
            unicycle_from_wheels(
                l.m_per_s(),
                r.m_per_s(),
                self.config.linearisation.wheel_base_m,
            )
        } else {
            (0.0, 0.0)
        };
        let dt = (now - sample.t_s).clamp(0.0, 0.1);
        Some((integrate_unicycle(&pose, v, w, dt), now))
    }

    fn state(&mut self) -> Result<JointState<2>, BackendError> {
        let (pose, t_s) = self.pose_estimate().ok_or(BackendError::LinkSilent {
            backend: NAME,
            silent_ms: self.link.now_s() * 1e3,
            limit_ms: self.config.configure_timeout_s * 1e3,
        })?;
        self.theta_estimate = pose.theta_rad;
        let p = &self.config.linearisation;
        let (l, r) = if self.lifecycle == Lifecycle::Active {
            self.link.wheels()
        } else {
            (WheelSpeed::ZERO, WheelSpeed::ZERO)
        };
        let (v, w) = unicycle_from_wheels(l.m_per_s(), r.m_per_s(), p.wheel_base_m);
        Ok(JointState {
            t_s,
            q: point_position(&pose, p.point_offset_m),
            q_dot: point_jacobian(pose.theta_rad, p.point_offset_m) * Vector::<2>::new(v, w),
        })
    }

    fn check_trip(&mut self) -> Result<(), BackendError> {
        if let Some(trip) = self.link.trip() {
            self.lifecycle = Lifecycle::Error;
            let limit_ms = self.link.station().watchdog_timeout_ms();
            return Err(trip_error(trip, limit_ms));
        }
        Ok(())
    }

    fn wrong_state(&self, action: &'static str) -> BackendError {
        BackendError::WrongState {
            backend: NAME,
            action,
            state: self.lifecycle,
        }
    }
}

impl RobotBackend<2, 2> for Elisa3Backend {
    fn name(&self) -> &'static str {
        NAME
    }

    fn lifecycle(&self) -> Lifecycle {
        self.lifecycle
    }

    fn clock(&self) -> ClockSource {
        ClockSource::External
    }

    /// Waits (bounded by `configure_timeout_s`) for the first pose of this robot.
    fn configure(&mut self) -> Result<(), BackendError> {
        if self.lifecycle != Lifecycle::Unconfigured {
            return Err(self.wrong_state("configure"));
        }
        let start = self.link.now_s();
        while self.link.pose().is_none() {
            if !self.link.station().running() {
                return Err(trip_error(Trip::StationDown, 0.0));
            }
            let waited = self.link.now_s() - start;
            if waited > self.config.configure_timeout_s {
                return Err(BackendError::LinkSilent {
                    backend: NAME,
                    silent_ms: waited * 1e3,
                    limit_ms: self.config.configure_timeout_s * 1e3,
                });
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        self.lifecycle = Lifecycle::Configured;
        Ok(())
    }

    fn activate(&mut self) -> Result<JointState<2>, BackendError> {
        if !matches!(self.lifecycle, Lifecycle::Configured | Lifecycle::Stopped) {
            return Err(self.wrong_state("activate"));
        }
        if let Some(trip) = self.link.arm() {
            self.link.disarm();
            return Err(trip_error(trip, self.link.station().watchdog_timeout_ms()));
        }
        self.linearisation.reset();
        self.last_write_s = None;
        self.lifecycle = Lifecycle::Active;
        self.state()
    }

    fn read(&mut self) -> Result<JointState<2>, BackendError> {
        match self.lifecycle {
            Lifecycle::Unconfigured => return Err(self.wrong_state("read")),
            Lifecycle::Active => self.check_trip()?,
            _ => {}
        }
        self.state()
    }

    /// tau (m/s^2) -> integrated point velocity -> wheel speeds; |tau| limited to
    /// `max_point_acceleration`, wheels to `max_wheel_units` with curvature kept.
    fn write(&mut self, command: &JointCommand<2>) -> Result<(), BackendError> {
        if self.lifecycle != Lifecycle::Active {
            return Err(self.wrong_state("write"));
        }
        self.check_trip()?;
        let Some(tau) = self.linearisation.limit_acceleration(&command.tau) else {
            self.link.disarm();
            self.lifecycle = Lifecycle::Error;
            return Err(BackendError::CommandRejected {
                backend: NAME,
                reason: format!(
                    "tau = ({}, {}) m/s^2 is not finite; robot stopped",
                    command.tau[0], command.tau[1]
                ),
            });
        };
        let now = self.link.now_s();
        let dt = match self.last_write_s {
            Some(t) => (now - t).clamp(0.0, 0.05),
            None => self.config.control_period_s,
        };
        self.last_write_s = Some(now);
        let wheels = self.linearisation.step(self.theta_estimate, &tau, dt);
        self.link.set_wheels(wheels.left, wheels.right);
        Ok(())
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        self.link.disarm();
        self.linearisation.reset();
        self.lifecycle = Lifecycle::Stopped;
        Ok(())
    }
}

impl Drop for Elisa3Backend {
    fn drop(&mut self) {
        self.link.disarm();
    }
}
