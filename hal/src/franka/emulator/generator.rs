//! The robot side of libfranka's motion generators (docs/fci.md; FCI docs `libfranka.rst`
//! "Under the hood" and "Errors due to noncompliant commanded values"; docs/hardware.md A.3, A.7).
//!
//! Each 1 ms cycle turns the commanded ("c") signal into the desired ("d") joint signal the
//! controller tracks:
//! * joint position: `q_d = q_c`; joint velocity: `q_c` is the integral of `dq_c`;
//! * Cartesian pose or velocity: the end-effector pose `O_T_EE_c` (or its integral), mapped to
//!   `q_d` by the inverse kinematics with the elbow (joint 3) commanded or held.
//!
//! The robot differentiates every command by backward Euler with `dt = 1 ms` and aborts the
//! motion, with libfranka's error name, when a necessary condition fails: joint position limits
//! (`*_position_limits_violation`), velocity (`*_velocity_limits_violation`), acceleration
//! (`*_velocity_discontinuity`), jerk (`*_acceleration_discontinuity`); for Cartesian commands
//! also the same limits on the joints after the inverse kinematics (`cartesian_motion_generator_
//! joint_*`), an improper transform (`..._invalid_frame`) and elbow errors. A first command far
//! from where the robot is gets `*_start_pose_invalid`. A missed command is extrapolated at
//! constant acceleration.
//!
//! Emulator choices (Franka publishes no numbers): the first command starts the derivative
//! history (so the first sample has zero velocity); the start tolerance is [`START_TOLERANCE`];
//! the asynchronous generator accelerates at [`ASYNC_ACCELERATION_FRACTION`] of the joint
//! acceleration limit.

#![allow(clippy::needless_range_loop)] // seven joints indexed in parallel arrays

use nalgebra::Vector3;

use super::kinematics::{
    integrate_twist, inverse_kinematics, is_proper_transform, rotation_difference, rotation_of,
    to_isometry, translation_of, twist_between, FlangePose,
};
use crate::franka::limits::{JointLimits, MotionLimits, DELTA_T};
use crate::franka::wire::errors::index;
use crate::franka::wire::MotionCommand;

/// Largest difference between the first command and where the robot is (rad for joints and the
/// elbow, m for translation, rad for rotation) before `*_start_pose_invalid`.
pub const START_TOLERANCE: f64 = 1e-3;
/// Tolerance on `R^T R = I` of a commanded pose (libfranka's client-side check uses 1e-5).
pub const FRAME_TOLERANCE: f64 = 1e-5;
/// The asynchronous generator accelerates at this fraction of `ddq_max`.
pub const ASYNC_ACCELERATION_FRACTION: f64 = 0.5;

/// Which signal the client commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GeneratorKind {
    JointPosition,
    JointVelocity,
    CartesianPose,
    CartesianVelocity,
}

/// A joint signal and its backward differences.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointSignals {
    pub q: [f64; 7],
    pub dq: [f64; 7],
    pub ddq: [f64; 7],
}

/// An end-effector pose signal (column-major) and its twist and twist rate, base axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianSignals {
    pub pose: [f64; 16],
    pub twist: [f64; 6],
    pub accel: [f64; 6],
}

/// The elbow `(q3, sign of q4 w.r.t. the flip angle)` and its derivatives (`[1]` always 0).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ElbowSignals {
    pub elbow: [f64; 2],
    pub delbow: [f64; 2],
    pub ddelbow: [f64; 2],
}

/// Everything a cycle needs to know about the arm besides the model.
pub struct Context<'a, M> {
    pub model: &'a M,
    /// Flange to end-effector transform (column-major), `F_T_EE`.
    pub f_t_ee: &'a [f64; 16],
    pub joint: &'a JointLimits,
    pub motion: &'a MotionLimits,
}

/// The asynchronous joint-position generator (`use_async_motion_generator`): the client sends
/// targets at a low rate; the robot moves there itself within `maximum_velocity`.
#[derive(Clone, Copy, Debug)]
struct AsyncPlan {
    target: Option<[f64; 7]>,
    v_max: [f64; 7],
    /// The client commanded the finish: stop where the arm is.
    finishing: bool,
}

