//! What the arm carries on its flange: the end effector as configured for the robot (in Desk:
//! its mass, centre of mass, inertia and the frame `F_T_NE`), and the load of `set_load`. Both
//! are in the state (`m_ee, F_x_Cee, I_ee, F_T_NE`, `m_load, F_x_Cload, I_load`), from which
//! libfranka's model adds them to the URDF's last link (`src/robot_model.cpp`), and both are part
//! of the emulated plant and of the gravity the robot compensates.
//!
//! The Franka Hand as configured by default: the `panda_hand` body of franka_description (the
//! URDF this emulator derives its model from, `panda_fci.urdf` before the hand was removed):
//! 0.73 kg, centre of mass (-0.01, 0, 0.03) m and inertia diag(0.001, 0.0025, 0.0017) kg m^2 in
//! the hand frame, which is the flange rotated by -pi/4 about z; the TCP `panda_hand_tcp` 0.1034
//! m along the hand's z (docs/hardware.md B.1). The fingers (15 g each) count as part of the hand.

use coop_agents::models::panda::RigidBodyInertia;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::kinematics::from_isometry;

/// A rigid body on the flange: mass (kg), centre of mass in the flange frame (m), inertia about
/// the centre of mass in flange axes (kg m^2, column-major like the state's `I_ee`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlangeBody {
    pub mass: f64,
    pub com: [f64; 3],
    pub inertia: [f64; 9],
}

impl FlangeBody {
    /// Nothing.
    pub const NONE: FlangeBody = FlangeBody {
        mass: 0.0,
        com: [0.0; 3],
        inertia: [0.0; 9],
    };

    /// As the agents' rigid-body type.
    pub fn rigid_body(&self) -> RigidBodyInertia {
        RigidBodyInertia {
            mass: self.mass,
            com: Vector3::from(self.com),
            inertia_com: Matrix3::from_column_slice(&self.inertia),
        }
    }

    /// Both bodies welded together (parallel-axis theorem), as libfranka combines EE and load.
    pub fn merged(&self, other: &FlangeBody) -> FlangeBody {
        let b = self.rigid_body().merged(&other.rigid_body());
        let mut inertia = [0.0; 9];
        inertia.copy_from_slice(b.inertia_com.as_slice());
        FlangeBody {
            mass: b.mass,
            com: b.com.into(),
            inertia,
        }
    }

    /// Finite, non-negative mass, symmetric inertia.
    pub fn is_valid(&self) -> bool {
        let m = Matrix3::from_column_slice(&self.inertia);
        self.mass.is_finite()
            && self.mass >= 0.0
            && self
                .com
                .iter()
                .chain(self.inertia.iter())
                .all(|x| x.is_finite())
            && (m - m.transpose()).abs().max() <= 1e-9 * (1.0 + m.abs().max())
    }
}

/// The end effector configured for the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndEffector {
    /// Short name for messages and reports.
    pub name: &'static str,
    pub body: FlangeBody,
    /// Flange to nominal end effector, column-major (`F_T_NE`).
    pub f_t_ne: [f64; 16],
}

/// Mass of the Franka Hand (kg), franka_description `panda_hand`.
pub const HAND_MASS: f64 = 0.73;
/// Hand TCP offset along the hand's z (m), franka_description `panda_hand_tcp_joint`.
pub const HAND_TCP_Z: f64 = 0.1034;

impl EndEffector {
    /// No end effector: the bare flange.
    pub fn none() -> Self {
        EndEffector {
            name: "none",
            body: FlangeBody::NONE,
            f_t_ne: super::kinematics::IDENTITY,
        }
    }

    /// The Franka Hand with its TCP as the nominal end effector.
    pub fn franka_hand() -> Self {
        let rotation =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_4);
        let r = rotation.to_rotation_matrix().into_inner();
        let com = r * Vector3::new(-0.01, 0.0, 0.03);
        let inertia =
            r * Matrix3::from_diagonal(&Vector3::new(0.001, 0.0025, 0.0017)) * r.transpose();
        let mut i = [0.0; 9];
        i.copy_from_slice(inertia.as_slice());
        EndEffector {
            name: "franka-hand",
            body: FlangeBody {
                mass: HAND_MASS,
                com: com.into(),
                inertia: i,
            },
            f_t_ne: from_isometry(&Isometry3::from_parts(
                Translation3::new(0.0, 0.0, HAND_TCP_Z),
                rotation,
            )),
        }
    }
}
