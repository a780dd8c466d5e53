//! Panda joint limits and libfranka's filter / rate-limiter defaults per protocol version
//! (docs/hardware.md A.4 and A.7).

use super::wire::ProtocolVersion;

/// Control period (s): `kDeltaT`.
pub const DELTA_T: f64 = 1e-3;
/// libfranka's `kLimitEps`: every rate limit is reduced by this.
pub const LIMIT_EPS: f64 = 1e-3;
/// `kDefaultCutoffFrequency` (Hz).
pub const DEFAULT_CUTOFF_HZ: f64 = 100.0;
/// `kMaxCutoffFrequency` (Hz): at or above this the low-pass filter is off.
pub const MAX_CUTOFF_HZ: f64 = 1000.0;

/// Joint position and velocity limits, torque and torque-rate limits of the arm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// rad
    pub q_min: [f64; 7],
    /// rad
    pub q_max: [f64; 7],
    /// rad/s
    pub dq_max: [f64; 7],
    /// N m
    pub tau_max: [f64; 7],
    /// N m/s
    pub dtau_max: [f64; 7],
}

/// Panda limits (FCI docs `control-parameters-joint-panda.csv`, docs/hardware.md A.7).
pub const PANDA_LIMITS: JointLimits = JointLimits {
    q_min: [
        -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
    ],
    q_max: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
    dq_max: [2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100],
    tau_max: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
    dtau_max: [1000.0; 7],
};

/// How libfranka's `control()` treats torques before they go out, for one version.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlDefaults {
    /// Torque-rate limiting against the state's `tau_J_d` (on in 0.9.x, off from 0.10).
    pub limit_rate: bool,
    /// First-order low-pass cutoff (Hz); >= [`MAX_CUTOFF_HZ`] disables it.
    pub cutoff_hz: f64,
}

impl ControlDefaults {
    /// libfranka's defaults for the client library that speaks `version`:
    /// 0.9.x (v5) `limit_rate = true`, 0.21 (v10) `limit_rate = false`; cutoff 100 Hz in both.
    pub const fn for_version(version: ProtocolVersion) -> Self {
        match version {
            ProtocolVersion::V5 => ControlDefaults {
                limit_rate: true,
                cutoff_hz: DEFAULT_CUTOFF_HZ,
            },
            ProtocolVersion::V10 => ControlDefaults {
                limit_rate: false,
                cutoff_hz: DEFAULT_CUTOFF_HZ,
            },
        }
    }
}

/// The torque-rate limit the rate limiter uses: `dtau_max - kLimitEps` (999.999 N m/s).
pub fn rate_limiter_dtau(limits: &JointLimits) -> [f64; 7] {
    let mut out = limits.dtau_max;
    for v in out.iter_mut() {
        *v -= LIMIT_EPS;
    }
    out
}

/// Limits of the commanded motion that the robot checks on every motion-generator command
/// (docs/fci.md; Franka's "Limits for Panda", docs/hardware.md A.7): joint acceleration and jerk
/// (position and velocity are in [`JointLimits`]), and the Cartesian limits of translation,
/// rotation and elbow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionLimits {
    /// rad/s^2
    pub ddq_max: [f64; 7],
    /// rad/s^3
    pub dddq_max: [f64; 7],
    /// m/s, m/s^2, m/s^3 (norm of the translational part)
    pub translation: [f64; 3],
    /// rad/s, rad/s^2, rad/s^3 (norm of the rotational part)
    pub rotation: [f64; 3],
    /// rad/s, rad/s^2, rad/s^3 (elbow angle, joint 3)
    pub elbow: [f64; 3],
}

/// The Panda's motion limits (FCI docs `control_parameters.rst`, "Limits for Panda", and
/// `control-parameters-joint-panda.csv`).
pub const PANDA_MOTION_LIMITS: MotionLimits = MotionLimits {
    ddq_max: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
    dddq_max: [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0],
    translation: [1.7, 13.0, 6500.0],
    rotation: [2.5, 25.0, 12500.0],
    elbow: [2.175, 10.0, 5000.0],
};