/// One running motion generator.
#[derive(Clone, Debug)]
pub struct Generator {
    pub kind: GeneratorKind,
    started: bool,
    /// Commanded joint signal (joint generators) or the end-effector pose command's joint
    /// image; for Cartesian generators only `d` is meaningful.
    pub c_joint: JointSignals,
    /// Commanded end-effector pose signal (Cartesian generators); for joint generators the
    /// pose of `d`.
    pub c_pose: CartesianSignals,
    pub c_elbow: ElbowSignals,
    /// Desired joint signal the controller tracks.
    pub d: JointSignals,
    async_plan: Option<AsyncPlan>,
    /// Remaining pose error of the inverse kinematics in the last cycle (m + rad).
    pub ik_residual: f64,
}

fn check_joints(
    s: &JointSignals,
    dddq: &[f64; 7],
    joint: &JointLimits,
    motion: &MotionLimits,
    flags: [usize; 4],
) -> Result<(), usize> {
    for j in 0..7 {
        if !s.q[j].is_finite() || s.q[j] < joint.q_min[j] || s.q[j] > joint.q_max[j] {
            return Err(flags[0]);
        }
    }
    for j in 0..7 {
        if s.dq[j].is_nan() || s.dq[j].abs() > joint.dq_max[j] {
            return Err(flags[1]);
        }
    }
    for j in 0..7 {
        if s.ddq[j].is_nan() || s.ddq[j].abs() > motion.ddq_max[j] {
            return Err(flags[2]);
        }
    }
    for j in 0..7 {
        if dddq[j].is_nan() || dddq[j].abs() > motion.dddq_max[j] {
            return Err(flags[3]);
        }
    }
    Ok(())
}

const JOINT_FLAGS: [usize; 4] = [
    index::JOINT_MOTION_GENERATOR_POSITION_LIMITS_VIOLATION,
    index::JOINT_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION,
    index::JOINT_MOTION_GENERATOR_VELOCITY_DISCONTINUITY,
    index::JOINT_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY,
];

/// Backward differences of a new joint position against the previous signal.
fn differentiate(prev: &JointSignals, q: [f64; 7]) -> (JointSignals, [f64; 7]) {
    let mut s = JointSignals {
        q,
        ..Default::default()
    };
    let mut dddq = [0.0; 7];
    for j in 0..7 {
        s.dq[j] = (q[j] - prev.q[j]) / DELTA_T;
        s.ddq[j] = (s.dq[j] - prev.dq[j]) / DELTA_T;
        dddq[j] = (s.ddq[j] - prev.ddq[j]) / DELTA_T;
    }
    (s, dddq)
}

fn norm3(v: &[f64], at: usize) -> f64 {
    Vector3::new(v[at], v[at + 1], v[at + 2]).norm()
}

/// Elbow sign of a joint-4 angle (docs: `q_elbow-flip = -0.467002423653011 rad`).
pub fn elbow_sign(q4: f64) -> f64 {
    if q4 < super::robot::Q_ELBOW_FLIP {
        -1.0
    } else {
        1.0
    }
}

impl Generator {
    /// A generator starting at rest at joint angles `q` with end-effector pose `pose`.
    /// `async_max_velocity` selects the asynchronous joint-position generator.
    pub fn new(
        kind: GeneratorKind,
        q: [f64; 7],
        pose: [f64; 16],
        async_max_velocity: Option<[f64; 7]>,
    ) -> Self {
        let rest = JointSignals {
            q,
            ..Default::default()
        };
        Generator {
            kind,
            started: false,
            c_joint: rest,
            c_pose: CartesianSignals {
                pose,
                twist: [0.0; 6],
                accel: [0.0; 6],
            },
            c_elbow: ElbowSignals {
                elbow: [q[2], elbow_sign(q[3])],
                ..Default::default()
            },
            d: rest,
            async_plan: async_max_velocity.map(|v_max| AsyncPlan {
                target: None,
                v_max,
                finishing: false,
            }),
            ik_residual: 0.0,
        }
    }

    /// True for the asynchronous joint-position generator.
    pub fn is_async(&self) -> bool {
        self.async_plan.is_some()
    }

