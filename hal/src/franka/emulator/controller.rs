//! The robot's internal controllers, which track the motion generator's desired signal when the
//! client sends no torques (Move with `JointImpedance` or `CartesianImpedance`; FCI docs
//! `libfranka.rst` "Under the hood": the joint impedance controller follows `q_d, dq_d`, the
//! Cartesian one `O_T_EE_d, O_dP_EE_d`).
//!
//! Franka does not publish its control laws; the emulator's are impedance laws with inverse-
//! dynamics feed-forward on the plant model, stiffness as set by `set_joint_impedance` /
//! `set_cartesian_impedance`, and damping for a damping ratio of [`DAMPING_RATIO`]:
//! * joint: `tau = (M + B) q_ddot_d + c + K (q_d - q) + D (q_dot_d - q_dot)`,
//!   `D_j = 2 zeta sqrt(K_j (M + B)_jj)`;
//! * Cartesian, at the stiffness frame K: `tau = (M + B) q_ddot_d + c + J_K^T (K_x e + D_x (V_d -
//!   V)) + N^T (K_n (q_d - q) - D_n q_dot)`, with the pose error `e` (position; rotation vector),
//!   `D_x` from the diagonal of the Cartesian inertia `(J_K (M + B)^-1 J_K^T)^-1` in K axes and
//!   the null-space projector `N = I - J_K^+ J_K` holding the redundant joint near `q_d`.

use coop_agents::{Matrix, Vector};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::generator::JointSignals;

/// Damping ratio of both internal controllers (emulator's choice).
pub const DAMPING_RATIO: f64 = 1.0;
/// Null-space stiffness of the Cartesian impedance controller (N m/rad, emulator's choice).
pub const NULLSPACE_STIFFNESS: f64 = 20.0;

/// Stiffnesses the robot uses (set by SetJointImpedance / SetCartesianImpedance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpedanceGains {
    /// N m/rad
    pub joint: [f64; 7],
    /// N/m (x, y, z) and N m/rad (rotation), in the stiffness frame K.
    pub cartesian: [f64; 6],
}

impl Default for ImpedanceGains {
    /// The values libfranka's examples set (`setDefaultBehavior`, docs/hardware.md A.7); the
    /// robot's power-up values are not published.
    fn default() -> Self {
        ImpedanceGains {
            joint: [3000.0, 3000.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0],
            cartesian: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0],
        }
    }
}

/// Joint impedance torque (N m, gravity excluded) tracking `d`.
pub fn joint_impedance(
    inertia: &Matrix<7, 7>,
    bias: &Vector<7>,
    q: &Vector<7>,
    dq: &Vector<7>,
    d: &JointSignals,
    k: &[f64; 7],
) -> Vector<7> {
    let ff = inertia * Vector::<7>::from(d.ddq) + bias;
    Vector::<7>::from_fn(|j, _| {
        let damping = 2.0 * DAMPING_RATIO * (k[j] * inertia[(j, j)]).sqrt();
        ff[j] + k[j] * (d.q[j] - q[j]) + damping * (d.dq[j] - dq[j])
    })
}

/// The stiffness frame now and as desired: position (m), rotation, and the Jacobian of its
/// origin.
pub struct CartesianTarget {
    pub position: Vector3<f64>,
    pub rotation: Matrix3<f64>,
    pub position_d: Vector3<f64>,
    pub rotation_d: Matrix3<f64>,
    /// Geometric Jacobian of the K frame at `q` (rows `v; w`, base axes).
    pub jacobian: Matrix<6, 7>,
}

/// Cartesian impedance torque (N m, gravity excluded) at the stiffness frame.
pub fn cartesian_impedance(
    inertia: &Matrix<7, 7>,
    bias: &Vector<7>,
    q: &Vector<7>,
    dq: &Vector<7>,
    d: &JointSignals,
    target: &CartesianTarget,
    k: &[f64; 6],
) -> Option<Vector<7>> {
    let j = &target.jacobian;
    let m_inv = inertia.cholesky()?.inverse();
    let lambda = (j * m_inv * j.transpose()).try_inverse()?;
    // Stiffness and damping diagonal in K axes, rotated into base axes.
    let r = &target.rotation;
    let mut rot6 = SMatrix::<f64, 6, 6>::zeros();
    rot6.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    rot6.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
    let lambda_k = rot6.transpose() * lambda * rot6;
    let stiffness =
        rot6 * SMatrix::<f64, 6, 6>::from_diagonal(&SVector::<f64, 6>::from(*k)) * rot6.transpose();
    let damping =
        rot6 * SMatrix::<f64, 6, 6>::from_diagonal(&SVector::<f64, 6>::from_fn(|i, _| {
            2.0 * DAMPING_RATIO * (k[i] * lambda_k[(i, i)].max(0.0)).sqrt()
        })) * rot6.transpose();
    let dp = target.position_d - target.position;
    let dr = super::kinematics::rotation_difference(&target.rotation_d, &target.rotation);
    let e = SVector::<f64, 6>::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
    let v_err = j * (Vector::<7>::from(d.dq) - dq);
    let wrench = stiffness * e + damping * v_err;
    // Null space: the joint posture of q_d.
    let pinv = j.transpose() * (j * j.transpose()).try_inverse()?;
    let n = Matrix::<7, 7>::identity() - pinv * j;
    let posture = Vector::<7>::from_fn(|i, _| {
        let dn = 2.0 * DAMPING_RATIO * (NULLSPACE_STIFFNESS * inertia[(i, i)]).sqrt();
        NULLSPACE_STIFFNESS * (d.q[i] - q[i]) - dn * dq[i]
    });
    let ff = inertia * Vector::<7>::from(d.ddq) + bias;
    Some(ff + j.transpose() * wrench + n.transpose() * posture)
}
