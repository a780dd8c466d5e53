//! The raw TOML schema, as written by users. Unknown fields are errors (typos must not pass
//! silently). Values that need checking beyond their type carry their span, so that
//! [`super::validate`] can name the line.

use coop_network::config::{LinkConfig, ReceiverConfig};
use serde::Deserialize;
use toml::Spanned;

pub type SVec = Spanned<Vec<f64>>;
pub type SF64 = Spanned<f64>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Scenario name; defaults to the file stem.
    pub name: Option<String>,
    #[serde(default)]
    pub description: String,
    /// `"ida-pbc"` or `"r-pbc"` for every agent of the network.
    pub method: Spanned<String>,
    pub duration_s: SF64,
    /// Seed of every random draw of the run (delays, losses, noise).
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub control: RawControl,
    #[serde(default)]
    pub network: RawNetwork,
    pub agents: Vec<RawAgent>,
    #[serde(default)]
    pub edges: Vec<RawEdge>,
    /// Machines of a run across hosts (`crate::hosts`); none: every agent on this machine.
    #[serde(default)]
    pub hosts: Vec<crate::hosts::RawHost>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawControl {
    /// Control period of every agent (s); default 0.001 (1 kHz).
    pub period_s: Option<SF64>,
    /// RK4 substeps of the plant per control period; default 2.
    pub substeps: Option<Spanned<u32>>,
    /// Smallest singular value of J below which r-PBC uses damped least squares; default 1e-3.
    pub singular_threshold: Option<SF64>,
    /// Damping of the damped-least-squares inverse; default 1e-2.
    pub singular_damping: Option<SF64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNetwork {
    /// Scattering impedance b per dimension: `"matched"` (b = A_ij, docs/algorithms.md 1.2) or a vector.
    pub impedance: Option<Spanned<RawImpedance>>,
    /// Delay, loss, reordering and duplication of every directed link (default: one control
    /// period, lossless). Each direction draws from its own seed, derived from the scenario's.
    pub link: Option<Spanned<LinkConfig>>,
    /// Per-direction overrides of `link`.
    #[serde(default)]
    pub links: Vec<RawLinkOverride>,
    /// How every edge end handles arriving packets: reconstruction, delay gain, playout buffer.
    pub receiver: Option<Spanned<ReceiverConfig>>,
}

/// One directed link's own configuration, replacing `network.link` for that direction.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLinkOverride {
    pub from: Spanned<String>,
    pub to: Spanned<String>,
    pub link: Spanned<LinkConfig>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum RawImpedance {
    Named(String),
    PerDimension(Vec<f64>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAgent {
    pub name: Spanned<String>,
    /// `"planar-arm"`, `"uav"`, `"point-mass"`, `"panda"`.
    pub model: Spanned<String>,
    /// Initial configuration q(0).
    pub q0: SVec,
    /// Initial velocity; default zero (all scenarios start at rest).
    pub q_dot0: Option<SVec>,
    /// planar-arm: position of the first joint (m).
    pub base: Option<SVec>,
    /// planar-arm: links, first to last.
    pub links: Option<Vec<RawLink>>,
    /// planar-arm, uav: gravitational acceleration (m/s^2); default 9.81.
    pub gravity: Option<SF64>,
    /// uav: distance of the landing-gear point below the centre (m); default 0.1.
    pub epsilon: Option<SF64>,
    /// uav: `"assumption-1"` (default) or `"landing-gear"` cooperative coordinates.
    pub coordinates: Option<Spanned<String>>,
    /// panda: which parameters, `"urdf"` (default: the URDF the FCI emulator serves) or `"gaz"`.
    pub parameters: Option<Spanned<String>>,
    /// panda: the joints' drives in the model, `"rigid"` (default: the links alone, as
    /// `load_model` serves them) or `"panda"` (plus each motor's reflected inertia, as `coop
    /// emulate panda` simulates by default).
    pub drives: Option<Spanned<String>>,
    /// point-mass: mass (kg); default 1.
    pub mass: Option<SF64>,
    pub ida_pbc: Option<RawIda>,
    pub r_pbc: Option<RawRpbc>,
    pub leader: Option<RawLeader>,
    /// The robot `coop run` drives; default the simulated plant. `coop sim` always simulates.
    pub backend: Option<RawBackend>,
    /// This agent's control period (s), a whole multiple of `control.period_s` (default: that
    /// period), e.g. 0.01 for an Elisa-3 at 100 Hz beside a Panda at 1 kHz.
    pub period_s: Option<SF64>,
    /// `coop run`, real time: `"never"` (default) or `"on-failure"`: start the agent's process
    /// again when it dies; it rejoins the run at its current step.
    pub restart: Option<Spanned<String>>,
    /// The `[[hosts]]` entry that runs this agent (required when hosts are declared).
    pub host: Option<Spanned<String>>,
    /// |tau_j| <= torque_limit[j] for each of the m inputs (N m, N, or m/s^2 for a point mass),
    /// at most the robot's documented limits; default those limits.
    pub torque_limit: Option<SVec>,
}

/// `backend = { kind = "sim" }` (default),
/// `{ kind = "panda-fci", robot = "172.16.0.2:1337", protocol = "v5" }` (protocol `"v5"`, the
/// Panda with libfranka 0.9, or `"v10"`, the FR3 of libfranka 0.21), or
/// `{ kind = "elisa3", station = "usb", address = 3533, origin = [x, y, theta] }` (`station` is
/// `"usb"` or the socket path of `coop emulate elisa3`; `origin` the world pose of the odometry
/// origin, default zero).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBackend {
    pub kind: Spanned<String>,
    pub robot: Option<Spanned<String>>,
    pub protocol: Option<Spanned<String>>,
    pub station: Option<Spanned<String>>,
    pub address: Option<Spanned<i64>>,
    pub origin: Option<SVec>,
    /// elisa3: controller or radio silence that stops the robot (ms), default 50.
    pub watchdog_ms: Option<SF64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLink {
    pub length: SF64,
    pub mass: SF64,
    pub inertia: SF64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawIda {
    /// Diagonal of the damping Kv (m entries).
    pub kv: SVec,
    /// panda: local potential V_s holding the flange height (Section 7).
    pub height: Option<RawHeight>,
    /// uav: IDA-PBC solution gains (Section 6: 2.0, 6.67, 1.02).
    pub k1: Option<SF64>,
    pub k2: Option<SF64>,
    pub k3: Option<SF64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRpbc {
    pub lambda: SF64,
    pub gamma: SF64,
    /// Diagonal of the cooperative inertia M_z (Thm 6); default identity (Thm 3).
    pub mz: Option<SVec>,
    /// Null-space damping rate xi of Theorem 4; absent = no null-space term.
    pub null_space_xi: Option<SF64>,
    /// Subtask potential V_p of Theorem 4 (needs null_space_xi).
    pub subtask: Option<RawSubtask>,
    /// panda: subtask V_p holding the flange height (Section 7; needs null_space_xi).
    pub height: Option<RawHeight>,
}

/// `V = 1/2 k (z_flange - z_ref)^2` on the Panda's flange height (Section 7: z_ref = 0.4 m).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHeight {
    pub stiffness: SF64,
    /// Reference height above the base (m); default 0.4.
    pub z_ref: Option<SF64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSubtask {
    /// 0-based joint index.
    pub joint: Spanned<usize>,
    pub stiffness: SF64,
    /// Reference angle (rad).
    pub reference: SF64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLeader {
    /// Diagonal of the leader gain B_i.
    pub b: SVec,
    /// Reference z*_i (m).
    pub z_star: SVec,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEdge {
    pub a: Spanned<String>,
    pub b: Spanned<String>,
    /// Diagonal of A_ij (quadratic potential) or one value (scaled potential).
    pub gain: SVec,
    /// Formation offset z*_ab (m), eq. 5: at rest z_a - z_b + z*_ab = 0. Default zero.
    pub z_star: Option<SVec>,
    /// `"quadratic"` (default) or `"scaled"` with `r` and `r_w` (Section 6, f(d)).
    pub potential: Option<Spanned<String>>,
    pub r: Option<SF64>,
    pub r_w: Option<SF64>,
}
