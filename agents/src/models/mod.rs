//! Mechanical models of single agents (paper eq. 1).

pub mod panda;
pub mod placed;
pub mod planar_arm;
pub mod point_mass;
pub mod uav;

pub use panda::PandaModel;
pub use placed::Placed;
pub use planar_arm::PlanarArm;
pub use point_mass::PointMass;
pub use uav::{Uav, UavCoordinates};
