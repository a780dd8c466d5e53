//! Kinematics the robot's "kinematics completion" needs (docs/fci.md, libfranka "Under the
//! hood"): the flange pose and Jacobian of the simulated arm, poses as column-major 4x4 arrays
//! (the wire's form), pose differences as twists, and the inverse kinematics that turns a
//! commanded end-effector pose into desired joint angles with the elbow (joint 3) given.

use coop_agents::{Matrix, Vector};
use nalgebra::{
    Isometry3, Matrix3, Rotation3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3,
};

/// What the emulator needs to know of the arm's kinematics beyond [`coop_agents::MechanicalModel`].
/// Models without it (test arms) report the cooperative coordinates as the pose's translation
/// and cannot run Cartesian motions or the Cartesian impedance controller.
pub trait FlangePose {
    /// Column-major 4x4 base-to-flange transform at `q`.
    fn flange_pose(&self, q: &[f64; 7]) -> Option<[f64; 16]> {
        let _ = q;
        None
    }

    /// Geometric flange Jacobian at `q`, rows `(v; w)` in base axes at the flange origin.
    fn flange_jacobian(&self, q: &[f64; 7]) -> Option<Matrix<6, 7>> {
        let _ = q;
        None
    }

    /// The same arm carrying `body` on its flange (end effector and load), if the model can.
    fn carrying(&self, body: &super::payload::FlangeBody) -> Option<Self>
    where
        Self: Sized,
    {
        let _ = body;
        None
    }
}

/// The Panda reports its flange pose and Jacobian from its recursive kinematics.
impl FlangePose for coop_agents::models::panda::PandaModel {
    fn flange_pose(&self, q: &[f64; 7]) -> Option<[f64; 16]> {
        Some(from_isometry(
            &coop_agents::models::panda::PandaModel::flange_pose(self, &Vector::<7>::from(*q)),
        ))
    }

    fn flange_jacobian(&self, q: &[f64; 7]) -> Option<Matrix<6, 7>> {
        Some(coop_agents::models::panda::PandaModel::flange_jacobian(
            self,
            &Vector::<7>::from(*q),
        ))
    }

    fn carrying(&self, body: &super::payload::FlangeBody) -> Option<Self> {
        Some(self.with_flange_payload(&body.rigid_body()))
    }
}

/// Identity pose, column-major.
pub const IDENTITY: [f64; 16] = [
    1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
];

/// Rotation part of a column-major pose.
pub fn rotation_of(t: &[f64; 16]) -> Matrix3<f64> {
    Matrix3::new(t[0], t[4], t[8], t[1], t[5], t[9], t[2], t[6], t[10])
}

/// Translation part of a column-major pose.
pub fn translation_of(t: &[f64; 16]) -> Vector3<f64> {
    Vector3::new(t[12], t[13], t[14])
}

/// True if `t` is a proper homogeneous transform: bottom row `0 0 0 1` and `R^T R = I` within
/// `tolerance` entry-wise, `det R > 0`.
pub fn is_proper_transform(t: &[f64; 16], tolerance: f64) -> bool {
    if t.iter().any(|x| !x.is_finite())
        || t[3] != 0.0
        || t[7] != 0.0
        || t[11] != 0.0
        || t[15] != 1.0
    {
        return false;
    }
    let r = rotation_of(t);
    let e = r.transpose() * r - Matrix3::identity();
    e.iter().all(|x| x.abs() <= tolerance) && r.determinant() > 0.0
}

/// A column-major pose as an isometry (the rotation re-normalised through a unit quaternion).
pub fn to_isometry(t: &[f64; 16]) -> Isometry3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation_of(t)));
    let p = translation_of(t);
    Isometry3::from_parts(Translation3::new(p.x, p.y, p.z), q)
}

/// An isometry as a column-major pose.
pub fn from_isometry(x: &Isometry3<f64>) -> [f64; 16] {
    let m = x.to_homogeneous();
    let mut out = [0.0; 16];
    out.copy_from_slice(m.as_slice());
    out
}

/// `a * b` of column-major poses.
pub fn compose(a: &[f64; 16], b: &[f64; 16]) -> [f64; 16] {
    from_isometry(&(to_isometry(a) * to_isometry(b)))
}

