//! # coop-agents
//!
//! Mechanical models of single agents (paper eq. 1) and the cooperative passivity-based control
//! laws that act on them: cooperative IDA-PBC (Thm 1, eq. 19) and r-PBC (Thms 3, 4, 6, eqs 32, 41, 50).
//!
//! Pure math: no I/O, no allocation in any method called once per control step. Fixed-size
//! nalgebra types throughout; a model's dimensions are const generics `N` (configuration),
//! `M` (inputs) and `L` (cooperative coordinates).

pub mod laws;
pub mod linalg;
pub mod model;
pub mod models;
pub mod plant;
pub mod potentials;
pub mod trig;
pub use model::{Matrix, MechanicalModel, ModelTerms, Vector};
