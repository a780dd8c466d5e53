//! Building the seven-joint chain from a URDF (set-up only; allocates).
//!
//! Fixed joints are welded, and prismatic joints (the Franka Hand's fingers) are locked at zero
//! opening, the same reduction as Pinocchio's `buildReducedModel` at the neutral configuration:
//! every body downstream of a locked joint is merged into the inertia of the moving link it
//! hangs from. The base (`panda_link0` and anything welded to it) carries no dynamics.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::chain::{ChainJoint, PandaChain, RigidBodyInertia, PANDA_DOF};
use super::error::PandaModelError;

/// Which URDF links define the flange and end-effector frames.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UrdfFrames {
    /// Link whose frame is the flange (default `panda_link8`).
    pub flange_link: String,
    /// Link whose frame is the end effector (default `panda_hand_tcp`); when the URDF has no such
    /// link, the end effector is the flange.
    pub end_effector_link: String,
}

impl Default for UrdfFrames {
    fn default() -> Self {
        UrdfFrames {
            flange_link: "panda_link8".to_owned(),
            end_effector_link: "panda_hand_tcp".to_owned(),
        }
    }
}

/// Reads and reduces a URDF file.
pub fn chain_from_urdf_file(
    path: &Path,
    frames: &UrdfFrames,
) -> Result<PandaChain, PandaModelError> {
    let xml = std::fs::read_to_string(path).map_err(|source| PandaModelError::Io {
        path: path.to_owned(),
        source,
    })?;
    chain_from_urdf_str(&xml, &path.display().to_string(), frames)
}

/// Reduces a URDF given as text; `source_name` names it in errors.
pub fn chain_from_urdf_str(
    xml: &str,
    source_name: &str,
    frames: &UrdfFrames,
) -> Result<PandaChain, PandaModelError> {
    let robot = urdf_rs::read_from_string(xml).map_err(|e| PandaModelError::Urdf {
        source_name: source_name.to_owned(),
        detail: e.to_string(),
    })?;
    reduce(&robot, frames)
}

/// Where a link sits: on which moving body (`None` = the fixed base) and at which pose in it.
type Placement = (Option<usize>, Isometry3<f64>);

