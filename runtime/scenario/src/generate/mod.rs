//! Scenario generators for networks of many point-mass agents (the feedback-linearised Elisa-3,
//! Section 7: M = J = F = I_2, mass 1): a ring, a grid and a random geometric graph, with leaders
//! and formation offsets. The output is scenario TOML in the schema of `scenarios/README.md`.
//!
//! Layout (metres, `SPACING_M` = 0.1 m between neighbours, about two Elisa-3 diameters):
//! * ring: agents on a circle of circumference `N * SPACING_M`, edges i - (i + 1) mod N;
//! * grid: a `ceil(sqrt N)`-wide grid of pitch `SPACING_M`, edges to the right and lower neighbour;
//! * random-geometric: uniform in a square of side `SPACING_M sqrt N`, an edge between every pair
//!   closer than the radius (default 1.5x the connectivity threshold `side sqrt(ln N / (pi N))`).
//!
//! Every agent starts at rest at its layout position plus a seeded uniform perturbation of
//! +-`PERTURBATION` spacing. Formation `circle`: targets x_i on a circle of circumference
//! `N * SPACING_M` (in agent order), offsets z*_ab = x_b - x_a (so z_a - z_b + z*_ab = 0 at the
//! target, eq. 5; consistent on every cycle by construction). Formation `none`: z* = 0
//! (rendezvous). Leaders: agents 0, N/K, 2N/K, ... with gain B = `LEADER_GAIN` I_2 and reference
//! z*_i = x_i (the centre for `none`), so leaders and offsets agree.
//!
//! Links: the canonical one control period, or with `delay_s` a constant delay on every directed
//! link.
//!
//! Gains: A_ij = `EDGE_GAIN` I_2 on every edge; IDA-PBC K_v = `KV` I_2; r-PBC lambda = 1,
//! gamma = 3 (the paper's Section 6 values), M_z = I_2.

mod layout;

use crate::Method;
use layout::Layout;
use std::fmt::Write;

pub const SPACING_M: f64 = 0.1;
pub const PERTURBATION: f64 = 0.25;
pub const EDGE_GAIN: f64 = 1.0;
pub const KV: f64 = 2.0;
pub const RPBC_LAMBDA: f64 = 1.0;
pub const RPBC_GAMMA: f64 = 3.0;
pub const LEADER_GAIN: f64 = 1.0;
/// Largest network the generators write.
pub const MAX_AGENTS: usize = 10_000;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    Ring,
    Grid,
    RandomGeometric,
}

impl Topology {
    pub const NAMES: [&'static str; 3] = ["ring", "grid", "random-geometric"];
}

impl std::str::FromStr for Topology {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "ring" => Ok(Topology::Ring),
            "grid" => Ok(Topology::Grid),
            "random-geometric" => Ok(Topology::RandomGeometric),
            _ => Err(format!("{s:?}: use one of {}", Self::NAMES.join(", "))),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formation {
    /// Targets on a circle, offsets z*_ab = x_b - x_a.
    Circle,
    /// Rendezvous: z* = 0.
    None,
}

impl std::str::FromStr for Formation {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "circle" => Ok(Formation::Circle),
            "none" => Ok(Formation::None),
            _ => Err(format!("{s:?}: use circle or none")),
        }
    }
}

/// What to generate.
#[derive(Clone, Debug)]
pub struct GenerateSpec {
    pub topology: Topology,
    pub agents: usize,
    pub method: Method,
    pub seed: u64,
    /// random-geometric: connection radius (m); default 1.5x the connectivity threshold.
    pub radius_m: Option<f64>,
    pub leaders: usize,
    pub formation: Formation,
    pub duration_s: f64,
    /// A constant delay (s) on every directed link (`[network.link]`); `None`: the canonical one
    /// control period.
    pub delay_s: Option<f64>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GenerateError {
    #[error("--agents {0}: needs 2 to {MAX_AGENTS} agents")]
    Agents(usize),
    #[error("--leaders {leaders}: at most the number of agents ({agents})")]
    Leaders { leaders: usize, agents: usize },
    #[error("--radius {0}: must be a positive number of metres")]
    Radius(f64),
    #[error("--duration {0}: must be a positive number of seconds")]
    Duration(f64),
    #[error("--delay {0}: must be a finite number of seconds in [0, 60] (MAX_DELAY_S)")]
    Delay(f64),
    /// The loader refuses what was generated (e.g. the network's buffers for this many agents
    /// at this delay exceed its bound).
    #[error("the generated scenario is refused: {0}")]
    Refused(crate::ScenarioError),
    #[error("the random geometric graph with radius {radius_m} m (seed {seed}) has {components} components; raise --radius or change --seed")]
    Disconnected {
        radius_m: f64,
        seed: u64,
        components: usize,
    },
}

/// The scenario TOML for `spec`.
pub fn generate(spec: &GenerateSpec) -> Result<String, GenerateError> {
    let n = spec.agents;
    if !(2..=MAX_AGENTS).contains(&n) {
        return Err(GenerateError::Agents(n));
    }
    if spec.leaders > n {
        return Err(GenerateError::Leaders {
            leaders: spec.leaders,
            agents: n,
        });
    }
    if !(spec.duration_s.is_finite() && spec.duration_s > 0.0) {
        return Err(GenerateError::Duration(spec.duration_s));
    }
    if let Some(d) = spec.delay_s {
        if !(d.is_finite() && (0.0..=crate::limits::MAX_DELAY_S).contains(&d)) {
            return Err(GenerateError::Delay(d));
        }
    }
    if let Some(r) = spec.radius_m {
        if !(r.is_finite() && r > 0.0) {
            return Err(GenerateError::Radius(r));
        }
    }
    let layout = Layout::new(spec)?;
    let targets: Vec<[f64; 2]> = match spec.formation {
        Formation::Circle => {
            let radius = n as f64 * SPACING_M / std::f64::consts::TAU;
            (0..n)
                .map(|i| {
                    let t = std::f64::consts::TAU * i as f64 / n as f64;
                    [radius * t.cos(), radius * t.sin()]
                })
                .collect()
        }
        Formation::None => vec![[0.0, 0.0]; n],
    };
    let text = write_toml(spec, &layout, &targets);
    // What is written loads: the same checks and bounds as `coop check` (the network's buffers
    // for N agents at --delay, the steps of --duration).
    crate::parse("generated", &text, "generated").map_err(GenerateError::Refused)?;
    Ok(text)
}

fn topology_name(t: Topology) -> &'static str {
    match t {
        Topology::Ring => "ring",
        Topology::Grid => "grid",
        Topology::RandomGeometric => "random-geometric",
    }
}

