//! The reflected inertia of each joint's motor and gear, as the link side sees it: a constant
//! `B = diag(b_j)` (kg m^2) added to the rigid-body `M(q)` (docs/hardware.md, joint drives).
//!
//! The values are those Franka gives for its FR3 axes, as listed with Drake's Panda model
//! (RobotLocomotion/drake, `manipulation/models/franka_description/README.md` @ 2cd0643e,
//! "Rotor Inertia and Gear Ratio": A1, A2 0.605721456; A3, A4 0.462474144; A5-A7 0.205544064),
//! which Drake uses for the Panda too; Franka publishes none for the Panda itself
//! (hal/src/franka/NOTES.md).
//!
//! `B` is constant, so it changes neither `dM/dt` nor `dM/dq`: `C(q, q_dot) q_dot`, `dH/dq` at
//! fixed `q_dot` and `g(q)` are those of the rigid-body model; only `M` and with it
//! `q_dot = M^-1 p` and the kinetic energy differ.

/// Reflected motor inertia per joint (kg m^2), Franka's FR3 axes (module docs).
pub const FRANKA_REFLECTED_INERTIA: [f64; 7] = [
    0.605721456,
    0.605721456,
    0.462474144,
    0.462474144,
    0.205544064,
    0.205544064,
    0.205544064,
];
