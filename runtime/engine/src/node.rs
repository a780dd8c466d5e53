//! One agent with its ends of the edges it belongs to and its leader term: everything that runs
//! on one agent's control period. The single-process simulator steps all nodes in one loop; an
//! agent process steps one node and moves its packets over shared memory. Both call the same
//! methods in the same order, so both compute the same floating-point results.
//!
//! Per step `k` at time `t`: [`Node::measure`], then [`Node::receive`] for every packet that
//! arrived, then [`Node::exchange`] (edge ends in edge-index order, then the leader term), then
//! [`Node::command`], then the plant or the robot moves.

use super::agent::{Agent, AgentFault, V2};
use coop_agents::potentials::{Quadratic, Scaled, ScaledProfile};
use coop_network::{
    Coupling, EndCounters, IdaEdgeSide, ReceiveStats, RpbcEdgeSide, Scattering, Side, WavePacket,
};
use coop_scenario::{EdgeSpec, Method, PotentialSpec, Scenario};

/// This node's end of one edge.
// Not boxed: a node steps every end every period, and the r-PBC side (its playout buffer and
// reconstruction state inline) is the common case. `repr(u8)`: the tag comes first and each
// side right after it, so an IDA-PBC end's bytes are one range from the end's start
// ([`End::used_bytes`]), whatever niche the compiler would have picked.
#[allow(clippy::large_enum_variant)]
#[repr(u8)]
pub enum EndSide {
    Rpbc(RpbcEdgeSide<2, Coupling<2>>),
    Ida(IdaEdgeSide<2, Coupling<2>>),
}

/// An edge end: which edge, which slot (0 = the lower id `a`, 1 = `b`), and the side object.
/// `repr(C)`, the indices first: with the side's tag and an IDA-PBC side right after them, the
/// bytes such an end uses are one range from its start ([`End::used_bytes`]).
#[repr(C)]
pub struct End {
    pub edge: usize,
    pub slot: usize,
    /// Index of the agent at the other end.
    pub peer: usize,
    pub side: EndSide,
}

/// What an edge end did this step.
#[derive(Clone, Copy, Debug, Default)]
pub struct EndTick {
    /// Contribution to the cooperative input: tau_jsi (r-PBC) or dVc/dz_i (IDA-PBC).
    pub coop: V2,
    /// Wave sent (r-PBC) or zero.
    pub wave: [f64; 2],
    /// Power into the channel at this port (W); zero for IDA-PBC.
    pub power_w: f64,
    /// Energy into the channel this step at this end's own period, `Ts P_in` (J); zero for
    /// IDA-PBC. A slower end adds it at its own steps only ([`crate::stats::RunStats::edge`]).
    pub energy_in_j: f64,
}

/// Why an edge end could not be built.
#[derive(Debug, thiserror::Error)]
#[error("edge {a} - {b}: {message}")]
pub struct EdgeBuildError {
    pub a: String,
    pub b: String,
    pub message: String,
}

/// The coupling potential of an edge.
pub fn coupling(spec: &EdgeSpec) -> Result<Coupling<2>, String> {
    Ok(match spec.potential {
        PotentialSpec::Quadratic => {
            Coupling::Quadratic(Quadratic::new(V2::new(spec.gain[0], spec.gain[1])))
        }
        PotentialSpec::Scaled { r, r_w } => Coupling::Scaled(Scaled {
            gain: spec.gain[0],
            profile: ScaledProfile::new(r, r_w).map_err(|e| e.to_string())?,
        }),
    })
}

