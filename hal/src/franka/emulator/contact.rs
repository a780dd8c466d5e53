//! An optional environment for the emulated arm, so that force control and the collision
//! reflexes can be exercised: a horizontal plane the end effector presses on, or a spring pulling
//! it to a point. The force acts at the end-effector point (`O_T_EE`'s origin); its joint torque
//! `tau_ext = J_EE^T F` enters the plant ([`super::plant::Plant::step_with`]).
//!
//! What the robot reports (FCI docs `robot_state.h`; docs/hardware.md A.2): `tau_ext_hat_filtered`
//! is the difference between the measured torques and what the model expects, low-pass filtered,
//! i.e. `-tau_ext`: the torque the arm exerts on the environment; `O_F_ext_hat_K` the matching
//! wrench at the stiffness frame K in base axes (the force the robot exerts, so pressing down on a
//! table reads negative z; libfranka issue #26), `K_F_ext_hat_K` the same in K axes; both are
//! zero near singular configurations. Contact flags are set while an estimate exceeds the lower
//! threshold of SetCollisionBehavior; collision flags latch above the upper threshold and, during
//! a motion, trigger `joint_reflex` / `cartesian_reflex`; AutomaticErrorRecovery clears them.
//!
//! Emulator choices (Franka publishes neither): the estimate's first-order filter
//! ([`ESTIMATE_CUTOFF_HZ`]); the acceleration-phase thresholds apply while a generator commands
//! more than [`ACCELERATION_PHASE`]; without SetCollisionBehavior the thresholds are those of
//! libfranka's examples (`setDefaultBehavior`: 20 / 20 acceleration, 10 / 10 nominal, in N m and
//! N); the wrench estimate is zero where the smallest singular value of `J_K` is below
//! [`SINGULAR_VALUE_FLOOR`].

use coop_agents::{Matrix, Vector};
use nalgebra::{SMatrix, SVector, Vector3};

use super::kinematics::{shift_jacobian, translation_of, FlangePose};
use crate::franka::wire::tcp::CollisionBehavior;

/// Cutoff of the external-torque estimate's low-pass filter (Hz).
pub const ESTIMATE_CUTOFF_HZ: f64 = 30.0;
/// Commanded joint acceleration (rad/s^2) above which the acceleration-phase thresholds apply.
pub const ACCELERATION_PHASE: f64 = 0.1;
/// Smallest singular value of the stiffness-frame Jacobian for a wrench estimate.
pub const SINGULAR_VALUE_FLOOR: f64 = 1e-3;

/// The environment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactModel {
    /// A horizontal plane at height `z` (m, base frame) below the end effector: when the EE
    /// point goes below it, the plane pushes up with `stiffness` (N/m) times the penetration plus
    /// `damping` (N s/m) times the downward speed, never pulling.
    Plane {
        z: f64,
        stiffness: f64,
        damping: f64,
    },
    /// A spring from the EE point to `point` (m, base frame): `F = -stiffness (p - point) -
    /// damping v`.
    Spring {
        point: [f64; 3],
        stiffness: f64,
        damping: f64,
    },
}

/// Why a `--contact` text did not parse.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ContactParseError {
    #[error(
        "contact {0:?}: expected \"plane:z=Z[,k=K][,d=D]\" or \"spring:x=X,y=Y,z=Z[,k=K][,d=D]\""
    )]
    Form(String),
    #[error("contact {text:?}: {key} = {value:?} is not a finite number")]
    Number {
        text: String,
        key: String,
        value: String,
    },
    #[error("contact {text:?}: unknown key {key:?}")]
    Key { text: String, key: String },
    #[error("contact {text:?}: {what} must be {rule}, got {value}")]
    Range {
        text: String,
        what: &'static str,
        rule: &'static str,
        value: f64,
    },
}

/// Default plane / spring stiffness (N/m) and damping (N s/m).
pub const DEFAULT_STIFFNESS: f64 = 5000.0;
pub const DEFAULT_DAMPING: f64 = 100.0;

