//! Each joint's drive as the link sees it: the reflected inertia of its motor and gear, and the
//! joint friction. Neither is part of the rigid-body model the robot serves for `load_model`
//! (libfranka's Pinocchio model of the URDF), as on the real robot, but both shape how a
//! controller tuned on the real robot behaves: with the link inertia alone joint 7 has
//! `M[6][6]` of about 0.0067 kg m^2, and the damping of libfranka's examples (15 N m s/rad at
//! 1 kHz) is then beyond the stability limit of the sampled loop (`D dt / M > 2`).
//!
//! * **Reflected inertia** `B = diag(b_j)` (kg m^2), added to `M(q)`: the values Franka gives
//!   for its FR3 axes, as listed with Drake's Panda model (RobotLocomotion/drake,
//!   `manipulation/models/franka_description/README.md` @ 2cd0643e, "Rotor Inertia and Gear
//!   Ratio": A1, A2 0.605721456; A3, A4 0.462474144; A5-A7 0.205544064), which Drake uses for the
//!   Panda too; Franka publishes none for the Panda itself (not yet in docs/hardware.md: see
//!   `../NOTES.md`).
//! * **Friction** `tau_f(q_dot)`: the sigmoid model identified on the Panda by Gaz, Cognetti,
//!   Oliva, Robuffo Giordano, De Luca, "Dynamic Identification of the Franka Emika Panda Robot
//!   With Retrieval of Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4),
//!   2019, supplementary Table I (docs/hardware.md B.3), implemented in
//!   [`coop_agents::models::panda::friction::gaz_friction`]. It was identified from the link-side
//!   torque sensors, so it acts between sensor and link and is not removed by the robot's motor
//!   friction compensation (docs/hardware.md A.4).

use coop_agents::models::panda::friction::gaz_friction;
use coop_agents::Vector;

/// Which joint friction the plant has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Friction {
    /// None (a rigid, frictionless plant).
    None,
    /// Gaz et al. 2019 sigmoid model (docs/hardware.md B.3).
    Gaz2019,
}

/// Drive model of the seven joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDrives {
    /// Reflected motor inertia per joint (kg m^2).
    pub reflected_inertia: [f64; 7],
    pub friction: Friction,
}

/// Franka's FR3 reflected inertia per axis (kg m^2), Drake franka_description README @ 2cd0643e
/// (the agents crate holds the values, so that a controller's model can include them too).
pub use coop_agents::models::panda::reflected_inertia::FRANKA_REFLECTED_INERTIA;

impl JointDrives {
    /// No drives: the rigid-body model alone.
    pub const RIGID: JointDrives = JointDrives {
        reflected_inertia: [0.0; 7],
        friction: Friction::None,
    };

    /// The Panda's drives: Franka's reflected inertia and Gaz et al.'s joint friction.
    pub const PANDA: JointDrives = JointDrives {
        reflected_inertia: FRANKA_REFLECTED_INERTIA,
        friction: Friction::Gaz2019,
    };

    /// Friction torque opposing the motion (N m), `tau_f . q_dot >= 0`.
    pub fn friction_torque(&self, dq: &Vector<7>) -> Vector<7> {
        match self.friction {
            Friction::None => Vector::<7>::zeros(),
            Friction::Gaz2019 => gaz_friction(dq),
        }
    }

    /// Short name for reports.
    pub fn name(&self) -> &'static str {
        match (self.reflected_inertia == [0.0; 7], self.friction) {
            (true, Friction::None) => "rigid",
            (false, Friction::Gaz2019) if self.reflected_inertia == FRANKA_REFLECTED_INERTIA => {
                "panda"
            }
            _ => "custom",
        }
    }
}