impl End {
    /// The end of edge `edge` at agent `slot` (0 = `spec.a`, 1 = `spec.b`).
    pub fn new(edge: usize, slot: usize, scenario: &Scenario) -> Result<Self, EdgeBuildError> {
        let spec = &scenario.edges[edge];
        let fail = |message: String| EdgeBuildError {
            a: scenario.agents[spec.a].name.clone(),
            b: scenario.agents[spec.b].name.clone(),
            message,
        };
        let ids = [spec.a as u32, spec.b as u32];
        let (me, other) = (ids[slot], ids[1 - slot]);
        let potential = coupling(spec).map_err(fail)?;
        let z_star = V2::new(spec.z_star[0], spec.z_star[1]);
        let side = match scenario.method {
            Method::RPbc => {
                let b = scenario
                    .network
                    .impedance
                    .map_or(V2::new(spec.gain[0], spec.gain[1]), |b| V2::new(b[0], b[1]));
                let st = Scattering::new(b).map_err(|e| fail(e.to_string()))?;
                let lambda = scenario.agents[me as usize]
                    .rpbc
                    .as_ref()
                    .map_or(1.0, |r| r.lambda);
                let s = Side::of(me, other);
                let receiver = &scenario.network.receiver;
                // Each side at its own period; the network at the slower one's (a block of
                // `n` steps of the faster side per packet, energy-preserving, docs/algorithms.md 2.3).
                let every = [scenario.agents[spec.a].every, scenario.agents[spec.b].every];
                let own = every[slot];
                let steps_per_packet = (every[0].max(every[1]) / own) as u32;
                let side = RpbcEdgeSide::new(
                    s,
                    me,
                    edge as u32,
                    st,
                    potential,
                    s.r_star(lambda, &z_star),
                    scenario.period_s * own as f64,
                    receiver.reconstruction,
                )
                .map_err(|e| fail(e.to_string()))?;
                let side = if steps_per_packet > 1 {
                    side.with_rate_transition(steps_per_packet)
                        .map_err(|e| fail(e.to_string()))?
                } else {
                    side
                };
                EndSide::Rpbc(side.with_receiver_config(receiver))
            }
            Method::IdaPbc => EndSide::Ida(
                IdaEdgeSide::new(Side::of(me, other), me, edge as u32, potential, &z_star)
                    .map_err(|e| fail(e.to_string()))?,
            ),
        };
        Ok(Self {
            edge,
            slot,
            peer: other as usize,
            side,
        })
    }

    /// Bytes from this end's start that hold its fields and its side (what a step reads): an
    /// end is as large as its larger variant, the r-PBC side, so an IDA-PBC end's side fills
    /// about half of it, and a simulation of many agents prefetches only that part.
    pub fn used_bytes(&self) -> usize {
        let start = self as *const Self as usize;
        let end_of = |at: usize, bytes: usize| at + bytes - start;
        let side = match &self.side {
            EndSide::Rpbc(_) => return std::mem::size_of::<Self>(),
            EndSide::Ida(s) => end_of(s as *const _ as usize, std::mem::size_of_val(s)),
        };
        [
            side,
            end_of(&self.edge as *const _ as usize, 8),
            end_of(&self.slot as *const _ as usize, 8),
            end_of(&self.peer as *const _ as usize, 8),
        ]
        .into_iter()
        .max()
        .unwrap_or(side)
        .min(std::mem::size_of::<Self>())
    }

    #[inline]
    pub fn receive(&mut self, packet: &WavePacket) {
        match &mut self.side {
            EndSide::Rpbc(s) => s.receive(packet),
            EndSide::Ida(s) => s.receive(packet),
        }
    }

    pub fn stats(&self) -> &ReceiveStats {
        match &self.side {
            EndSide::Rpbc(s) => s.stats(),
            EndSide::Ida(s) => s.stats(),
        }
    }

    /// Everything this end counts, for the link ledger.
    pub fn counters(&self) -> EndCounters {
        match &self.side {
            EndSide::Rpbc(s) => s.counters(),
            EndSide::Ida(s) => s.counters(),
        }
    }