impl ContactModel {
    /// Parse `plane:z=0.3,k=5000,d=100` or `spring:x=0.4,y=0,z=0.5,k=200,d=20`.
    pub fn parse(text: &str) -> Result<Self, ContactParseError> {
        let form = || ContactParseError::Form(text.to_string());
        let (kind, rest) = text.split_once(':').ok_or_else(form)?;
        let mut values: [Option<f64>; 5] = [None; 5]; // x y z k d
        for part in rest.split(',').filter(|p| !p.trim().is_empty()) {
            let (key, value) = part.split_once('=').ok_or_else(form)?;
            let slot = match key.trim() {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                "k" => 3,
                "d" => 4,
                other => {
                    return Err(ContactParseError::Key {
                        text: text.to_string(),
                        key: other.to_string(),
                    })
                }
            };
            let v: f64 = value
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| ContactParseError::Number {
                    text: text.to_string(),
                    key: key.trim().to_string(),
                    value: value.trim().to_string(),
                })?;
            values[slot] = Some(v);
        }
        let stiffness = values[3].unwrap_or(DEFAULT_STIFFNESS);
        let damping = values[4].unwrap_or(DEFAULT_DAMPING);
        for (what, v) in [("k", stiffness), ("d", damping)] {
            if v < 0.0 {
                return Err(ContactParseError::Range {
                    text: text.to_string(),
                    what,
                    rule: ">= 0",
                    value: v,
                });
            }
        }
        match kind.trim() {
            "plane" => {
                if values[0].is_some() || values[1].is_some() {
                    return Err(form());
                }
                Ok(ContactModel::Plane {
                    z: values[2].ok_or_else(form)?,
                    stiffness,
                    damping,
                })
            }
            "spring" => Ok(ContactModel::Spring {
                point: [
                    values[0].ok_or_else(form)?,
                    values[1].ok_or_else(form)?,
                    values[2].ok_or_else(form)?,
                ],
                stiffness,
                damping,
            }),
            _ => Err(form()),
        }
    }

    /// Force of the environment on the arm at the EE point `p` moving at `v` (N, base axes).
    pub fn force(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        match *self {
            ContactModel::Plane {
                z,
                stiffness,
                damping,
            } => {
                let depth = z - p.z;
                if depth <= 0.0 {
                    return Vector3::zeros();
                }
                Vector3::new(0.0, 0.0, (stiffness * depth - damping * v.z).max(0.0))
            }
            ContactModel::Spring {
                point,
                stiffness,
                damping,
            } => -(p - Vector3::from(point)) * stiffness - v * damping,
        }
    }

    /// Joint torque of the contact on an arm at `(q, dq)` with end effector `F_T_EE` (N m), and
    /// the force (N); zero for models without kinematics.
    pub fn joint_torque<M: FlangePose>(
        &self,
        model: &M,
        f_t_ee: &[f64; 16],
        q: &Vector<7>,
        dq: &Vector<7>,
    ) -> (Vector<7>, Vector3<f64>) {
        let qa: [f64; 7] = (*q).into();
        let (Some(flange), Some(j_f)) = (model.flange_pose(&qa), model.flange_jacobian(&qa)) else {
            return (Vector::<7>::zeros(), Vector3::zeros());
        };
        let ee = super::kinematics::compose(&flange, f_t_ee);
        let p = translation_of(&ee);
        let j = shift_jacobian(&j_f, &(p - translation_of(&flange)));
        let v = j.fixed_rows::<3>(0) * dq;
        let f = self.force(&p, &v);
        (j.fixed_rows::<3>(0).transpose() * f, f)
    }
}

