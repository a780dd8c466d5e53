//! [`SceneBuilder`]: a [`Frame`] as Foxglove's well-known scene messages.
//!
//! The cooperative plane is the fixed frame `world` at height 0 (x, y in m). Agents: an outline
//! (planar arms, UAV) as a line strip with a ball per joint, a point mass as a ball, an Elisa-3
//! as a disc of its size, a Panda by its URDF links in 3-D ([`PandaLinks`]); each with its name.
//! Edges: a thin line between their agents' z. The consensus point (the mean of every agent's z)
//! as a grey ball, each leader's reference z*_i as a cube in its colour. `/tf`: a frame per agent
//! at its z, one at the consensus point, and a Panda's link frames.

use super::frame::{Event, Frame, Level};
use super::layout::{AgentShape, Layout};
use super::panda::PandaLinks;
use super::topics::WORLD;
use foxglove::messages::{
    line_primitive, log, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms,
    LinePrimitive, Log, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    TextPrimitive, Timestamp, Vector3,
};

/// Diameter of a joint's ball (m).
const JOINT_M: f64 = 0.03;
/// Diameter of a point mass's ball (m).
const BALL_M: f64 = 0.06;
/// An Elisa-3: 50 mm across, 30 mm high.
const ELISA3_DIAMETER_M: f64 = 0.05;
const ELISA3_HEIGHT_M: f64 = 0.03;
/// Link line width (m) and an edge's (m).
const LINK_WIDTH_M: f64 = 0.015;
const EDGE_WIDTH_M: f64 = 0.004;
/// Side of a reference's cube (m).
const REFERENCE_M: f64 = 0.04;

/// Builds the scene messages of a layout.
#[derive(Clone, Debug)]
pub struct SceneBuilder {
    layout: Layout,
}