fn write_toml(spec: &GenerateSpec, layout: &Layout, targets: &[[f64; 2]]) -> String {
    let n = spec.agents;
    let mut out = String::with_capacity(200 * (n + layout.edges.len()));
    let topo = topology_name(spec.topology);
    let formation = match spec.formation {
        Formation::Circle => "circle",
        Formation::None => "none",
    };
    let name = format!("{topo}-{n}-{}", spec.method.as_str());
    // Writing to a String cannot fail.
    let delay_arg = spec
        .delay_s
        .map_or(String::new(), |d| format!(" --delay {d:?}"));
    let _ = writeln!(out, "# Generated by `coop generate {topo} --agents {n} --method {} --seed {} --leaders {} --formation {formation}{delay_arg}`.", spec.method.as_str(), spec.seed, spec.leaders);
    let _ = writeln!(out, "name = \"{name}\"");
    let _ = writeln!(
        out,
        "description = \"{n} point masses (Elisa-3, M = I2) on a {topo} graph ({} edges); A_ij = {EDGE_GAIN} I2; {}; {} leader(s) with B = {LEADER_GAIN} I2; formation {formation}; layout spacing {SPACING_M} m, start at rest, perturbed +-{PERTURBATION} spacing (seed {})\"",
        layout.edges.len(),
        match spec.method {
            Method::IdaPbc => format!("IDA-PBC Kv = {KV} I2"),
            Method::RPbc => format!("r-PBC lambda = {RPBC_LAMBDA}, gamma = {RPBC_GAMMA}, Mz = I2"),
        },
        spec.leaders,
        spec.seed
    );
    let _ = writeln!(out, "method = \"{}\"", spec.method.as_str());
    let _ = writeln!(out, "duration_s = {:?}", spec.duration_s);
    let _ = writeln!(out, "seed = {}\n", spec.seed);
    if let Some(d) = spec.delay_s {
        let _ = writeln!(
            out,
            "[network.link]   # every directed link\ndelay = {{ kind = \"constant\", delay_s = {d:?} }}\n"
        );
    }
    let leader = |i: usize| spec.leaders > 0 && (i * spec.leaders) % n < spec.leaders;
    for (i, q0) in layout.positions.iter().enumerate() {
        let _ = writeln!(out, "[[agents]]\nname = \"a{i}\"\nmodel = \"point-mass\"");
        let _ = writeln!(out, "q0 = [{:?}, {:?}]", q0[0], q0[1]);
        match spec.method {
            Method::IdaPbc => {
                let _ = writeln!(out, "ida_pbc = {{ kv = [{KV:?}, {KV:?}] }}");
            }
            Method::RPbc => {
                let _ = writeln!(
                    out,
                    "r_pbc = {{ lambda = {RPBC_LAMBDA:?}, gamma = {RPBC_GAMMA:?} }}"
                );
            }
        }
        if leader(i) {
            let _ = writeln!(
                out,
                "leader = {{ b = [{LEADER_GAIN:?}, {LEADER_GAIN:?}], z_star = [{:?}, {:?}] }}",
                targets[i][0], targets[i][1]
            );
        }
        out.push('\n');
    }
    for &(a, b) in &layout.edges {
        let _ = write!(
            out,
            "[[edges]]\na = \"a{a}\"\nb = \"a{b}\"\ngain = [{EDGE_GAIN:?}, {EDGE_GAIN:?}]\n"
        );
        if spec.formation == Formation::Circle {
            let z = [targets[b][0] - targets[a][0], targets[b][1] - targets[a][1]];
            let _ = writeln!(out, "z_star = [{:?}, {:?}]", z[0], z[1]);
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests;