    /// The asynchronous generator has come to rest after its finish was commanded.
    pub fn async_stopped(&self) -> bool {
        self.async_plan.is_some_and(|p| p.finishing) && self.d.dq.iter().all(|v| v.abs() < 1e-4)
    }

    /// The asynchronous generator stops where it is (its finish was commanded).
    pub fn async_finish(&mut self) {
        if let Some(p) = self.async_plan.as_mut() {
            p.target = None;
            p.finishing = true;
        }
    }

    /// One cycle with the motion part of this cycle's command (`None`: the command was missed
    /// and the robot extrapolates). `Err(flag)` names the reflex.
    pub fn step<M: FlangePose>(
        &mut self,
        command: Option<&MotionCommand>,
        cx: &Context<'_, M>,
    ) -> Result<(), usize> {
        if self.async_plan.is_some() {
            return self.step_async(command, cx);
        }
        match self.kind {
            GeneratorKind::JointPosition => self.step_joint_position(command, cx),
            GeneratorKind::JointVelocity => self.step_joint_velocity(command, cx),
            GeneratorKind::CartesianPose | GeneratorKind::CartesianVelocity => {
                self.step_cartesian(command, cx)
            }
        }
    }

    fn extrapolated_joints(&self) -> [f64; 7] {
        let mut q = self.c_joint.q;
        for j in 0..7 {
            q[j] += (self.c_joint.dq[j] + self.c_joint.ddq[j] * DELTA_T) * DELTA_T;
        }
        q
    }

    fn step_joint_position<M>(
        &mut self,
        command: Option<&MotionCommand>,
        cx: &Context<'_, M>,
    ) -> Result<(), usize> {
        let q_new = match command {
            Some(c) => c.q_c,
            None if !self.started => return Ok(()),
            None => self.extrapolated_joints(),
        };
        if !self.started {
            if q_new
                .iter()
                .zip(self.d.q.iter())
                .any(|(c, q)| !c.is_finite() || (c - q).abs() > START_TOLERANCE)
            {
                return Err(index::JOINT_POSITION_MOTION_GENERATOR_START_POSE_INVALID);
            }
            self.started = true;
            self.c_joint = JointSignals {
                q: q_new,
                ..Default::default()
            };
            check_joints(&self.c_joint, &[0.0; 7], cx.joint, cx.motion, JOINT_FLAGS)?;
            self.d = self.c_joint;
            return Ok(());
        }
        let (s, dddq) = differentiate(&self.c_joint, q_new);
        check_joints(&s, &dddq, cx.joint, cx.motion, JOINT_FLAGS)?;
        self.c_joint = s;
        self.d = s;
        Ok(())
    }

    fn step_joint_velocity<M>(
        &mut self,
        command: Option<&MotionCommand>,
        cx: &Context<'_, M>,
    ) -> Result<(), usize> {
        let prev = self.c_joint;
        let dq_new = match command {
            Some(c) => c.dq_c,
            None if !self.started => return Ok(()),
            None => {
                let mut v = prev.dq;
                for j in 0..7 {
                    v[j] += prev.ddq[j] * DELTA_T;
                }
                v
            }
        };
        self.started = true;
        let mut s = JointSignals {
            dq: dq_new,
            ..Default::default()
        };
        let mut dddq = [0.0; 7];
        for j in 0..7 {
            s.q[j] = prev.q[j] + dq_new[j] * DELTA_T;
            s.ddq[j] = (dq_new[j] - prev.dq[j]) / DELTA_T;
            dddq[j] = (s.ddq[j] - prev.ddq[j]) / DELTA_T;
        }
        check_joints(&s, &dddq, cx.joint, cx.motion, JOINT_FLAGS)?;
        self.c_joint = s;
        self.d = s;
        Ok(())
    }