/// Rotation vector (axis times angle, rad) of `R_to R_from^T`, in base axes.
pub fn rotation_difference(to: &Matrix3<f64>, from: &Matrix3<f64>) -> Vector3<f64> {
    let r = Rotation3::from_matrix_unchecked(to * from.transpose());
    UnitQuaternion::from_rotation_matrix(&r).scaled_axis()
}

/// Backward-difference twist `(v; w)` that carries pose `from` to `to` in `dt` seconds.
pub fn twist_between(from: &[f64; 16], to: &[f64; 16], dt: f64) -> [f64; 6] {
    let v = (translation_of(to) - translation_of(from)) / dt;
    let w = rotation_difference(&rotation_of(to), &rotation_of(from)) / dt;
    [v.x, v.y, v.z, w.x, w.y, w.z]
}

/// Pose `from` moved along the twist `(v; w)` (base axes) for `dt` seconds.
pub fn integrate_twist(from: &[f64; 16], twist: &[f64; 6], dt: f64) -> [f64; 16] {
    let x = to_isometry(from);
    let dr = UnitQuaternion::from_scaled_axis(Vector3::new(twist[3], twist[4], twist[5]) * dt);
    let p = x.translation.vector + Vector3::new(twist[0], twist[1], twist[2]) * dt;
    from_isometry(&Isometry3::from_parts(
        Translation3::new(p.x, p.y, p.z),
        dr * x.rotation,
    ))
}

/// Geometric Jacobian of a point rigidly attached to the flange at `offset` (base axes, m)
/// from the flange origin: `v_p = v_f + w x offset`.
pub fn shift_jacobian(j_flange: &Matrix<6, 7>, offset: &Vector3<f64>) -> Matrix<6, 7> {
    let mut j = *j_flange;
    for c in 0..7 {
        let w = Vector3::new(j_flange[(3, c)], j_flange[(4, c)], j_flange[(5, c)]);
        let dv = w.cross(offset);
        j[(0, c)] += dv.x;
        j[(1, c)] += dv.y;
        j[(2, c)] += dv.z;
    }
    j
}

/// Newton iterations per cycle; the target moves at most a few millimetres per millisecond, so
/// two or three suffice.
const IK_ITERATIONS: usize = 10;
/// Residual (m, rad) at which the iteration stops.
const IK_TOLERANCE: f64 = 1e-12;
/// Damping of the least-squares step near singular configurations (m, rad).
const IK_DAMPING: f64 = 1e-6;

/// Joint angles that put the flange at `target` with joint 3 (the elbow) held at `q3`, found by
/// damped Newton iterations from `seed` (the previous desired angles, so the solution stays on
/// the same branch). Returns the angles and the remaining pose error norm; `None` if the model
/// has no kinematics.
pub fn inverse_kinematics<M: FlangePose>(
    model: &M,
    target: &Isometry3<f64>,
    q3: f64,
    seed: &[f64; 7],
) -> Option<([f64; 7], f64)> {
    const FREE: [usize; 6] = [0, 1, 3, 4, 5, 6];
    let mut q = *seed;
    q[2] = q3;
    let target_r = target.rotation.to_rotation_matrix().into_inner();
    let mut residual = f64::INFINITY;
    for _ in 0..IK_ITERATIONS {
        let pose = model.flange_pose(&q)?;
        let dp = target.translation.vector - translation_of(&pose);
        let dr = rotation_difference(&target_r, &rotation_of(&pose));
        let e = SVector::<f64, 6>::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
        residual = e.norm();
        if residual < IK_TOLERANCE {
            break;
        }
        let j = model.flange_jacobian(&q)?;
        let j6 = SMatrix::<f64, 6, 6>::from_fn(|r, c| j[(r, FREE[c])]);
        let a = j6 * j6.transpose() + SMatrix::<f64, 6, 6>::identity() * (IK_DAMPING * IK_DAMPING);
        let Some(y) = a.cholesky().map(|c| c.solve(&e)) else {
            break;
        };
        let step = j6.transpose() * y;
        for (k, &i) in FREE.iter().enumerate() {
            q[i] += step[k];
        }
    }
    Some((q, residual))
}
