//! The Franka Emika Panda arm as a [`MechanicalModel<7, 7, 2>`] (paper Section 7).
//!
//! * **Parameters**: [`PandaParameters::Urdf`] reads `panda.urdf` (franka_description, whose link
//!   inertials are Gaz et al.'s identified values) with the Franka Hand welded to link 7 and the
//!   fingers locked at zero opening; [`PandaParameters::GazIdentified`] builds the bare arm from
//!   the DH table and Gaz et al. 2019 (docs/hardware.md B.1, B.2), without the hand. [`PandaModel::kind`]
//!   names the set in use.
//! * **Frames**: the base frame is `panda_link0`. The **flange** is `panda_link8`, 0.107 m along
//!   z7 (the DH "Flange" row); every Jacobian and the cooperative coordinates use the flange.
//!   The end-effector frame is `panda_hand_tcp` when the URDF has it (0.1034 m beyond the
//!   flange, rotated -pi/4 about z), else the flange; it is offered as a pose only.
//! * **Cooperative coordinates** (Section 7): `z = (x_f, y_f)`, the flange position in the base
//!   x-y plane; `J` is the first two rows of the positional flange Jacobian (eq. 2).
//! * **Dynamics**: `M(q) q_ddot + C(q, q_dot) q_dot + g(q) = tau` (eq. 1 with `F = I_7`), by CRBA
//!   and RNEA on fixed-size types, in base-frame spatial coordinates. `dM/dt` and `dJ/dt` are
//!   analytic: every vector fixed on a link moving with spatial velocity `V` changes as `V x (.)`,
//!   so no step size and no truncation error (docs/algorithms.md 5.5 names this alternative to
//!   central differences); tests check both against central differences.
//!   Friction is not part of the model (the robot compensates it); [`friction::gaz_friction`]
//!   gives Gaz et al.'s identified joint friction (docs/hardware.md B.3) for a simulated plant.
//! * **Drives**: by default `M(q)` is the links' alone, the rigid-body model the robot serves
//!   for `load_model`. [`PandaModel::with_reflected_inertia`] adds each motor's reflected inertia
//!   `B = diag(b_j)` ([`reflected_inertia`]) for a controller whose robot has drives that the
//!   joint torque loop does not hide (the FCI emulator's default plant does not).
//!
//! No method allocates; only the constructors (URDF parsing) do.

mod chain;
mod error;
pub mod friction;
mod gaz;
mod height_potential;
pub mod limits;
mod recursive;
pub mod reflected_inertia;
mod spatial;
mod urdf;

use std::path::Path;

use nalgebra::{
    Isometry3, Matrix3, Rotation3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3,
};

use crate::model::{Matrix, MechanicalModel, ModelTerms, Vector};

pub use chain::{ChainJoint, PandaChain, RigidBodyInertia, PANDA_DOF};
pub use error::PandaModelError;
pub use height_potential::{FlangeHeightPotential, HeldHeight};
pub use recursive::GRAVITY;
pub use urdf::UrdfFrames;

/// Which inertial parameter set a [`PandaModel`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PandaParameters {
    /// `panda.urdf` (franka_description via example-robot-data 6.0.0): arm links plus the
    /// Franka Hand (0.73 kg) and both fingers (0.015 kg each, locked closed) merged into link 7.
    Urdf,
    /// Gaz et al., IEEE RA-L 2019, identified p-hat set (docs/hardware.md B.2) on the DH kinematics
    /// (B.1): the bare arm, link 7 without the hand.
    GazIdentified,
}

impl PandaParameters {
    /// The [`MechanicalModel::kind`] string of a model with this set.
    pub fn kind(self) -> &'static str {
        match self {
            PandaParameters::Urdf => "panda-urdf",
            PandaParameters::GazIdentified => "panda-gaz2019",
        }
    }
}