    fn step_cartesian<M: FlangePose>(
        &mut self,
        command: Option<&MotionCommand>,
        cx: &Context<'_, M>,
    ) -> Result<(), usize> {
        if command.is_none() && !self.started {
            return Ok(());
        }
        let prev = self.c_pose;
        let first = !self.started;
        // The new pose and twist.
        let (pose, twist) = match (self.kind, command) {
            (GeneratorKind::CartesianPose, Some(c)) => {
                if !is_proper_transform(&c.O_T_EE_c, FRAME_TOLERANCE) {
                    return Err(index::CARTESIAN_POSITION_MOTION_GENERATOR_INVALID_FRAME);
                }
                if first {
                    let dp = (translation_of(&c.O_T_EE_c) - translation_of(&prev.pose)).norm();
                    let dr =
                        rotation_difference(&rotation_of(&c.O_T_EE_c), &rotation_of(&prev.pose))
                            .norm();
                    if dp > START_TOLERANCE || dr > START_TOLERANCE {
                        return Err(index::CARTESIAN_POSITION_MOTION_GENERATOR_START_POSE_INVALID);
                    }
                    (c.O_T_EE_c, [0.0; 6])
                } else {
                    (c.O_T_EE_c, twist_between(&prev.pose, &c.O_T_EE_c, DELTA_T))
                }
            }
            (GeneratorKind::CartesianVelocity, Some(c)) => {
                if c.O_dP_EE_c.iter().any(|x| !x.is_finite()) {
                    return Err(index::CARTESIAN_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION);
                }
                (
                    integrate_twist(&prev.pose, &c.O_dP_EE_c, DELTA_T),
                    c.O_dP_EE_c,
                )
            }
            _ => {
                let mut t = prev.twist;
                for i in 0..6 {
                    t[i] += prev.accel[i] * DELTA_T;
                }
                (integrate_twist(&prev.pose, &t, DELTA_T), t)
            }
        };
        let mut accel = [0.0; 6];
        let mut jerk = [0.0; 6];
        if !(first && self.kind == GeneratorKind::CartesianPose) {
            for i in 0..6 {
                accel[i] = (twist[i] - prev.twist[i]) / DELTA_T;
                jerk[i] = (accel[i] - prev.accel[i]) / DELTA_T;
            }
        }
        let m = cx.motion;
        if norm3(&twist, 0) > m.translation[0] || norm3(&twist, 3) > m.rotation[0] {
            return Err(index::CARTESIAN_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION);
        }
        if norm3(&accel, 0) > m.translation[1] || norm3(&accel, 3) > m.rotation[1] {
            return Err(index::CARTESIAN_MOTION_GENERATOR_VELOCITY_DISCONTINUITY);
        }
        if norm3(&jerk, 0) > m.translation[2] || norm3(&jerk, 3) > m.rotation[2] {
            return Err(index::CARTESIAN_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY);
        }

        // The elbow: commanded, extrapolated or held.
        let pe = self.c_elbow;
        let elbow_commanded = command.is_some_and(|c| c.valid_elbow);
        let mut elbow = match command {
            Some(c) if c.valid_elbow => {
                if c.elbow_c[1] != pe.elbow[1] {
                    return Err(if first {
                        index::START_ELBOW_SIGN_INCONSISTENT
                    } else {
                        index::CARTESIAN_MOTION_GENERATOR_ELBOW_SIGN_INCONSISTENT
                    });
                }
                if first && (c.elbow_c[0] - pe.elbow[0]).abs() > START_TOLERANCE {
                    return Err(index::CARTESIAN_MOTION_GENERATOR_START_ELBOW_INVALID);
                }
                ElbowSignals {
                    elbow: c.elbow_c,
                    ..Default::default()
                }
            }
            Some(_) => ElbowSignals {
                elbow: pe.elbow,
                ..Default::default()
            },
            None => ElbowSignals {
                elbow: [
                    pe.elbow[0] + (pe.delbow[0] + pe.ddelbow[0] * DELTA_T) * DELTA_T,
                    pe.elbow[1],
                ],
                ..Default::default()
            },
        };
        if !(elbow.elbow[0] >= cx.joint.q_min[2] && elbow.elbow[0] <= cx.joint.q_max[2]) {
            return Err(index::CARTESIAN_MOTION_GENERATOR_ELBOW_LIMIT_VIOLATION);
        }
        if !first {
            elbow.delbow[0] = (elbow.elbow[0] - pe.elbow[0]) / DELTA_T;
            elbow.ddelbow[0] = (elbow.delbow[0] - pe.delbow[0]) / DELTA_T;
            let jerk_e = (elbow.ddelbow[0] - pe.ddelbow[0]) / DELTA_T;
            if elbow.delbow[0].abs() > m.elbow[0] {
                return Err(index::CARTESIAN_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION);
            }
            if elbow.ddelbow[0].abs() > m.elbow[1] {
                return Err(index::CARTESIAN_MOTION_GENERATOR_VELOCITY_DISCONTINUITY);
            }
            if jerk_e.abs() > m.elbow[2] {
                return Err(index::CARTESIAN_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY);
            }
        }

        // Kinematics completion: the flange target and the joint angles reaching it.
        let flange_target = to_isometry(&pose) * to_isometry(cx.f_t_ee).inverse();
        let Some((q, residual)) =
            inverse_kinematics(cx.model, &flange_target, elbow.elbow[0], &self.d.q)
        else {
            return Err(index::CARTESIAN_POSITION_MOTION_GENERATOR_INVALID_FRAME);
        };
        self.ik_residual = residual;
        let d = if first {
            JointSignals {
                q,
                ..Default::default()
            }
        } else {
            differentiate(&self.d, q).0
        };
        // Conditions on the joints after the inverse kinematics (position, velocity,
        // acceleration; docs/fci.md lists no jerk condition there).
        check_joints(
            &d,
            &[0.0; 7],
            cx.joint,
            cx.motion,
            [
                index::CARTESIAN_MOTION_GENERATOR_JOINT_POSITION_LIMITS_VIOLATION,
                index::CARTESIAN_MOTION_GENERATOR_JOINT_VELOCITY_LIMITS_VIOLATION,
                index::CARTESIAN_MOTION_GENERATOR_JOINT_VELOCITY_DISCONTINUITY,
                index::CARTESIAN_MOTION_GENERATOR_JOINT_ACCELERATION_DISCONTINUITY,
            ],
        )?;
        if elbow_sign(q[3]) != elbow.elbow[1] {
            if elbow_commanded {
                return Err(index::CARTESIAN_MOTION_GENERATOR_ELBOW_SIGN_INCONSISTENT);
            }
            elbow.elbow[1] = elbow_sign(q[3]);
        }
        self.started = true;
        self.c_pose = CartesianSignals { pose, twist, accel };
        self.c_elbow = elbow;
        self.d = d;
        self.c_joint = d;
        Ok(())
    }

