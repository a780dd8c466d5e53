//! The checked scenario: what [`crate::validate`] makes of a file, and what the simulator, the
//! processes of `coop run` and `coop check` read. Every value here has passed its check (finite,
//! positive where it must be, of the right length, names known, graph connected, formation
//! feasible, costs within [`crate::limits`]).

use crate::error::ScenarioError;
use coop_agents::laws::{JointQuadratic, SingularityGuard};
use coop_agents::models::planar_arm::Link;
use coop_agents::models::UavCoordinates;
use coop_network::config::{LinkConfig, ReceiverConfig};

/// The cooperative control method of a network (all agents use the same one: an edge's two ends
/// must speak the same variables).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    IdaPbc,
    RPbc,
}

impl Method {
    pub fn as_str(self) -> &'static str {
        match self {
            Method::IdaPbc => "ida-pbc",
            Method::RPbc => "r-pbc",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "ida-pbc" => Some(Method::IdaPbc),
            "r-pbc" => Some(Method::RPbc),
            _ => None,
        }
    }
}

/// A checked scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    pub method: Method,
    pub duration_s: f64,
    pub seed: u64,
    /// Control period of every agent (s).
    pub period_s: f64,
    /// RK4 substeps of the plant per control period.
    pub substeps: u32,
    pub guard: SingularityGuard,
    pub network: NetworkSpec,
    pub agents: Vec<AgentSpec>,
    pub edges: Vec<EdgeSpec>,
    /// `[[hosts]]`: empty when every agent runs on this machine ([`crate::hosts`]).
    pub hosts: Vec<crate::hosts::HostSpec>,
    /// Folder of the scenario file (relative paths inside it, e.g. delay traces, start there).
    pub base_dir: std::path::PathBuf,
    /// Why `coop run` cannot start this scenario (`coop sim` can), found at load with the place
    /// in the file: see [`crate::runnable`] and [`Scenario::check_runnable`].
    pub run_refusal: Option<ScenarioError>,
}

impl Scenario {
    /// Control steps of a run of `duration_s` (default the scenario's): the run has steps + 1
    /// samples, k = 0 ..= steps. The loader refused a scenario whose count exceeds its
    /// [`crate::limits::Limits`].
    pub fn steps(&self, duration_s: Option<f64>) -> u64 {
        crate::limits::steps(duration_s.unwrap_or(self.duration_s), self.period_s) as u64
    }

    /// Whether `coop run` can start it: agent names that fit its process and service names, at
    /// most [`crate::runnable::MAX_ENDS`] edges per agent, at most
    /// [`crate::runnable::MAX_RUN_AGENTS`] agents, one agent per robot.
    pub fn check_runnable(&self) -> Result<(), ScenarioError> {
        match &self.run_refusal {
            Some(e) => Err(e.clone()),
            None => Ok(()),
        }
    }
}

#[derive(Clone, Debug)]
pub struct NetworkSpec {
    /// Scattering impedance b per dimension; `None` = matched (b = A_ij per edge).
    pub impedance: Option<[f64; 2]>,
    /// `links[e] = [a -> b, b -> a]`, each with its own seed.
    pub links: Vec<[LinkConfig; 2]>,
    pub receiver: ReceiverConfig,
}

