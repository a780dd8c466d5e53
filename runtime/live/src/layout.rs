//! [`Layout`]: what the scene draws for a scenario, fixed before the run.

use super::panda::PandaLinks;
use coop_engine::build::{panda_model, PandaVariant};
use coop_scenario::{BackendSpec, ModelSpec, Scenario};

/// How an agent is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AgentShape {
    /// Its outline (base, joints, tip) as a line strip with a ball per joint: planar arms, the
    /// UAV.
    Lines,
    /// Its URDF links in their 3-D frames ([`PandaLinks`]): the Panda.
    Panda,
    /// A ball at z: a point mass.
    Ball,
    /// A disc of the robot's size at z: an Elisa-3.
    Elisa3,
}

/// One agent of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct LayoutAgent {
    pub name: String,
    pub shape: AgentShape,
    /// Its leader reference z*_i (m), when it is a leader.
    pub reference: Option<[f64; 2]>,
    /// Colour, red, green, blue in 0..1.
    pub rgb: [f64; 3],
    /// A Panda's links ([`AgentShape::Panda`]).
    pub panda: Option<PandaLinks>,
}

/// The scenario's agents and edges as the scene shows them.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub scenario: String,
    pub agents: Vec<LayoutAgent>,
    /// Edges as agent indices (a, b).
    pub edges: Vec<(usize, usize)>,
}

/// Distinct colours for the agents, in turn.
const PALETTE: [[f64; 3]; 8] = [
    [0.12, 0.47, 0.71],
    [1.00, 0.50, 0.05],
    [0.17, 0.63, 0.17],
    [0.84, 0.15, 0.16],
    [0.58, 0.40, 0.74],
    [0.55, 0.34, 0.29],
    [0.89, 0.47, 0.76],
    [0.09, 0.75, 0.81],
];

impl Layout {
    pub fn of(scenario: &Scenario) -> Self {
        let agents = scenario
            .agents
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let panda = match (&a.model, PandaVariant::of(&a.model)) {
                    (ModelSpec::Panda { base, .. }, Some(variant)) => {
                        Some(PandaLinks::new(panda_model(variant), *base))
                    }
                    _ => None,
                };
                LayoutAgent {
                    name: a.name.clone(),
                    shape: match (&a.backend, &a.model) {
                        (BackendSpec::Elisa3 { .. }, _) => AgentShape::Elisa3,
                        (_, ModelSpec::PointMass { .. }) => AgentShape::Ball,
                        (_, ModelSpec::Panda { .. }) => AgentShape::Panda,
                        _ => AgentShape::Lines,
                    },
                    reference: a.leader.as_ref().map(|l| l.z_star),
                    rgb: PALETTE[i % PALETTE.len()],
                    panda,
                }
            })
            .collect();
        Self {
            scenario: scenario.name.clone(),
            agents,
            edges: scenario.edges.iter().map(|e| (e.a, e.b)).collect(),
        }
    }

    /// Directed link `index`'s (from, to) agent indices (edge e's a -> b is 2 e, b -> a 2 e + 1).
    pub fn link(&self, index: usize) -> (usize, usize) {
        let (a, b) = self.edges[index / 2];
        if index % 2 == 0 {
            (a, b)
        } else {
            (b, a)
        }
    }
}
