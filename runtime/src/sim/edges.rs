//! The edges of a simulated network: both sides of each edge (scattering for r-PBC, plain
//! coordinates for IDA-PBC), the two directed links between them, and the channel ledger.

use super::agent::V2;
use crate::scenario::{EdgeSpec, Method, PotentialSpec, Scenario};
use coop_agents::potentials::{EdgePotential, Quadratic, Scaled, ScaledProfile};
use coop_network::{
    ChannelLedger, Coupling, IdaEdgeSide, Link, ReconstructionKind, RpbcEdgeSide, Scattering, Side,
    WavePacket,
};

/// One end of an edge, by method.
enum Ends {
    Rpbc([RpbcEdgeSide<2, Coupling<2>>; 2]),
    Ida([IdaEdgeSide<2, Coupling<2>>; 2]),
}

/// What an edge reports for one step.
#[derive(Clone, Copy, Debug, Default)]
pub struct EdgeTick {
    /// Cooperative contribution to each end's input: tau_jsi (r-PBC) or dVc/dz (IDA-PBC).
    pub coop: [V2; 2],
    pub wave: [[f64; 2]; 2],
    pub power_w: [f64; 2],
    /// Edge potential V(e) at the coordinates in use (IDA-PBC), J.
    pub potential_j: f64,
}

/// A simulated edge between agents `a < b`.
pub struct SimEdge {
    pub spec: EdgeSpec,
    ends: Ends,
    /// `links[0]`: a -> b, `links[1]`: b -> a.
    links: [Link; 2],
    pub ledger: ChannelLedger,
    potential: Coupling<2>,
}

/// Why an edge could not be built.
#[derive(Debug, thiserror::Error)]
#[error("edge {a} - {b}: {message}")]
pub struct EdgeBuildError {
    pub a: String,
    pub b: String,
    pub message: String,
}

impl SimEdge {
    pub fn new(index: usize, spec: &EdgeSpec, scenario: &Scenario) -> Result<Self, EdgeBuildError> {
        let fail = |message: String| EdgeBuildError {
            a: scenario.agents[spec.a].name.clone(),
            b: scenario.agents[spec.b].name.clone(),
            message,
        };
        let gain = V2::new(spec.gain[0], spec.gain[1]);
        let potential = match spec.potential {
            PotentialSpec::Quadratic => Coupling::Quadratic(Quadratic::new(gain)),
            PotentialSpec::Scaled { r, r_w } => Coupling::Scaled(Scaled {
                gain: spec.gain[0],
                profile: ScaledProfile::new(r, r_w).map_err(|e| fail(e.to_string()))?,
            }),
        };
        let z_star = V2::new(spec.z_star[0], spec.z_star[1]);
        let ids = [spec.a as u32, spec.b as u32];
        let ts = scenario.period_s;
        let ends = match scenario.method {
            Method::RPbc => {
                let b = scenario
                    .network
                    .impedance
                    .map_or(gain, |b| V2::new(b[0], b[1]));
                let st = Scattering::new(b).map_err(|e| fail(e.to_string()))?;
                let side = |me: usize| -> Result<RpbcEdgeSide<2, Coupling<2>>, EdgeBuildError> {
                    let other = 1 - me;
                    let lambda = scenario.agents[ids[me] as usize]
                        .rpbc
                        .as_ref()
                        .map_or(1.0, |r| r.lambda);
                    let s = Side::of(ids[me], ids[other]);
                    RpbcEdgeSide::new(
                        s,
                        ids[me],
                        index as u32,
                        st,
                        potential,
                        s.r_star(lambda, &z_star),
                        ts,
                        ReconstructionKind::default(),
                    )
                    .map_err(|e| fail(e.to_string()))
                };
                Ends::Rpbc([side(0)?, side(1)?])
            }
            Method::IdaPbc => {
                let side = |me: usize| {
                    IdaEdgeSide::new(
                        Side::of(ids[me], ids[1 - me]),
                        ids[me],
                        index as u32,
                        potential,
                        &z_star,
                    )
                    .map_err(|e| fail(e.to_string()))
                };
                Ends::Ida([side(0)?, side(1)?])
            }
        };
        Ok(Self {
            spec: spec.clone(),
            ends,
            links: [Link::one_period(ts), Link::one_period(ts)],
            ledger: ChannelLedger::new(),
            potential,
        })
    }

    /// One step at sample `k`, time `t_s`, with the two ends' outputs `y = [y_a, y_b]`.
    pub fn step(&mut self, k: u64, t_s: f64, ts_s: f64, y: [V2; 2]) -> EdgeTick {
        let mut tick = EdgeTick::default();
        let mut outgoing: [Option<WavePacket>; 2] = [None, None];
        match &mut self.ends {
            Ends::Rpbc(sides) => {
                for me in 0..2 {
                    // links[1 - me] carries packets towards `me`.
                    let side = &mut sides[me];
                    self.links[1 - me].deliver_due(t_s, |p| side.receive(p));
                    let step = side.step(k, t_s, &y[me]);
                    tick.coop[me] = step.tau;
                    tick.wave[me] = [step.s_out[0], step.s_out[1]];
                    tick.power_w[me] = step.power_in_w;
                    outgoing[me] = step.packet;
                }
                self.ledger.record(ts_s, tick.power_w[0] + tick.power_w[1]);
            }
            Ends::Ida(sides) => {
                for me in 0..2 {
                    let side = &mut sides[me];
                    self.links[1 - me].deliver_due(t_s, |p| side.receive(p));
                    let step = side.step(k, t_s, &y[me]);
                    // The force is -dV/de; the law takes the gradient dVc/dz_i.
                    tick.coop[me] = -step.force;
                    outgoing[me] = Some(step.packet);
                }
                let e = y[0] - y[1] + V2::new(self.spec.z_star[0], self.spec.z_star[1]);
                tick.potential_j = self.potential.value(&e);
            }
        }
        for (me, packet) in outgoing.iter().enumerate() {
            if let Some(p) = packet {
                self.links[me].send(p, t_s);
            }
        }
        tick
    }
}