/// Seed of directed link `direction` (0: a -> b, 1: b -> a) of edge `edge`: the link's own seed
/// mixed with the scenario's (SplitMix64), so every direction draws its own delays and losses.
pub fn link_seed(scenario_seed: u64, edge: usize, direction: usize, own: u64) -> u64 {
    let mut x = scenario_seed
        ^ own.rotate_left(17)
        ^ ((2 * edge + direction) as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

#[derive(Clone, Debug, PartialEq)]
pub enum ModelSpec {
    PlanarArm {
        links: Vec<Link>,
        base: [f64; 2],
        gravity: f64,
    },
    Uav {
        epsilon: f64,
        gravity: f64,
        coordinates: UavCoordinates,
    },
    PointMass {
        mass: f64,
    },
    /// Franka Panda (7 joints); z = flange (x, y) + `base`; `gaz`: the Gaz et al. parameters;
    /// `reflected_inertia`: the model includes each motor's reflected inertia (`drives = "panda"`).
    Panda {
        base: [f64; 2],
        gaz: bool,
        reflected_inertia: bool,
    },
}

impl ModelSpec {
    pub fn kind(&self) -> &'static str {
        match self {
            ModelSpec::PlanarArm { .. } => "planar-arm",
            ModelSpec::Uav { .. } => "uav",
            ModelSpec::PointMass { .. } => "point-mass",
            ModelSpec::Panda { .. } => "panda",
        }
    }
    /// (n, m) of the model.
    pub fn dims(&self) -> (usize, usize) {
        match self {
            ModelSpec::PlanarArm { links, .. } => (links.len(), links.len()),
            ModelSpec::Uav { .. } => (3, 2),
            ModelSpec::PointMass { .. } => (2, 2),
            ModelSpec::Panda { .. } => (7, 7),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct IdaSpec {
    /// Diagonal of Kv.
    pub kv: Vec<f64>,
    /// UAV solution gains (k1, k2, k3).
    pub uav_gains: Option<(f64, f64, f64)>,
    /// Panda: local potential on the flange height (stiffness, z_ref).
    pub height: Option<(f64, f64)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RpbcSpec {
    pub lambda: f64,
    pub gamma: f64,
    /// Diagonal of M_z.
    pub mz: [f64; 2],
    pub null_space_xi: Option<f64>,
    pub subtask: Option<JointQuadratic>,
    /// Panda: subtask on the flange height (stiffness, z_ref).
    pub height: Option<(f64, f64)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LeaderSpec {
    pub b: [f64; 2],
    pub z_star: [f64; 2],
}

/// The robot an agent drives in `coop run`.
#[derive(Clone, Debug, PartialEq)]
pub enum BackendSpec {
    /// The simulated plant of the agent's model (`coop_hal::sim`).
    Sim,
    /// A Panda (v5) or FR3 (v10) over FCI at `robot`.
    PandaFci {
        robot: std::net::SocketAddr,
        protocol: coop_hal::franka::wire::ProtocolVersion,
    },
    /// An Elisa-3 on the radio base station: `station` `None` is the USB station, else the
    /// socket of `coop emulate elisa3`. `origin` is the world pose (x, y, theta) of the odometry
    /// origin.
    Elisa3 {
        station: Option<std::path::PathBuf>,
        address: u16,
        origin: [f64; 3],
        /// Controller or radio silence that stops every robot of the station (ms).
        watchdog_ms: f64,
    },
}

impl BackendSpec {
    pub fn kind(&self) -> &'static str {
        match self {
            BackendSpec::Sim => "sim",
            BackendSpec::PandaFci { .. } => "panda-fci",
            BackendSpec::Elisa3 { .. } => "elisa3",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct AgentSpec {
    pub name: String,
    pub model: ModelSpec,
    pub backend: BackendSpec,
    /// `coop run`: start the agent's process again when it dies (`restart = "on-failure"`).
    pub restart_on_failure: bool,
    /// Index of its host in [`Scenario::hosts`] (0 when the scenario declares none).
    pub host: usize,
    /// Control periods (`control.period_s`) per step of this agent: its period is
    /// `every * control.period_s` (`period_s` in the file).
    pub every: u64,
    pub q0: Vec<f64>,
    pub q_dot0: Vec<f64>,
    pub ida: Option<IdaSpec>,
    pub rpbc: Option<RpbcSpec>,
    pub leader: Option<LeaderSpec>,
    /// The file's `torque_limit`: |tau_j| <= torque_limit[j] for each of the m inputs, checked
    /// positive and within the robot's documented limits. `None`: those limits
    /// ([`AgentSpec::torque_bound`]).
    pub torque_limit: Option<Vec<f64>>,
}

impl AgentSpec {
    /// The bound on every input the agent may command, |tau_j| <= bound[j], and where it comes
    /// from: the file's `torque_limit`, else the documented limits of its model and robot
    /// ([`crate::limits::documented_torque_limit`]: the Panda's 87/87/87/87/12/12/12 N m) times
    /// [`crate::limits::DOCUMENTED_LIMIT_MARGIN`] (the backend saturates at the limit), else
    /// [`crate::limits::DEFAULT_INPUT_BOUND`] on each input. The engine stops an agent whose
    /// command exceeds it, before anything is sent or published.
    pub fn torque_bound(&self) -> (Vec<f64>, &'static str) {
        if let Some(l) = &self.torque_limit {
            return (l.clone(), "the agent's torque_limit");
        }
        match crate::limits::documented_torque_limit(&self.model, &self.backend) {
            Some(l) => (
                l.iter()
                    .map(|x| x * crate::limits::DOCUMENTED_LIMIT_MARGIN)
                    .collect(),
                "DOCUMENTED_LIMIT_MARGIN x the robot's documented limit (docs/hardware.md A.7), which its backend saturates at",
            ),
            None => (
                vec![crate::limits::DEFAULT_INPUT_BOUND; self.model.dims().1],
                "DEFAULT_INPUT_BOUND of a model without documented limits; raise it with torque_limit",
            ),
        }
    }

    /// Whether the bound is on the command net of the potential force `dV/dq`: the Panda, whose
    /// FCI adds gravity itself and whose documented limits are on `tau - g(q)`.
    pub fn bound_net_of_gravity(&self) -> bool {
        matches!(self.model, ModelSpec::Panda { .. })
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PotentialSpec {
    Quadratic,
    /// f(d) of Section 6 with inner radius r and outer radius R_w.
    Scaled {
        r: f64,
        r_w: f64,
    },
}

/// An undirected edge; `a < b` (the lower index plays side i of eq. 25).
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeSpec {
    pub a: usize,
    pub b: usize,
    /// Diagonal of A_ab (both entries equal for the scaled potential).
    pub gain: [f64; 2],
    /// z*_ab: at rest z_a - z_b + z*_ab = 0 (eq. 5).
    pub z_star: [f64; 2],
    pub potential: PotentialSpec,
}
