//! The scenario's simulated network in this process: for each edge the two directed
//! [`Link`]s `coop sim` builds (delay and loss models, seeded), behind [`AgentLinks`].

use coop_engine::SimError;
use coop_network::{Link, WavePacket};
use coop_scenario::Scenario;

use crate::control::AgentLinks;

/// `links[e][slot]` carries the packets sent by end `slot` of edge `e`.
pub struct SimulatedNetwork {
    links: Vec<[Link; 2]>,
}

impl SimulatedNetwork {
    /// Every edge's links as `coop sim` builds them from `scenario`.
    pub fn of(scenario: &Scenario) -> Result<Self, SimError> {
        Ok(Self {
            links: coop_engine::links(scenario)?,
        })
    }

    /// The two directed links of edge `edge` (`[a -> b, b -> a]`), e.g. for their statistics.
    pub fn edge(&self, edge: usize) -> &[Link; 2] {
        &self.links[edge]
    }
}

impl AgentLinks for SimulatedNetwork {
    fn deliver_due(
        &mut self,
        edge: usize,
        slot: usize,
        t_s: f64,
        deliver: &mut dyn FnMut(&WavePacket),
    ) {
        self.links[edge][1 - slot].deliver_due(t_s, deliver);
    }

    fn send(&mut self, edge: usize, slot: usize, packet: &WavePacket, t_s: f64) {
        self.links[edge][slot].send(packet, t_s);
    }
}