fn reduce(robot: &urdf_rs::Robot, frames: &UrdfFrames) -> Result<PandaChain, PandaModelError> {
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    let mut is_child: HashMap<&str, bool> = HashMap::new();
    for joint in &robot.joints {
        for (role, name) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !links.contains_key(name.as_str()) {
                return Err(PandaModelError::UnknownLink {
                    joint: joint.name.clone(),
                    role,
                    link: name.clone(),
                });
            }
        }
        children
            .entry(joint.parent.link.as_str())
            .or_default()
            .push(joint);
        is_child.insert(joint.child.link.as_str(), true);
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !is_child.contains_key(n))
        .collect();
    if roots.len() != 1 {
        return Err(PandaModelError::RootCount { count: roots.len() });
    }

    let mut joints: Vec<(Isometry3<f64>, Unit<Vector3<f64>>)> = Vec::new();
    let mut bodies: Vec<RigidBodyInertia> = Vec::new();
    let mut placements: HashMap<&str, Placement> = HashMap::new();
    let mut stack: Vec<(&str, Placement)> = vec![(roots[0], (None, Isometry3::identity()))];
    while let Some((link_name, (body, pose))) = stack.pop() {
        if placements.insert(link_name, (body, pose)).is_some() {
            return Err(PandaModelError::ChainShape {
                detail: format!("link {link_name:?} is reached twice (the URDF is not a tree)"),
            });
        }
        let link = links[link_name];
        if let Some(b) = body {
            let inertia = link_inertia(link)?.transformed(&pose);
            bodies[b] = bodies[b].merged(&inertia);
        }
        for joint in children.get(link_name).map(Vec::as_slice).unwrap_or(&[]) {
            let origin = pose * isometry(&joint.origin, "joint", &joint.name, "origin")?;
            match joint.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let expected_parent = joints.len().checked_sub(1);
                    if body != expected_parent {
                        return Err(PandaModelError::ChainShape {
                            detail: format!(
                                "revolute joint {:?} branches off link {:?}; the moving joints \
                                 must form one serial chain",
                                joint.name, link_name
                            ),
                        });
                    }
                    let axis = Vector3::from(joint.axis.xyz.0);
                    let norm = axis.norm();
                    if !(norm.is_finite() && norm > 1e-12) {
                        return Err(PandaModelError::BadValue {
                            element: "joint",
                            name: joint.name.clone(),
                            field: "axis.xyz",
                            value: norm,
                            why: "axis must have a finite, non-zero length",
                        });
                    }
                    joints.push((origin, Unit::new_normalize(axis)));
                    bodies.push(RigidBodyInertia::ZERO);
                    stack.push((
                        joint.child.link.as_str(),
                        (Some(joints.len() - 1), Isometry3::identity()),
                    ));
                }
                // Locked at zero displacement: the finger joints of the hand.
                urdf_rs::JointType::Fixed | urdf_rs::JointType::Prismatic => {
                    stack.push((joint.child.link.as_str(), (body, origin)));
                }
                ref other => {
                    return Err(PandaModelError::UnsupportedJoint {
                        joint: joint.name.clone(),
                        joint_type: format!("{other:?}").to_lowercase(),
                    })
                }
            }
        }
    }
    if joints.len() != PANDA_DOF {
        return Err(PandaModelError::ChainShape {
            detail: format!(
                "found {} revolute joints, the Panda model needs {PANDA_DOF}",
                joints.len()
            ),
        });
    }

    let frame_on_last =
        |link: &str, frame: &'static str| -> Result<Isometry3<f64>, PandaModelError> {
            match placements.get(link) {
                None => Err(PandaModelError::MissingFrame {
                    link: link.to_owned(),
                    frame,
                }),
                Some((Some(b), pose)) if *b == PANDA_DOF - 1 => Ok(*pose),
                Some(_) => Err(PandaModelError::FrameNotOnLastLink {
                    link: link.to_owned(),
                    frame,
                }),
            }
        };
    let flange = frame_on_last(&frames.flange_link, "flange")?;
    let end_effector = if placements.contains_key(frames.end_effector_link.as_str()) {
        frame_on_last(&frames.end_effector_link, "end-effector")?
    } else {
        flange
    };

    let mut chain_joints = [ChainJoint {
        origin: Isometry3::identity(),
        axis: Vector3::z_axis(),
        body: RigidBodyInertia::ZERO,
    }; PANDA_DOF];
    for (i, joint) in chain_joints.iter_mut().enumerate() {
        *joint = ChainJoint {
            origin: joints[i].0,
            axis: joints[i].1,
            body: bodies[i],
        };
    }
    Ok(PandaChain {
        joints: chain_joints,
        flange,
        end_effector,
    })
}

fn isometry(
    pose: &urdf_rs::Pose,
    element: &'static str,
    name: &str,
    field: &'static str,
) -> Result<Isometry3<f64>, PandaModelError> {
    for v in pose.xyz.0.iter().chain(pose.rpy.0.iter()) {
        if !v.is_finite() {
            return Err(PandaModelError::BadValue {
                element,
                name: name.to_owned(),
                field,
                value: *v,
                why: "must be finite",
            });
        }
    }
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), the same as nalgebra's Euler constructor.
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    ))
}

fn link_inertia(link: &urdf_rs::Link) -> Result<RigidBodyInertia, PandaModelError> {
    let inertial = &link.inertial;
    let bad = |field: &'static str, value: f64, why: &'static str| PandaModelError::BadValue {
        element: "link",
        name: link.name.clone(),
        field,
        value,
        why,
    };
    let m = inertial.mass.value;
    if !(m.is_finite() && m >= 0.0) {
        return Err(bad("inertial.mass", m, "mass must be finite and >= 0"));
    }
    let i = &inertial.inertia;
    for (field, v) in [
        ("inertial.inertia.ixx", i.ixx),
        ("inertial.inertia.ixy", i.ixy),
        ("inertial.inertia.ixz", i.ixz),
        ("inertial.inertia.iyy", i.iyy),
        ("inertial.inertia.iyz", i.iyz),
        ("inertial.inertia.izz", i.izz),
    ] {
        if !v.is_finite() {
            return Err(bad(field, v, "must be finite"));
        }
    }
    for (field, v) in [
        ("inertial.inertia.ixx", i.ixx),
        ("inertial.inertia.iyy", i.iyy),
        ("inertial.inertia.izz", i.izz),
    ] {
        if v < 0.0 {
            return Err(bad(field, v, "principal moment must be >= 0"));
        }
    }
    let frame = isometry(&inertial.origin, "link", &link.name, "inertial.origin")?;
    let local = RigidBodyInertia {
        mass: m,
        com: Vector3::zeros(),
        inertia_com: Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        ),
    };
    Ok(local.transformed(&frame))
}