/// SetCollisionBehavior thresholds in force (libfranka examples' defaults until set).
pub fn thresholds(c: &Option<CollisionBehavior>) -> CollisionBehavior {
    c.unwrap_or(CollisionBehavior {
        lower_torque_thresholds_acceleration: [20.0; 7],
        upper_torque_thresholds_acceleration: [20.0; 7],
        lower_torque_thresholds_nominal: [10.0; 7],
        upper_torque_thresholds_nominal: [10.0; 7],
        lower_force_thresholds_acceleration: [20.0; 6],
        upper_force_thresholds_acceleration: [20.0; 6],
        lower_force_thresholds_nominal: [10.0; 6],
        upper_force_thresholds_nominal: [10.0; 6],
    })
}

/// The robot's external force estimate and its flags.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExternalEstimate {
    /// `tau_ext_hat_filtered` (N m).
    pub tau: [f64; 7],
    /// `O_F_ext_hat_K` (N, N m; base axes).
    pub o_f_k: [f64; 6],
    /// `K_F_ext_hat_K` (N, N m; K axes).
    pub k_f_k: [f64; 6],
    pub joint_contact: [f64; 7],
    pub cartesian_contact: [f64; 6],
    /// Latched until AutomaticErrorRecovery.
    pub joint_collision: [f64; 7],
    pub cartesian_collision: [f64; 6],
}

/// What a new collision flag asks of the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NewCollision {
    None,
    Joint,
    Cartesian,
}

impl ExternalEstimate {
    /// One cycle: filter the external torque the arm exerts (`-tau_ext`), estimate the wrench at
    /// K from it (`J_K` the stiffness frame's Jacobian, `r_k` its rotation), update the flags.
    pub fn update(
        &mut self,
        tau_exerted: &Vector<7>,
        j_k: Option<&Matrix<6, 7>>,
        r_k: &nalgebra::Matrix3<f64>,
        c: &CollisionBehavior,
        accelerating: bool,
        dt: f64,
    ) -> NewCollision {
        let gain = dt / (dt + 1.0 / (2.0 * std::f64::consts::PI * ESTIMATE_CUTOFF_HZ));
        for j in 0..7 {
            self.tau[j] += gain * (tau_exerted[j] - self.tau[j]);
        }
        let tau = Vector::<7>::from(self.tau);
        let wrench = j_k
            .filter(|j| j.singular_values().min() >= SINGULAR_VALUE_FLOOR)
            .and_then(|j| {
                let jj = j * j.transpose();
                jj.try_inverse().map(|inv| inv * (j * tau))
            })
            .unwrap_or_else(SVector::<f64, 6>::zeros);
        self.o_f_k = wrench.into();
        let mut rot6 = SMatrix::<f64, 6, 6>::zeros();
        rot6.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&r_k.transpose());
        rot6.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&r_k.transpose());
        self.k_f_k = (rot6 * wrench).into();
        let (lt, ut, lf, uf) = if accelerating {
            (
                c.lower_torque_thresholds_acceleration,
                c.upper_torque_thresholds_acceleration,
                c.lower_force_thresholds_acceleration,
                c.upper_force_thresholds_acceleration,
            )
        } else {
            (
                c.lower_torque_thresholds_nominal,
                c.upper_torque_thresholds_nominal,
                c.lower_force_thresholds_nominal,
                c.upper_force_thresholds_nominal,
            )
        };
        let mut new = NewCollision::None;
        for j in 0..7 {
            let m = self.tau[j].abs();
            self.joint_contact[j] = (m > lt[j]) as u8 as f64;
            if m > ut[j] && self.joint_collision[j] == 0.0 {
                self.joint_collision[j] = 1.0;
                new = NewCollision::Joint;
            }
        }
        for i in 0..6 {
            let m = self.o_f_k[i].abs();
            self.cartesian_contact[i] = (m > lf[i]) as u8 as f64;
            if m > uf[i] && self.cartesian_collision[i] == 0.0 {
                self.cartesian_collision[i] = 1.0;
                if new == NewCollision::None {
                    new = NewCollision::Cartesian;
                }
            }
        }
        new
    }

    /// AutomaticErrorRecovery clears the latched collisions.
    pub fn clear_collisions(&mut self) {
        self.joint_collision = [0.0; 7];
        self.cartesian_collision = [0.0; 6];
    }
}
