//! The 41 robot error flags (`errors` / `reflex_reason` in the state), same names and order in
//! versions 5 and 10 (docs/hardware.md A.2; docs/fci.md 5.1).

/// Number of error flags.
pub const ERROR_COUNT: usize = 41;

/// Flag names in wire order (libfranka's `Errors` member names).
pub const ERROR_NAMES: [&str; ERROR_COUNT] = [
    "joint_position_limits_violation",
    "cartesian_position_limits_violation",
    "self_collision_avoidance_violation",
    "joint_velocity_violation",
    "cartesian_velocity_violation",
    "force_control_safety_violation",
    "joint_reflex",
    "cartesian_reflex",
    "max_goal_pose_deviation_violation",
    "max_path_pose_deviation_violation",
    "cartesian_velocity_profile_safety_violation",
    "joint_position_motion_generator_start_pose_invalid",
    "joint_motion_generator_position_limits_violation",
    "joint_motion_generator_velocity_limits_violation",
    "joint_motion_generator_velocity_discontinuity",
    "joint_motion_generator_acceleration_discontinuity",
    "cartesian_position_motion_generator_start_pose_invalid",
    "cartesian_motion_generator_elbow_limit_violation",
    "cartesian_motion_generator_velocity_limits_violation",
    "cartesian_motion_generator_velocity_discontinuity",
    "cartesian_motion_generator_acceleration_discontinuity",
    "cartesian_motion_generator_elbow_sign_inconsistent",
    "cartesian_motion_generator_start_elbow_invalid",
    "force_controller_desired_force_tolerance_violation",
    "start_elbow_sign_inconsistent",
    "communication_constraints_violation",
    "power_limit_violation",
    "cartesian_motion_generator_joint_position_limits_violation",
    "cartesian_motion_generator_joint_velocity_limits_violation",
    "cartesian_motion_generator_joint_velocity_discontinuity",
    "cartesian_motion_generator_joint_acceleration_discontinuity",
    "cartesian_position_motion_generator_invalid_frame",
    "controller_torque_discontinuity",
    "joint_p2p_insufficient_torque_for_planning",
    "tau_J_range_violation",
    "instability_detected",
    "joint_move_in_wrong_direction",
    "cartesian_spline_motion_generator_violation",
    "joint_via_motion_generator_planning_joint_limit_violation",
    "base_acceleration_initialization_timeout",
    "base_acceleration_invalid_reading",
];

/// Indices of the flags the emulator raises.
pub mod index {
    pub const JOINT_POSITION_LIMITS_VIOLATION: usize = 0;
    pub const JOINT_VELOCITY_VIOLATION: usize = 3;
    pub const CARTESIAN_VELOCITY_VIOLATION: usize = 4;
    pub const JOINT_REFLEX: usize = 6;
    pub const CARTESIAN_REFLEX: usize = 7;
    pub const JOINT_POSITION_MOTION_GENERATOR_START_POSE_INVALID: usize = 11;
    pub const JOINT_MOTION_GENERATOR_POSITION_LIMITS_VIOLATION: usize = 12;
    pub const JOINT_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION: usize = 13;
    pub const JOINT_MOTION_GENERATOR_VELOCITY_DISCONTINUITY: usize = 14;
    pub const JOINT_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY: usize = 15;
    pub const CARTESIAN_POSITION_MOTION_GENERATOR_START_POSE_INVALID: usize = 16;
    pub const CARTESIAN_MOTION_GENERATOR_ELBOW_LIMIT_VIOLATION: usize = 17;
    pub const CARTESIAN_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION: usize = 18;
    pub const CARTESIAN_MOTION_GENERATOR_VELOCITY_DISCONTINUITY: usize = 19;
    pub const CARTESIAN_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY: usize = 20;
    pub const CARTESIAN_MOTION_GENERATOR_ELBOW_SIGN_INCONSISTENT: usize = 21;
    pub const CARTESIAN_MOTION_GENERATOR_START_ELBOW_INVALID: usize = 22;
    pub const START_ELBOW_SIGN_INCONSISTENT: usize = 24;
    pub const COMMUNICATION_CONSTRAINTS_VIOLATION: usize = 25;
    pub const CARTESIAN_MOTION_GENERATOR_JOINT_POSITION_LIMITS_VIOLATION: usize = 27;
    pub const CARTESIAN_MOTION_GENERATOR_JOINT_VELOCITY_LIMITS_VIOLATION: usize = 28;
    pub const CARTESIAN_MOTION_GENERATOR_JOINT_VELOCITY_DISCONTINUITY: usize = 29;
    pub const CARTESIAN_MOTION_GENERATOR_JOINT_ACCELERATION_DISCONTINUITY: usize = 30;
    pub const CARTESIAN_POSITION_MOTION_GENERATOR_INVALID_FRAME: usize = 31;
    pub const CONTROLLER_TORQUE_DISCONTINUITY: usize = 32;
    pub const TAU_J_RANGE_VIOLATION: usize = 34;
    pub const INSTABILITY_DETECTED: usize = 35;
}

