//! [`Frame`]: one control step of the whole run, copied out of the borrowed samples, and the
//! events beside it. What crosses the bounded queue from the run's thread to the publisher.

/// One agent at one step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AgentFrame {
    /// Whether the step had a sample of this agent (a silent agent has none).
    pub present: bool,
    /// Configuration q (rad or m): a Panda's links are drawn from it.
    pub q: Vec<f64>,
    /// Cooperative coordinates z (m) and their velocity (m/s).
    pub z: Vec<f64>,
    pub z_dot: Vec<f64>,
    /// Applied input (N m or N).
    pub tau: Vec<f64>,
    /// Closed-loop storage (J): H_d for IDA-PBC, U for r-PBC.
    pub storage_j: f64,
    /// Physical energy H (J).
    pub energy_j: f64,
    /// Damped least squares used near a singularity this step.
    pub singular: bool,
    /// Outline in the cooperative plane (m): base, joints, tip.
    pub outline: Vec<[f64; 2]>,
}

/// One edge at one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EdgeFrame {
    pub present: bool,
    /// Formation error |z_a - z_b + z*_ab| (m).
    pub error_m: f64,
    /// Channel energy E_ch (J).
    pub ledger_j: f64,
    /// Power into the channel at ports a and b (W).
    pub power_a_w: f64,
    pub power_b_w: f64,
}

/// One directed link's ledger at one step, from its two ends' counters (and, in `coop sim`, the
/// link's own: what it lost and holds in flight).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinkFrame {
    pub present: bool,
    pub packets_sent: u64,
    pub packets_received: u64,
    pub packets_used: u64,
    pub packets_late: u64,
    pub packets_rejected: u64,
    /// Lost and in flight: known in `coop sim` (the link is in the process), not live in
    /// `coop run` (the emulator reports them at the end).
    pub packets_lost: Option<u64>,
    pub packets_in_flight: Option<u64>,
    /// Energy sent into the link by the sender's end, drawn from it by the receiver's (J).
    pub energy_sent_j: f64,
    pub energy_drawn_j: f64,
}

/// One agent process's loop timing at one step (`coop run`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimingFrame {
    pub present: bool,
    pub k: u64,
    pub cycles: u64,
    pub deadline_misses: u64,
    pub skipped: u64,
    /// This cycle's wake-up latency and compute time (ns).
    pub wake_latency_ns: u64,
    pub compute_ns: u64,
    /// The loop's last cycle only: wake-up latency p50, p90, p99, p99.9, p99.99, max and
    /// compute time p50, p99, max (ns).
    pub wake_q_ns: Option<[u64; 6]>,
    pub compute_q_ns: Option<[u64; 3]>,
}

/// A step of the run: every agent, edge, directed link (edge `e`'s a -> b at `2 e`, b -> a at
/// `2 e + 1`) and agent process.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// Sample time (s).
    pub t_s: f64,
    pub agents: Vec<AgentFrame>,
    pub edges: Vec<EdgeFrame>,
    pub links: Vec<LinkFrame>,
    pub timing: Vec<TimingFrame>,
}

impl Frame {
    /// An empty frame for `agents` agents and `edges` edges.
    pub fn sized(agents: usize, edges: usize) -> Self {
        Self {
            t_s: 0.0,
            agents: vec![AgentFrame::default(); agents],
            edges: vec![EdgeFrame::default(); edges],
            links: vec![LinkFrame::default(); 2 * edges],
            timing: vec![TimingFrame::default(); agents],
        }
    }

    /// Marks every entry absent, keeping the allocations.
    pub fn clear(&mut self) {
        self.agents.iter_mut().for_each(|a| a.present = false);
        self.edges.iter_mut().for_each(|e| e.present = false);
        self.links.iter_mut().for_each(|l| l.present = false);
        self.timing.iter_mut().for_each(|t| t.present = false);
    }
}

/// Severity of an [`Event`] (Foxglove's `Log` levels).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warning,
    Error,
}

/// Something that happened: a fault, a reflex, a watchdog, a silent link, a stall, the run's
/// start and end.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Run time (s).
    pub t_s: f64,
    pub level: Level,
    /// The process or agent it concerns, e.g. `"agent arm_a"`, `"run"`.
    pub process: String,
    pub what: String,
}