    fn step_async<M>(
        &mut self,
        command: Option<&MotionCommand>,
        cx: &Context<'_, M>,
    ) -> Result<(), usize> {
        let Some(plan) = self.async_plan.as_mut() else {
            return Ok(());
        };
        if let Some(c) = command {
            if !plan.finishing {
                for j in 0..7 {
                    if !(c.q_c[j] >= cx.joint.q_min[j] && c.q_c[j] <= cx.joint.q_max[j]) {
                        return Err(index::JOINT_MOTION_GENERATOR_POSITION_LIMITS_VIOLATION);
                    }
                }
                plan.target = Some(c.q_c);
                self.started = true;
            }
        }
        let prev = self.d;
        let mut s = prev;
        for j in 0..7 {
            let a = ASYNC_ACCELERATION_FRACTION * cx.motion.ddq_max[j];
            let v_max = if plan.v_max[j] > 0.0 {
                plan.v_max[j].min(cx.joint.dq_max[j])
            } else {
                cx.joint.dq_max[j]
            };
            // Velocity that still stops at the target with deceleration `a`, capped.
            let v_want = match plan.target {
                Some(t) => {
                    let e = t[j] - prev.q[j];
                    (e.signum() * (2.0 * a * e.abs()).sqrt()).clamp(-v_max, v_max)
                }
                None => 0.0,
            };
            let dv = (v_want - prev.dq[j]).clamp(-a * DELTA_T, a * DELTA_T);
            s.dq[j] = prev.dq[j] + dv;
            s.q[j] = prev.q[j] + s.dq[j] * DELTA_T;
            s.ddq[j] = dv / DELTA_T;
            if let Some(t) = plan.target {
                // Settle exactly once within one step of the target at crawling speed.
                if (t[j] - s.q[j]).abs() < 1e-7 && s.dq[j].abs() < a * DELTA_T {
                    s.q[j] = t[j];
                    s.dq[j] = 0.0;
                }
            }
        }
        self.c_joint = s;
        self.d = s;
        Ok(())
    }
}