/// A set of error flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ErrorFlags(pub [bool; ERROR_COUNT]);

impl Default for ErrorFlags {
    fn default() -> Self {
        ErrorFlags::NONE
    }
}

impl ErrorFlags {
    /// No flag set.
    pub const NONE: ErrorFlags = ErrorFlags([false; ERROR_COUNT]);

    /// True if any flag is set.
    pub fn any(&self) -> bool {
        self.0.iter().any(|f| *f)
    }

    /// Set flag `i` (an index from [`index`]).
    pub fn set(&mut self, i: usize) {
        if let Some(f) = self.0.get_mut(i) {
            *f = true;
        }
    }

    /// Names of the set flags.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.0
            .iter()
            .zip(ERROR_NAMES.iter())
            .filter(|(f, _)| **f)
            .map(|(_, n)| *n)
    }
}

/// Prints like libfranka: `["name_a", "name_b"]`.
impl std::fmt::Display for ErrorFlags {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[")?;
        for (i, name) in self.names().enumerate() {
            if i > 0 {
                write!(f, ", ")?;
            }
            write!(f, "\"{name}\"")?;
        }
        write!(f, "]")
    }
}

#[cfg(test)]
mod tests {
    use super::{index, ERROR_NAMES};

    /// Every index the emulator raises names libfranka's flag.
    #[test]
    fn indices_name_their_flags() {
        let cases = [
            (
                index::JOINT_POSITION_LIMITS_VIOLATION,
                "joint_position_limits_violation",
            ),
            (index::JOINT_VELOCITY_VIOLATION, "joint_velocity_violation"),
            (
                index::CARTESIAN_VELOCITY_VIOLATION,
                "cartesian_velocity_violation",
            ),
            (index::JOINT_REFLEX, "joint_reflex"),
            (index::CARTESIAN_REFLEX, "cartesian_reflex"),
            (
                index::JOINT_POSITION_MOTION_GENERATOR_START_POSE_INVALID,
                "joint_position_motion_generator_start_pose_invalid",
            ),
            (
                index::JOINT_MOTION_GENERATOR_POSITION_LIMITS_VIOLATION,
                "joint_motion_generator_position_limits_violation",
            ),
            (
                index::JOINT_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION,
                "joint_motion_generator_velocity_limits_violation",
            ),
            (
                index::JOINT_MOTION_GENERATOR_VELOCITY_DISCONTINUITY,
                "joint_motion_generator_velocity_discontinuity",
            ),
            (
                index::JOINT_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY,
                "joint_motion_generator_acceleration_discontinuity",
            ),
            (
                index::CARTESIAN_POSITION_MOTION_GENERATOR_START_POSE_INVALID,
                "cartesian_position_motion_generator_start_pose_invalid",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_ELBOW_LIMIT_VIOLATION,
                "cartesian_motion_generator_elbow_limit_violation",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_VELOCITY_LIMITS_VIOLATION,
                "cartesian_motion_generator_velocity_limits_violation",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_VELOCITY_DISCONTINUITY,
                "cartesian_motion_generator_velocity_discontinuity",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_ACCELERATION_DISCONTINUITY,
                "cartesian_motion_generator_acceleration_discontinuity",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_ELBOW_SIGN_INCONSISTENT,
                "cartesian_motion_generator_elbow_sign_inconsistent",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_START_ELBOW_INVALID,
                "cartesian_motion_generator_start_elbow_invalid",
            ),
            (
                index::START_ELBOW_SIGN_INCONSISTENT,
                "start_elbow_sign_inconsistent",
            ),
            (
                index::COMMUNICATION_CONSTRAINTS_VIOLATION,
                "communication_constraints_violation",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_JOINT_POSITION_LIMITS_VIOLATION,
                "cartesian_motion_generator_joint_position_limits_violation",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_JOINT_VELOCITY_LIMITS_VIOLATION,
                "cartesian_motion_generator_joint_velocity_limits_violation",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_JOINT_VELOCITY_DISCONTINUITY,
                "cartesian_motion_generator_joint_velocity_discontinuity",
            ),
            (
                index::CARTESIAN_MOTION_GENERATOR_JOINT_ACCELERATION_DISCONTINUITY,
                "cartesian_motion_generator_joint_acceleration_discontinuity",
            ),
            (
                index::CARTESIAN_POSITION_MOTION_GENERATOR_INVALID_FRAME,
                "cartesian_position_motion_generator_invalid_frame",
            ),
            (
                index::CONTROLLER_TORQUE_DISCONTINUITY,
                "controller_torque_discontinuity",
            ),
            (index::TAU_J_RANGE_VIOLATION, "tau_J_range_violation"),
            (index::INSTABILITY_DETECTED, "instability_detected"),
        ];
        for (i, name) in cases {
            assert_eq!(ERROR_NAMES[i], name);
        }
    }
}