/// Everything the r-PBC step needs from the Panda at one state, from one kinematic pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PandaDynamics {
    /// `M(q)`, with the reflected inertia if the model has it (kg m^2).
    pub mass: SMatrix<f64, 7, 7>,
    /// `dM/dt` along `q_dot` (kg m^2/s).
    pub mass_dot: SMatrix<f64, 7, 7>,
    /// `C(q, q_dot) q_dot` (N m).
    pub coriolis: SVector<f64, 7>,
    /// `g(q)` (N m).
    pub gravity: SVector<f64, 7>,
    /// `dH/dq = g + C q_dot - M_dot q_dot` at fixed momentum (eq. 1c, docs/algorithms.md 5) (N m).
    pub hamiltonian_gradient: SVector<f64, 7>,
    /// Flange Jacobian, rows `(v; w)` in base axes (m/rad, 1).
    pub flange_jacobian: SMatrix<f64, 6, 7>,
    /// Its time derivative along `q_dot`.
    pub flange_jacobian_dot: SMatrix<f64, 6, 7>,
    /// Flange position in the base frame (m).
    pub flange_position: Vector3<f64>,
}

/// The Panda arm: seven revolute joints, torque inputs on every joint.
#[derive(Debug, Clone, PartialEq)]
pub struct PandaModel {
    chain: PandaChain,
    prepared: recursive::PreparedChain,
    parameters: PandaParameters,
    /// `B = diag(b_j)` added to `M(q)` (kg m^2); zero for the rigid-body model.
    reflected_inertia: SVector<f64, 7>,
}

/// The link frames of the Panda, base to flange, under franka_description's names: `panda_link0`
/// (the base), `panda_link1` .. `panda_link7` (after joints 1..7) and `panda_link8` (the flange).
/// [`PandaModel::link_transforms`] gives each in its parent.
pub const PANDA_LINKS: [&str; PANDA_DOF + 2] = [
    "panda_link0",
    "panda_link1",
    "panda_link2",
    "panda_link3",
    "panda_link4",
    "panda_link5",
    "panda_link6",
    "panda_link7",
    "panda_link8",
];

/// The Panda URDF shipped with coop (`agents/data/panda/panda.urdf`, franka_description,
/// Apache-2.0): arm and hand, with the link inertias of franka_ros.
pub const PANDA_URDF: &str = include_str!("../../../data/panda/panda.urdf");

impl PandaModel {
    /// The Panda of the bundled URDF ([`PANDA_URDF`]) with the default frames.
    pub fn bundled() -> Self {
        Self::from_urdf_str(PANDA_URDF, "agents/data/panda/panda.urdf")
            .expect("the bundled Panda URDF parses (tested)")
    }