/// Sample time (s) plus an epoch offset (ns) as a Foxglove timestamp.
pub fn timestamp(t_s: f64, epoch_ns: u64) -> Timestamp {
    let ns = epoch_ns.saturating_add(if t_s.is_finite() && t_s > 0.0 {
        (t_s * 1e9).round() as u64
    } else {
        0
    });
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn point(p: [f64; 2]) -> Point3 {
    Point3 {
        x: p[0],
        y: p[1],
        z: 0.0,
    }
}

fn pose(p: [f64; 2]) -> Pose {
    Pose {
        position: Some(Vector3 {
            x: p[0],
            y: p[1],
            z: 0.0,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

fn color(rgb: [f64; 3], a: f64) -> Color {
    Color {
        r: rgb[0],
        g: rgb[1],
        b: rgb[2],
        a,
    }
}

fn size(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

/// The first two entries of z (the cooperative plane), NaN when missing.
fn planar(z: &[f64]) -> [f64; 2] {
    [
        z.first().copied().unwrap_or(f64::NAN),
        z.get(1).copied().unwrap_or(f64::NAN),
    ]
}

impl SceneBuilder {
    pub fn new(layout: Layout) -> Self {
        Self { layout }
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The consensus point: the mean of the present agents' z (m).
    pub fn consensus(frame: &Frame) -> Option<[f64; 2]> {
        let present: Vec<[f64; 2]> = frame
            .agents
            .iter()
            .filter(|a| a.present)
            .map(|a| planar(&a.z))
            .collect();
        if present.is_empty() {
            return None;
        }
        let n = present.len() as f64;
        Some([
            present.iter().map(|p| p[0]).sum::<f64>() / n,
            present.iter().map(|p| p[1]).sum::<f64>() / n,
        ])
    }

    fn entity(id: String, ts: Timestamp) -> SceneEntity {
        SceneEntity {
            timestamp: Some(ts),
            frame_id: WORLD.to_string(),
            id,
            ..SceneEntity::default()
        }
    }

    /// Every entity of the frame; entities of absent agents are left as they were.
    pub fn scene(&self, frame: &Frame, ts: Timestamp) -> SceneUpdate {
        let mut entities = Vec::with_capacity(self.layout.agents.len() * 2 + 2);
        let mut links = Vec::new();
        for (la, a) in self.layout.agents.iter().zip(&frame.agents) {
            if !a.present {
                continue;
            }
            let z = planar(&a.z);
            let mut e = Self::entity(format!("agent/{}", la.name), ts);
            let c = color(la.rgb, 1.0);
            // A Panda with a configuration to draw: its links, each in its own frame.
            let panda = match (la.shape, &la.panda) {
                (AgentShape::Panda, Some(p)) if PandaLinks::drawable(&a.q) => Some(p),
                _ => None,
            };
            if let Some(p) = panda {
                p.entities(&la.name, ts, c, &mut links);
            }
            match la.shape {
                _ if panda.is_some() => {}
                AgentShape::Lines | AgentShape::Panda if a.outline.len() >= 2 => {
                    e.lines.push(LinePrimitive {
                        r#type: line_primitive::Type::LineStrip as i32,
                        pose: Some(pose([0.0, 0.0])),
                        thickness: LINK_WIDTH_M,
                        scale_invariant: false,
                        points: a.outline.iter().map(|p| point(*p)).collect(),
                        color: Some(c),
                        ..LinePrimitive::default()
                    });
                    for p in &a.outline {
                        e.spheres.push(SpherePrimitive {
                            pose: Some(pose(*p)),
                            size: Some(size(JOINT_M, JOINT_M, JOINT_M)),
                            color: Some(c),
                        });
                    }
                }
                AgentShape::Elisa3 => e.cylinders.push(CylinderPrimitive {
                    pose: Some(pose(z)),
                    size: Some(size(ELISA3_DIAMETER_M, ELISA3_DIAMETER_M, ELISA3_HEIGHT_M)),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(c),
                }),
                AgentShape::Ball | AgentShape::Lines | AgentShape::Panda => {
                    e.spheres.push(SpherePrimitive {
                        pose: Some(pose(z)),
                        size: Some(size(BALL_M, BALL_M, BALL_M)),
                        color: Some(c),
                    })
                }
            }
            e.texts.push(TextPrimitive {
                pose: Some(pose([z[0], z[1] + 0.05])),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Some(c),
                text: la.name.clone(),
            });
            entities.push(e);
            if let Some(r) = la.reference {
                let mut e = Self::entity(format!("reference/{}", la.name), ts);
                e.cubes.push(CubePrimitive {
                    pose: Some(pose(r)),
                    size: Some(size(REFERENCE_M, REFERENCE_M, REFERENCE_M)),
                    color: Some(color(la.rgb, 0.5)),
                });
                entities.push(e);
            }
        }
        for &(a, b) in &self.layout.edges {
            let (sa, sb) = (&frame.agents[a], &frame.agents[b]);
            if !(sa.present && sb.present) {
                continue;
            }
            let mut ent = Self::entity(
                format!(
                    "edge/{}-{}",
                    self.layout.agents[a].name, self.layout.agents[b].name
                ),
                ts,
            );
            ent.lines.push(LinePrimitive {
                r#type: line_primitive::Type::LineStrip as i32,
                pose: Some(pose([0.0, 0.0])),
                thickness: EDGE_WIDTH_M,
                points: vec![point(planar(&sa.z)), point(planar(&sb.z))],
                color: Some(color([0.5, 0.5, 0.5], 0.8)),
                ..LinePrimitive::default()
            });
            entities.push(ent);
        }
        if let Some(c) = Self::consensus(frame) {
            let mut e = Self::entity("consensus".to_string(), ts);
            e.spheres.push(SpherePrimitive {
                pose: Some(pose(c)),
                size: Some(size(0.03, 0.03, 0.03)),
                color: Some(color([0.3, 0.3, 0.3], 0.9)),
            });
            entities.push(e);
        }
        entities.append(&mut links);
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    /// A frame per present agent at its z (named as the agent), and `consensus`.
    pub fn transforms(&self, frame: &Frame, ts: Timestamp) -> FrameTransforms {
        let tf = |child: &str, p: [f64; 2]| FrameTransform {
            timestamp: Some(ts),
            parent_frame_id: WORLD.to_string(),
            child_frame_id: child.to_string(),
            translation: Some(size(p[0], p[1], 0.0)),
            rotation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }),
        };
        let mut transforms: Vec<FrameTransform> = self
            .layout
            .agents
            .iter()
            .zip(&frame.agents)
            .filter(|(_, a)| a.present)
            .map(|(la, a)| tf(&la.name, planar(&a.z)))
            .collect();
        if let Some(c) = Self::consensus(frame) {
            transforms.push(tf("consensus", c));
        }
        for (la, a) in self.layout.agents.iter().zip(&frame.agents) {
            if let (true, Some(p)) = (a.present, &la.panda) {
                p.transforms(&la.name, &a.q, ts, &mut transforms);
            }
        }
        FrameTransforms { transforms }
    }

    /// An event as a `foxglove.Log`.
    pub fn log(event: &Event, ts: Timestamp) -> Log {
        Log {
            timestamp: Some(ts),
            level: match event.level {
                Level::Info => log::Level::Info,
                Level::Warning => log::Level::Warning,
                Level::Error => log::Level::Error,
            } as i32,
            message: event.what.clone(),
            name: event.process.clone(),
            file: String::new(),
            line: 0,
        }
    }
}