    /// One step with this agent's output `y`; returns the tick and the packet to send. Inlined
    /// into [`Node::exchange`], with the edge side's step: returned through memory and read
    /// back at once, the step's result stalled the loads (a sixth of a 1000-agent ring's
    /// profile in `End::step` and `Node::exchange`).
    #[inline]
    pub fn step(&mut self, k: u64, t_s: f64, y: &V2) -> (EndTick, Option<WavePacket>) {
        match &mut self.side {
            EndSide::Rpbc(side) => {
                let step = side.step(k, t_s, y);
                (
                    EndTick {
                        coop: step.tau,
                        wave: [step.s_out[0], step.s_out[1]],
                        power_w: step.power_in_w,
                        energy_in_j: step.energy_in_j,
                    },
                    step.packet,
                )
            }
            EndSide::Ida(side) => {
                let step = side.step(k, t_s, y);
                // The edge side returns the force -dV/de; the IDA-PBC law takes the gradient.
                (
                    EndTick {
                        coop: -step.force,
                        wave: [0.0; 2],
                        power_w: 0.0,
                        energy_in_j: 0.0,
                    },
                    Some(step.packet),
                )
            }
        }
    }
}

/// The leader term of an agent (eqs 24 and 30 with r*_i = lambda z*_i).
#[derive(Clone, Copy, Debug)]
pub struct Leader {
    pub b: V2,
    pub z_star: V2,
    pub lambda: f64,
}

/// One agent, its edge ends (in edge-index order) and its leader term.
pub struct Node {
    pub index: usize,
    pub agent: Box<dyn Agent>,
    pub ends: Vec<End>,
    pub leader: Option<Leader>,
    pub method: Method,
    /// Control periods per step of this agent (1: every step; 10: an Elisa-3 at 100 Hz
    /// beside a 1 kHz Panda). Between its steps the node holds everything (zero-order hold).
    pub every: u64,
    output: V2,
    coop: V2,
    /// Leader potential 1/2 |z - z*|_B^2 this step (IDA-PBC), J.
    pub leader_potential_j: f64,
    /// The most [`End::used_bytes`] of its ends: what a simulator prefetches of each.
    end_bytes: usize,
}

impl Node {
    /// The node of agent `index` in `scenario`, owning its ends of every edge it is on.
    pub fn new(
        index: usize,
        agent: Box<dyn Agent>,
        scenario: &Scenario,
    ) -> Result<Self, EdgeBuildError> {
        let edges: Vec<usize> = (0..scenario.edges.len())
            .filter(|&e| scenario.edges[e].a == index || scenario.edges[e].b == index)
            .collect();
        Self::on_edges(index, agent, scenario, &edges)
    }

    /// [`Node::new`] given the edges agent `index` is on, in increasing order (a simulator of
    /// many agents finds every agent's edges in one pass over the edges, not one per agent).
    pub fn on_edges(
        index: usize,
        agent: Box<dyn Agent>,
        scenario: &Scenario,
        edges: &[usize],
    ) -> Result<Self, EdgeBuildError> {
        let mut ends = Vec::with_capacity(edges.len());
        for &e in edges {
            let spec = &scenario.edges[e];
            if spec.a == index {
                ends.push(End::new(e, 0, scenario)?);
            } else if spec.b == index {
                ends.push(End::new(e, 1, scenario)?);
            }
        }
        let spec = &scenario.agents[index];
        let leader = spec.leader.as_ref().map(|l| Leader {
            b: V2::new(l.b[0], l.b[1]),
            z_star: V2::new(l.z_star[0], l.z_star[1]),
            lambda: spec.rpbc.as_ref().map_or(1.0, |r| r.lambda),
        });
        let end_bytes = ends.iter().map(End::used_bytes).max().unwrap_or(0);
        Ok(Self {
            index,
            agent,
            end_bytes,
            ends,
            leader,
            method: scenario.method,
            every: spec.every.max(1),
            output: V2::zeros(),
            coop: V2::zeros(),
            leader_potential_j: 0.0,
        })
    }

