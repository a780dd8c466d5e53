//! [`PandaLinks`]: a Panda drawn from its URDF. `/tf` gets a frame per link, named after the
//! agent and the URDF link (`<agent>/panda_link0` .. `<agent>/panda_link8`), chained
//! `world` -> `<agent>/base` (the arm's base in the cooperative plane) -> `panda_link0` -> ..
//! -> `panda_link8` (the flange), each transform the joint's origin times its rotation at the
//! step's q ([`coop_agents::models::panda::PandaModel::link_transforms`]). `/scene` draws each
//! link as primitives fixed in its own frame (a ball at its joint, a rod to the next joint), so
//! Foxglove moves them by `/tf` alone.

use super::topics::WORLD;
use coop_agents::models::panda::{PandaModel, PANDA_DOF, PANDA_LINKS};
use coop_agents::Vector;
use foxglove::messages::{
    Color, CylinderPrimitive, FrameTransform, Pose, Quaternion, SceneEntity, SpherePrimitive,
    Timestamp, Vector3,
};
use nalgebra::{Isometry3, UnitQuaternion};

/// Diameter of a link's rod and of a joint's ball (m): about the Panda's own castings.
const ROD_M: f64 = 0.08;
const JOINT_M: f64 = 0.11;
/// The flange: a disc 63 mm across (ISO 9409-1-A50) and 10 mm thick.
const FLANGE_DIAMETER_M: f64 = 0.063;
const FLANGE_THICKNESS_M: f64 = 0.01;
/// Rods shorter than this are not drawn (coincident joint origins, m).
const MIN_ROD_M: f64 = 1e-6;

/// One Panda agent's links, fixed before the run.
#[derive(Clone, Debug, PartialEq)]
pub struct PandaLinks {
    model: PandaModel,
    /// The arm's base in the cooperative plane (m): `world` -> `<agent>/base`.
    base: [f64; 2],
    /// Per link 0..=7: the next link's origin in its frame (m), the rod drawn along it.
    rods: [nalgebra::Vector3<f64>; PANDA_DOF + 1],
}

fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn vector(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn pose(iso: &Isometry3<f64>) -> Pose {
    Pose {
        position: Some(vector(&iso.translation.vector)),
        orientation: Some(quaternion(&iso.rotation)),
    }
}

impl PandaLinks {
    /// The links of `model` with its base at `base` (m) in the cooperative plane.
    pub fn new(model: PandaModel, base: [f64; 2]) -> Self {
        let at_zero = model.link_transforms(&Vector::<7>::zeros());
        // A joint's rotation is about its own origin: the next origin is fixed in the link.
        let rods = at_zero.map(|t| t.translation.vector);
        Self { model, base, rods }
    }

    /// The agent's base frame, child of `world`.
    pub fn base_frame(agent: &str) -> String {
        format!("{agent}/base")
    }

    /// The frame of link `i` (0..=8) of agent `agent`, e.g. `arm/panda_link3`.
    pub fn link_frame(agent: &str, i: usize) -> String {
        format!("{agent}/{}", PANDA_LINKS[i])
    }

    /// Whether `q` is a configuration to draw: seven finite angles (rad).
    pub fn drawable(q: &[f64]) -> bool {
        q.len() == PANDA_DOF && q.iter().all(|x| x.is_finite())
    }

    /// The frames at configuration `q` (rad), parents first; none unless it is
    /// [`Self::drawable`].
    pub fn transforms(&self, agent: &str, q: &[f64], ts: Timestamp, out: &mut Vec<FrameTransform>) {
        if !Self::drawable(q) {
            return;
        }
        let tf = |parent: String, child: String, iso: &Isometry3<f64>| FrameTransform {
            timestamp: Some(ts),
            parent_frame_id: parent,
            child_frame_id: child,
            translation: Some(vector(&iso.translation.vector)),
            rotation: Some(quaternion(&iso.rotation)),
        };
        let base = Isometry3::translation(self.base[0], self.base[1], 0.0);
        out.push(tf(WORLD.to_string(), Self::base_frame(agent), &base));
        out.push(tf(
            Self::base_frame(agent),
            Self::link_frame(agent, 0),
            &Isometry3::identity(),
        ));
        let links = self
            .model
            .link_transforms(&Vector::<7>::from_column_slice(q));
        for (i, t) in links.iter().enumerate() {
            out.push(tf(
                Self::link_frame(agent, i),
                Self::link_frame(agent, i + 1),
                t,
            ));
        }
    }

    /// An entity per link (`agent/<agent>/panda_linkI`) in its link frame: a ball at the joint
    /// and a rod to the next joint; the flange as a disc.
    pub fn entities(&self, agent: &str, ts: Timestamp, c: Color, out: &mut Vec<SceneEntity>) {
        for i in 0..PANDA_LINKS.len() {
            let mut e = SceneEntity {
                timestamp: Some(ts),
                frame_id: Self::link_frame(agent, i),
                id: format!("agent/{}", Self::link_frame(agent, i)),
                ..SceneEntity::default()
            };
            if i == PANDA_DOF + 1 {
                e.cylinders.push(CylinderPrimitive {
                    pose: Some(pose(&Isometry3::identity())),
                    size: Some(Vector3 {
                        x: FLANGE_DIAMETER_M,
                        y: FLANGE_DIAMETER_M,
                        z: FLANGE_THICKNESS_M,
                    }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(c),
                });
                out.push(e);
                continue;
            }
            e.spheres.push(SpherePrimitive {
                pose: Some(pose(&Isometry3::identity())),
                size: Some(Vector3 {
                    x: JOINT_M,
                    y: JOINT_M,
                    z: JOINT_M,
                }),
                color: Some(c),
            });
            let d = self.rods[i];
            let len = d.norm();
            if len > MIN_ROD_M {
                // A cylinder's axis is its z: turn z onto the rod (half a turn about x when the
                // rod points down z, where the shortest rotation is not unique).
                let turn = UnitQuaternion::rotation_between(&nalgebra::Vector3::z(), &d)
                    .unwrap_or_else(|| {
                        UnitQuaternion::from_axis_angle(
                            &nalgebra::Vector3::x_axis(),
                            std::f64::consts::PI,
                        )
                    });
                let mid = Isometry3::from_parts((d * 0.5).into(), turn);
                e.cylinders.push(CylinderPrimitive {
                    pose: Some(pose(&mid)),
                    size: Some(Vector3 {
                        x: ROD_M,
                        y: ROD_M,
                        z: len,
                    }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(c),
                });
            }
            out.push(e);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn iso(t: &FrameTransform) -> Isometry3<f64> {
        let (p, r) = (t.translation.unwrap(), t.rotation.unwrap());
        Isometry3::from_parts(
            nalgebra::Translation3::new(p.x, p.y, p.z),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
        )
    }

    #[test]
    fn the_link_frames_chain_from_world_to_the_flange() {
        let base = [-0.55, 0.1];
        for model in [PandaModel::bundled(), PandaModel::gaz_identified()] {
            let links = PandaLinks::new(model.clone(), base);
            let q = [0.3, -0.7, 0.2, -2.1, 0.4, 1.6, 0.9];
            let mut tfs = Vec::new();
            links.transforms("arm", &q, Timestamp::new(0, 0), &mut tfs);
            assert_eq!(tfs.len(), PANDA_LINKS.len() + 1);
            // Walk the chain from the flange back to world through the parents.
            let by_child: HashMap<&str, &FrameTransform> =
                tfs.iter().map(|t| (t.child_frame_id.as_str(), t)).collect();
            let mut frame = "arm/panda_link8";
            let mut pose = Isometry3::identity();
            while frame != WORLD {
                let t = by_child[frame];
                pose = iso(t) * pose;
                frame = t.parent_frame_id.as_str();
            }
            let want = Isometry3::translation(base[0], base[1], 0.0)
                * model.flange_pose(&Vector::<7>::from_column_slice(&q));
            let dp = (pose.translation.vector - want.translation.vector).norm();
            let dr = pose.rotation.angle_to(&want.rotation);
            assert!(dp < 1e-9 && dr < 1e-9, "{dp} m, {dr} rad");
        }
    }

    #[test]
    fn every_entity_hangs_in_a_published_frame() {
        let links = PandaLinks::new(PandaModel::bundled(), [0.0, 0.0]);
        let mut tfs = Vec::new();
        links.transforms("arm", &[0.0; 7], Timestamp::new(0, 0), &mut tfs);
        let mut entities = Vec::new();
        links.entities("arm", Timestamp::new(0, 0), Color::default(), &mut entities);
        assert_eq!(entities.len(), PANDA_LINKS.len());
        for e in &entities {
            assert!(
                tfs.iter().any(|t| t.child_frame_id == e.frame_id),
                "{} in {}",
                e.id,
                e.frame_id
            );
            assert!(!e.spheres.is_empty() || !e.cylinders.is_empty(), "{}", e.id);
        }
        // A rod reaches the next joint: link 0's is 0.333 m up to joint 1.
        let rod = &entities[0].cylinders[0];
        assert!((rod.size.unwrap().z - 0.333).abs() < 1e-9);
    }

    #[test]
    fn no_frames_for_a_bad_configuration() {
        let links = PandaLinks::new(PandaModel::bundled(), [0.0, 0.0]);
        let mut tfs = Vec::new();
        links.transforms("arm", &[0.0; 3], Timestamp::new(0, 0), &mut tfs);
        links.transforms("arm", &[f64::NAN; 7], Timestamp::new(0, 0), &mut tfs);
        assert!(tfs.is_empty());
    }
}
