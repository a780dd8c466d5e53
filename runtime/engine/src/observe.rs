//! What a run reports while it runs: one borrowed sample per agent and per edge at every control
//! step. Recorders (MCAP), plotters and summaries implement [`RunObserver`]; the simulator and the
//! agent processes call it. Making a sample allocates nothing.

/// Static facts about a run, given once before the first sample.
#[derive(Clone, Debug)]
pub struct RunMeta {
    /// Scenario name (file stem or `name` field).
    pub scenario: String,
    /// Control period of the fastest agent (s).
    pub period_s: f64,
    pub agents: Vec<AgentMeta>,
    pub edges: Vec<EdgeMeta>,
}

#[derive(Clone, Debug)]
pub struct AgentMeta {
    pub name: String,
    /// Model kind, e.g. `"planar-arm-3"`, `"uav"`, `"point-mass"`.
    pub model: String,
    /// `"ida-pbc"` or `"r-pbc"`.
    pub method: String,
    /// Configuration dimension n, input dimension m, cooperative dimension l.
    pub n: usize,
    pub m: usize,
    pub l: usize,
}

#[derive(Clone, Debug)]
pub struct EdgeMeta {
    /// Agent indices; `a` is the lower id and plays side i of eq. 25.
    pub a: usize,
    pub b: usize,
    /// Formation offset z*_ab (m).
    pub z_star: Vec<f64>,
}

/// One agent at one control step.
#[derive(Clone, Copy, Debug)]
pub struct AgentSample<'a> {
    pub t_s: f64,
    pub q: &'a [f64],
    pub q_dot: &'a [f64],
    /// End-effector coordinates z (m) and their velocity (m/s).
    pub z: &'a [f64],
    pub z_dot: &'a [f64],
    /// r-PBC output r = z_dot + lambda z (eq. 29); for IDA-PBC the transmitted z.
    pub r: &'a [f64],
    /// Applied input tau (after limits).
    pub tau: &'a [f64],
    /// Cooperative input tau_c (sum over edges, plus the leader term).
    pub tau_c: &'a [f64],
    /// Physical energy H (eq. 1c), J.
    pub energy_j: f64,
    /// Closed-loop storage: H_d (eq. 20) for IDA-PBC, U (eqs 34/51) for r-PBC.
    pub storage_j: f64,
    /// Outline for plots (base, joints, tip), in the cooperative plane.
    pub outline: &'a [[f64; 2]],
    /// True when this step used damped least squares near a singularity.
    pub singular: bool,
}

/// One edge at one control step (both sides).
#[derive(Clone, Copy, Debug)]
pub struct EdgeSample<'a> {
    pub t_s: f64,
    /// Wave sent by side a (s_ab^+) and by side b (s_ba^-) this step; empty for IDA-PBC.
    pub wave_a: &'a [f64],
    pub wave_b: &'a [f64],
    /// Power into the channel at each port (W), docs/algorithms.md 1.1.
    pub power_a_w: f64,
    pub power_b_w: f64,
    /// Channel ledger E_ch(k) (J), docs/algorithms.md 1.3; never negative for a passive channel.
    pub ledger_j: f64,
    /// Formation error |z_a - z_b + z*_ab| (m), eq. 5.
    pub error_m: f64,
}

/// One directed link at one control step: its sending and receiving ends' counters, and in
/// `coop sim` the link's own (what it lost, what is in flight; `coop run` has those only from the
/// emulator, at the end). Edge e's link a -> b is link `2 e`, b -> a is `2 e + 1`.
#[derive(Clone, Copy, Debug)]
pub struct LinkSample<'a> {
    pub t_s: f64,
    pub sender: &'a coop_network::EndCounters,
    pub receiver: &'a coop_network::EndCounters,
    pub link: Option<&'a coop_network::LinkStats>,
}

/// Receives a run's samples. Called on the simulator's thread; implementations may buffer.
/// An observer's failure: its own typed error (a recorder's, a plotter's), boxed.
pub type ObserverError = Box<dyn std::error::Error + Send + Sync + 'static>;

pub trait RunObserver {
    fn start(&mut self, meta: &RunMeta) -> Result<(), ObserverError>;
    fn agent(&mut self, index: usize, sample: &AgentSample<'_>);
    fn edge(&mut self, index: usize, sample: &EdgeSample<'_>);
    /// Whether this observer wants [`RunObserver::link`] samples (asked once, before the run:
    /// a run whose observers want none does not make them).
    fn wants_links(&self) -> bool {
        false
    }
    /// Directed link `index` after the step's agents (see [`LinkSample`]).
    fn link(&mut self, _index: usize, _sample: &LinkSample<'_>) {}
    /// Flush and close; called once at the end (also after Ctrl-C).
    fn finish(&mut self) -> Result<(), ObserverError>;
}