    /// Bytes of each of its ends a step reads, from the end's start ([`End::used_bytes`]).
    pub fn end_bytes(&self) -> usize {
        self.end_bytes
    }

    /// Whether control step `k` (of the scenario's period) is one of this agent's steps.
    pub fn acts_at(&self, k: u64) -> bool {
        k.is_multiple_of(self.every)
    }

    /// Step 1 at control step `k`: measure; returns the output sent to neighbours (r or z).
    /// Between the agent's own steps: the held output, nothing measured.
    pub fn measure(&mut self, k: u64) -> Result<V2, AgentFault> {
        if !self.acts_at(k) {
            return Ok(self.output);
        }
        self.output = self.agent.measure()?;
        self.coop = V2::zeros();
        Ok(self.output)
    }

    /// Step 2: a packet arrived for edge `edge`.
    pub fn receive(&mut self, edge: usize, packet: &WavePacket) {
        if let Some(end) = self.ends.iter_mut().find(|e| e.edge == edge) {
            end.receive(packet);
        }
    }

    /// The end of edge `edge`, if this node is on it.
    pub fn end_mut(&mut self, edge: usize) -> Option<&mut End> {
        self.ends.iter_mut().find(|e| e.edge == edge)
    }

    /// Step 3: every edge end in edge order, then the leader term. `on_end(end, tick, packet)` is
    /// called for each end (to send the packet and record the tick).
    pub fn exchange(
        &mut self,
        k: u64,
        t_s: f64,
        mut on_end: impl FnMut(&End, &EndTick, Option<&WavePacket>),
    ) {
        if !self.acts_at(k) {
            return;
        }
        // The edge ends count the agent's own steps.
        let k = k / self.every;
        let y = self.output;
        for end in self.ends.iter_mut() {
            let (tick, packet) = end.step(k, t_s, &y);
            self.coop += tick.coop;
            on_end(end, &tick, packet.as_ref());
        }
        self.leader_potential_j = 0.0;
        if let Some(l) = &self.leader {
            match self.method {
                Method::RPbc => self.coop += (l.z_star * l.lambda - y).component_mul(&l.b),
                Method::IdaPbc => {
                    let e = self.agent.z() - l.z_star;
                    self.coop += e.component_mul(&l.b);
                    self.leader_potential_j = 0.5 * e.dot(&e.component_mul(&l.b));
                }
            }
        }
    }

    /// Step 4 at control step `k`: compute and hold the input (on the agent's own steps).
    pub fn command(&mut self, k: u64, t_s: f64) -> Result<(), AgentFault> {
        if !self.acts_at(k) {
            return Ok(());
        }
        let coop = self.coop;
        self.agent.command(&coop, t_s)
    }

    pub fn output(&self) -> V2 {
        self.output
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn scenario(name: &str) -> Scenario {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(format!("{name}.toml"));
        coop_scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
    }

    /// An IDA-PBC end's used bytes hold its fields and its whole side, and are fewer than the
    /// end's (sized for the r-PBC side); an r-PBC end's are all of it.
    #[test]
    fn used_bytes_cover_the_fields_and_the_side() {
        let size = std::mem::size_of::<End>();
        let ida = End::new(0, 0, &scenario("paper-s1-ida-two-arms")).expect("end");
        let used = ida.used_bytes();
        let start = &ida as *const End as usize;
        let EndSide::Ida(side) = &ida.side else {
            panic!("an IDA-PBC scenario");
        };
        let side_end = side as *const _ as usize + std::mem::size_of_val(side) - start;
        assert!(
            side_end <= used && used < size,
            "{side_end} <= {used} < {size}"
        );
        for field in [&ida.edge as *const usize, &ida.slot, &ida.peer] {
            assert!(field as usize + 8 - start <= used);
        }
        let rpbc = End::new(0, 0, &scenario("paper-s2-rpbc-two-arms")).expect("end");
        assert_eq!(rpbc.used_bytes(), size);
    }
}