    /// Loads a Panda URDF with the default frames (`panda_link8` flange, `panda_hand_tcp` end
    /// effector). Fixed joints are welded, prismatic joints locked at zero.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self, PandaModelError> {
        Self::from_urdf_file_with_frames(path, &UrdfFrames::default())
    }

    /// Loads a URDF naming the flange and end-effector links.
    pub fn from_urdf_file_with_frames(
        path: impl AsRef<Path>,
        frames: &UrdfFrames,
    ) -> Result<Self, PandaModelError> {
        Ok(Self::new(
            urdf::chain_from_urdf_file(path.as_ref(), frames)?,
            PandaParameters::Urdf,
        ))
    }

    /// Parses URDF text (`source_name` appears in errors).
    pub fn from_urdf_str(xml: &str, source_name: &str) -> Result<Self, PandaModelError> {
        Ok(Self::new(
            urdf::chain_from_urdf_str(xml, source_name, &UrdfFrames::default())?,
            PandaParameters::Urdf,
        ))
    }

    /// The bare arm with Gaz et al.'s identified parameters (no hand; end effector = flange).
    pub fn gaz_identified() -> Self {
        Self::new(gaz::gaz_chain(), PandaParameters::GazIdentified)
    }

    fn new(chain: PandaChain, parameters: PandaParameters) -> Self {
        PandaModel {
            prepared: recursive::PreparedChain::new(&chain),
            chain,
            parameters,
            reflected_inertia: SVector::<f64, 7>::zeros(),
        }
    }

    /// The same arm with each joint's reflected motor inertia `b_j >= 0` (kg m^2) added to the
    /// diagonal of `M(q)` ([`reflected_inertia`]), e.g.
    /// [`reflected_inertia::FRANKA_REFLECTED_INERTIA`].
    pub fn with_reflected_inertia(&self, b: [f64; 7]) -> PandaModel {
        PandaModel {
            reflected_inertia: SVector::<f64, 7>::from(b),
            ..self.clone()
        }
    }

    /// The reflected inertia on `M`'s diagonal (kg m^2); zero for the rigid-body model.
    pub fn reflected_inertia(&self) -> [f64; 7] {
        self.reflected_inertia.into()
    }

    /// `M_rigid + B`.
    fn with_drives(&self, mut m: SMatrix<f64, 7, 7>) -> SMatrix<f64, 7, 7> {
        for j in 0..7 {
            m[(j, j)] += self.reflected_inertia[j];
        }
        m
    }

    /// The chain laid out for the per-step passes.
    pub(crate) fn prepared(&self) -> &recursive::PreparedChain {
        &self.prepared
    }

    /// The same arm carrying `payload` rigidly on its flange (an end effector or a load; the
    /// body expressed in the flange frame: mass, centre of mass, inertia about the centre of
    /// mass in flange axes), merged into link 7 by the parallel-axis theorem.
    pub fn with_flange_payload(&self, payload: &RigidBodyInertia) -> PandaModel {
        let mut chain = self.chain;
        let body = &mut chain.joints[PANDA_DOF - 1].body;
        *body = body.merged(&payload.transformed(&chain.flange));
        PandaModel {
            reflected_inertia: self.reflected_inertia,
            ..Self::new(chain, self.parameters)
        }
    }

    /// Which parameter set this model uses.
    pub fn parameters(&self) -> PandaParameters {
        self.parameters
    }

    /// The reduced chain (joint frames, axes and link inertias).
    pub fn chain(&self) -> &PandaChain {
        &self.chain
    }

    /// Flange pose in the base frame.
    pub fn flange_pose(&self, q: &Vector<7>) -> Isometry3<f64> {
        let kin = recursive::kinematics(&self.prepared, q);
        frame_pose(&kin, &self.chain.flange)
    }

    /// End-effector pose in the base frame (`panda_hand_tcp`, or the flange if there is none).
    pub fn end_effector_pose(&self, q: &Vector<7>) -> Isometry3<f64> {
        let kin = recursive::kinematics(&self.prepared, q);
        frame_pose(&kin, &self.chain.end_effector)
    }

    /// Flange origin in the base frame (m).
    pub fn flange_position(&self, q: &Vector<7>) -> Vector3<f64> {
        recursive::kinematics(&self.prepared, q).flange_pos
    }

    /// Each link frame of [`PANDA_LINKS`] after the base in its parent's (translations in m):
    /// entry `i < 7` is `panda_link{i+1}` in `panda_link{i}`, joint `i+1`'s origin times its
    /// rotation by `q[i]` about its axis; entry 7 is the flange (`panda_link8`) in `panda_link7`.
    /// Composed from the base they give [`Self::flange_pose`]. Allocates nothing.
    pub fn link_transforms(&self, q: &Vector<7>) -> [Isometry3<f64>; PANDA_DOF + 1] {
        let mut out = [Isometry3::identity(); PANDA_DOF + 1];
        for (i, joint) in self.chain.joints.iter().enumerate() {
            out[i] = joint.origin * UnitQuaternion::from_axis_angle(&joint.axis, q[i]);
        }
        out[PANDA_DOF] = self.chain.flange;
        out
    }

    /// Origins of the joint frames 1..7 in the base frame (m).
    pub fn joint_origins(&self, q: &Vector<7>) -> [Vector3<f64>; 7] {
        recursive::kinematics(&self.prepared, q).pos
    }

    /// 6x7 geometric flange Jacobian, rows `(v; w)` in base axes at the flange origin.
    pub fn flange_jacobian(&self, q: &Vector<7>) -> Matrix<6, 7> {
        recursive::flange_jacobian(&recursive::kinematics(&self.prepared, q))
    }

    /// `dJ/dt` of [`Self::flange_jacobian`] along `q_dot` (analytic).
    pub fn flange_jacobian_dot(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Matrix<6, 7> {
        let kin = recursive::kinematics(&self.prepared, q);
        recursive::flange_jacobian_dot(&kin, &recursive::velocities(&kin, q_dot))
    }

    /// 3x7 positional flange Jacobian `d p_f / dq` (m/rad).
    pub fn position_jacobian(&self, q: &Vector<7>) -> Matrix<3, 7> {
        self.flange_jacobian(q).fixed_rows::<3>(0).into_owned()
    }

    /// Time derivative of [`Self::position_jacobian`] along `q_dot`.
    pub fn position_jacobian_dot(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Matrix<3, 7> {
        self.flange_jacobian_dot(q, q_dot)
            .fixed_rows::<3>(0)
            .into_owned()
    }

    /// Coriolis and centrifugal torques `C(q, q_dot) q_dot` (N m), by RNEA.
    pub fn coriolis(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Vector<7> {
        let kin = recursive::kinematics(&self.prepared, q);
        let vel = recursive::velocities(&kin, q_dot);
        let links = recursive::link_inertias(&self.prepared, &kin);
        recursive::coriolis(&kin, &vel, &links, q_dot)
    }

    /// Gravity torques `g(q) = dV/dq` (N m).
    pub fn gravity(&self, q: &Vector<7>) -> Vector<7> {
        let kin = recursive::kinematics(&self.prepared, q);
        let comp = recursive::composite(&recursive::link_inertias(&self.prepared, &kin));
        recursive::gravity(&kin, &comp)
    }

    /// `M`, `dM/dt`, `C q_dot`, `g`, `dH/dq`, the flange Jacobian and its derivative from one pass.
    pub fn dynamics(&self, q: &Vector<7>, q_dot: &Vector<7>) -> PandaDynamics {
        let kin = recursive::kinematics(&self.prepared, q);
        let vel = recursive::velocities(&kin, q_dot);
        let (links, rates) = recursive::link_inertias_and_rates(&self.prepared, &kin, &vel);
        let comp = recursive::composite(&links);
        let comp_rates = recursive::composite_rates(&rates);
        let (mass, mass_dot) = recursive::mass_matrix_and_dot(&kin, &vel, &comp, &comp_rates);
        let gravity = recursive::gravity(&kin, &comp);
        PandaDynamics {
            mass: self.with_drives(mass),
            mass_dot,
            coriolis: recursive::coriolis(&kin, &vel, &links, q_dot),
            gravity,
            hamiltonian_gradient: gravity + recursive::kinetic_gradient(&vel, &links),
            flange_jacobian: recursive::flange_jacobian(&kin),
            flange_jacobian_dot: recursive::flange_jacobian_dot(&kin, &vel),
            flange_position: kin.flange_pos,
        }
    }
}

fn frame_pose(kin: &recursive::Kinematics, frame: &Isometry3<f64>) -> Isometry3<f64> {
    let r7: Matrix3<f64> = kin.flange_rot;
    let p7 = kin.pos[6];
    let link7 = Isometry3::from_parts(
        Translation3::from(p7),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r7)),
    );
    link7 * frame
}

