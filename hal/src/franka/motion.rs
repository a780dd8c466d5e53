//! Motion-generator commands of the client: which generator and controller a Move starts, the
//! per-cycle target, and libfranka's client-side checks on it (finite values, proper transform,
//! elbow sign +-1; `src/control_types.cpp`, `include/franka/control_tools.h`).

use super::wire::tcp::{MoveControllerMode, MoveMotionGeneratorMode};
use super::wire::{ControllerModeState, MotionCommand, MotionGeneratorState};

/// The signal a motion generator commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GeneratorMode {
    JointPosition,
    JointVelocity,
    CartesianPose,
    CartesianVelocity,
}

/// Who computes the joint torques during a motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerChoice {
    /// The robot's joint impedance controller (stiffness from `set_joint_impedance`).
    JointImpedance,
    /// The robot's Cartesian impedance controller (`set_cartesian_impedance`).
    CartesianImpedance,
    /// The client sends torques with every command.
    External,
}

impl GeneratorMode {
    /// The Move request's generator number.
    pub fn request(self) -> MoveMotionGeneratorMode {
        match self {
            GeneratorMode::JointPosition => MoveMotionGeneratorMode::JointPosition,
            GeneratorMode::JointVelocity => MoveMotionGeneratorMode::JointVelocity,
            GeneratorMode::CartesianPose => MoveMotionGeneratorMode::CartesianPosition,
            GeneratorMode::CartesianVelocity => MoveMotionGeneratorMode::CartesianVelocity,
        }
    }

    /// What the state shows while it runs.
    pub fn state(self) -> MotionGeneratorState {
        match self {
            GeneratorMode::JointPosition => MotionGeneratorState::JointPosition,
            GeneratorMode::JointVelocity => MotionGeneratorState::JointVelocity,
            GeneratorMode::CartesianPose => MotionGeneratorState::CartesianPosition,
            GeneratorMode::CartesianVelocity => MotionGeneratorState::CartesianVelocity,
        }
    }
}

impl ControllerChoice {
    /// The Move request's controller number.
    pub fn request(self) -> MoveControllerMode {
        match self {
            ControllerChoice::JointImpedance => MoveControllerMode::JointImpedance,
            ControllerChoice::CartesianImpedance => MoveControllerMode::CartesianImpedance,
            ControllerChoice::External => MoveControllerMode::ExternalController,
        }
    }

    /// What the state shows while it runs.
    pub fn state(self) -> ControllerModeState {
        match self {
            ControllerChoice::JointImpedance => ControllerModeState::JointImpedance,
            ControllerChoice::CartesianImpedance => ControllerModeState::CartesianImpedance,
            ControllerChoice::External => ControllerModeState::ExternalController,
        }
    }
}

/// One cycle's motion-generator command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotionTarget {
    /// rad
    JointPositions([f64; 7]),
    /// rad/s
    JointVelocities([f64; 7]),
    /// End-effector pose in the base frame, column-major; optional elbow `(q3 rad, sign +-1)`.
    CartesianPose {
        o_t_ee: [f64; 16],
        elbow: Option<[f64; 2]>,
    },
    /// End-effector twist `(v m/s; w rad/s)` in the base frame; optional elbow.
    CartesianVelocities {
        o_dp_ee: [f64; 6],
        elbow: Option<[f64; 2]>,
    },
}

/// Why a motion target was refused before it reached the wire.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum MotionTargetError {
    #[error("a {got:?} target does not fit the running {running:?} generator")]
    WrongKind {
        got: GeneratorMode,
        running: GeneratorMode,
    },
    #[error("motion target value {index} = {value} is not finite")]
    NonFinite { index: usize, value: f64 },
    #[error("commanded O_T_EE is not a homogeneous transform (column-major, orthonormal rotation within 1e-5)")]
    NotATransform,
    #[error("elbow sign {0} must be +1 or -1")]
    ElbowSign(f64),
}

/// libfranka's `kOrthonormalThreshold` for commanded poses.
const ORTHONORMAL_THRESHOLD: f64 = 1e-5;

fn check_finite(v: &[f64]) -> Result<(), MotionTargetError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(MotionTargetError::NonFinite {
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

/// Unit-norm rows and columns and a `0 0 0 1` bottom row (libfranka's `isHomogeneousTransformation`).
pub fn is_homogeneous_transform(t: &[f64; 16]) -> bool {
    if t[3] != 0.0 || t[7] != 0.0 || t[11] != 0.0 || t[15] != 1.0 {
        return false;
    }
    let column = |j: usize| (t[4 * j].powi(2) + t[4 * j + 1].powi(2) + t[4 * j + 2].powi(2)).sqrt();
    let row = |i: usize| (t[i].powi(2) + t[4 + i].powi(2) + t[8 + i].powi(2)).sqrt();
    (0..3).all(|k| {
        (column(k) - 1.0).abs() <= ORTHONORMAL_THRESHOLD
            && (row(k) - 1.0).abs() <= ORTHONORMAL_THRESHOLD
    })
}

fn check_elbow(elbow: &Option<[f64; 2]>) -> Result<(), MotionTargetError> {
    if let Some(e) = elbow {
        check_finite(e)?;
        if e[1] != 1.0 && e[1] != -1.0 {
            return Err(MotionTargetError::ElbowSign(e[1]));
        }
    }
    Ok(())
}

impl MotionTarget {
    /// The generator this target belongs to.
    pub fn mode(&self) -> GeneratorMode {
        match self {
            MotionTarget::JointPositions(_) => GeneratorMode::JointPosition,
            MotionTarget::JointVelocities(_) => GeneratorMode::JointVelocity,
            MotionTarget::CartesianPose { .. } => GeneratorMode::CartesianPose,
            MotionTarget::CartesianVelocities { .. } => GeneratorMode::CartesianVelocity,
        }
    }

    /// Check the target as libfranka does and write it into the command's motion part.
    pub fn encode(&self, running: GeneratorMode) -> Result<MotionCommand, MotionTargetError> {
        if self.mode() != running {
            return Err(MotionTargetError::WrongKind {
                got: self.mode(),
                running,
            });
        }
        let mut m = MotionCommand::default();
        match self {
            MotionTarget::JointPositions(q) => {
                check_finite(q)?;
                m.q_c = *q;
            }
            MotionTarget::JointVelocities(dq) => {
                check_finite(dq)?;
                m.dq_c = *dq;
            }
            MotionTarget::CartesianPose { o_t_ee, elbow } => {
                check_finite(o_t_ee)?;
                if !is_homogeneous_transform(o_t_ee) {
                    return Err(MotionTargetError::NotATransform);
                }
                check_elbow(elbow)?;
                m.O_T_EE_c = *o_t_ee;
                if let Some(e) = elbow {
                    m.valid_elbow = true;
                    m.elbow_c = *e;
                }
            }
            MotionTarget::CartesianVelocities { o_dp_ee, elbow } => {
                check_finite(o_dp_ee)?;
                check_elbow(elbow)?;
                m.O_dP_EE_c = *o_dp_ee;
                if let Some(e) = elbow {
                    m.valid_elbow = true;
                    m.elbow_c = *e;
                }
            }
        }
        Ok(m)
    }
}

/// What a motion callback returns each cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionStep {
    pub target: MotionTarget,
    /// Torques (N m, gravity excluded) for the external controller; `None` with an internal one.
    pub tau: Option<[f64; 7]>,
    /// End the motion after this command.
    pub finished: bool,
}