impl MechanicalModel<7, 7, 2> for PandaModel {
    fn kind(&self) -> &'static str {
        match (
            self.parameters,
            self.reflected_inertia.iter().any(|b| *b != 0.0),
        ) {
            (p, false) => p.kind(),
            (PandaParameters::Urdf, true) => "panda-urdf-drives",
            (PandaParameters::GazIdentified, true) => "panda-gaz2019-drives",
        }
    }

    fn mass_matrix(&self, q: &Vector<7>) -> Matrix<7, 7> {
        let kin = recursive::kinematics(&self.prepared, q);
        let comp = recursive::composite(&recursive::link_inertias(&self.prepared, &kin));
        self.with_drives(recursive::mass_matrix(&kin, &comp))
    }

    fn mass_matrix_dot(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Matrix<7, 7> {
        let kin = recursive::kinematics(&self.prepared, q);
        let vel = recursive::velocities(&kin, q_dot);
        let (links, rates) = recursive::link_inertias_and_rates(&self.prepared, &kin, &vel);
        let comp = recursive::composite(&links);
        let comp_rates = recursive::composite_rates(&rates);
        recursive::mass_matrix_dot(&kin, &vel, &comp, &comp_rates)
    }

    /// `-1/2 [q_dot^T dM/dq_k q_dot]_k` (docs/algorithms.md 5), in O(n) from the subtree momenta; it
    /// equals `C q_dot - M_dot q_dot` (tests check both that and finite differences of M).
    fn kinetic_gradient(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Vector<7> {
        let kin = recursive::kinematics(&self.prepared, q);
        let vel = recursive::velocities(&kin, q_dot);
        let links = recursive::link_inertias(&self.prepared, &kin);
        recursive::kinetic_gradient(&vel, &links)
    }

    /// `dH/dq = g + kinetic_gradient` (eq. 1c) from one kinematic pass.
    fn hamiltonian_gradient(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Vector<7> {
        let kin = recursive::kinematics(&self.prepared, q);
        let vel = recursive::velocities(&kin, q_dot);
        let links = recursive::link_inertias(&self.prepared, &kin);
        let comp = recursive::composite(&links);
        recursive::gravity(&kin, &comp) + recursive::kinetic_gradient(&vel, &links)
    }

    /// Gravitational potential `V(q)` (J), zero for all mass at base height.
    fn potential(&self, q: &Vector<7>) -> f64 {
        let kin = recursive::kinematics(&self.prepared, q);
        recursive::potential(&recursive::composite(&recursive::link_inertias(
            &self.prepared,
            &kin,
        )))
    }

    /// `dV/dq = g(q)`.
    fn potential_gradient(&self, q: &Vector<7>) -> Vector<7> {
        self.gravity(q)
    }

    fn input_matrix(&self, _q: &Vector<7>) -> Matrix<7, 7> {
        Matrix::<7, 7>::identity()
    }

    /// `z = (x_f, y_f)`: the flange position in the base x-y plane (m), Section 7.
    fn end_effector(&self, q: &Vector<7>) -> Vector<2> {
        let p = self.flange_position(q);
        Vector::<2>::new(p.x, p.y)
    }

    fn jacobian(&self, q: &Vector<7>) -> Matrix<2, 7> {
        self.flange_jacobian(q).fixed_rows::<2>(0).into_owned()
    }

    fn jacobian_dot(&self, q: &Vector<7>, q_dot: &Vector<7>) -> Matrix<2, 7> {
        self.flange_jacobian_dot(q, q_dot)
            .fixed_rows::<2>(0)
            .into_owned()
    }

    /// One pass of the recursive algorithms ([`PandaModel::dynamics`]) for every term.
    fn terms(&self, q: &Vector<7>, q_dot: &Vector<7>) -> ModelTerms<7, 2> {
        let d = self.dynamics(q, q_dot);
        ModelTerms {
            mass: d.mass,
            mass_dot: d.mass_dot,
            dh_dq: d.hamiltonian_gradient,
            dv_dq: d.gravity,
            z: Vector::<2>::new(d.flange_position.x, d.flange_position.y),
            jac: d.flange_jacobian.fixed_rows::<2>(0).into_owned(),
            jac_dot: d.flange_jacobian_dot.fixed_rows::<2>(0).into_owned(),
        }
    }

    /// Base, the seven joint origins and the flange, projected on the base x-y plane.
    fn outline(&self, q: &Vector<7>, out: &mut [[f64; 2]]) -> usize {
        let kin = recursive::kinematics(&self.prepared, q);
        let mut points = [[0.0; 2]; 9];
        for (i, p) in kin.pos.iter().enumerate() {
            points[i + 1] = [p.x, p.y];
        }
        points[8] = [kin.flange_pos.x, kin.flange_pos.y];
        let n = out.len().min(points.len());
        out[..n].copy_from_slice(&points[..n]);
        n
    }
}
