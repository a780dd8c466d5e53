//! What a sweep reports per run: the outcome (converged, not converged, diverged, failed) and
//! numbers read off the run's [`Summary`], the same summary `coop sim --summary` writes.

use coop_engine::summary::Summary;

/// Every report a sweep can keep, with what it is. Edge values are the worst edge's (the largest
/// time or error, the smallest channel energy); ledger values are sums over the directed links.
/// `path_length_m` and `max_abs_tau` also get one column per agent, `<report>.<agent>`.
pub const REPORTS: &[(&str, &str)] = &[
    (
        "t_below_1cm_s",
        "time after which every edge's error stays below 1 cm (s); NaN if one never does",
    ),
    ("t_below_1mm_s", "the same for 1 mm (s)"),
    (
        "error_final_m",
        "largest edge error |z_a - z_b + z*_ab| at the end (m)",
    ),
    (
        "path_length_m",
        "end-effector path length, summed over agents (m)",
    ),
    ("max_abs_tau", "largest |tau| over agents, inputs and steps"),
    (
        "channel_min_j",
        "smallest channel energy E_ch over edges and samples (J), r-PBC",
    ),
    (
        "hd_max_increase_j",
        "largest one-step increase of the network's H_d (J), IDA-PBC",
    ),
    (
        "singular_steps",
        "steps that used damped least squares, summed over agents",
    ),
    ("packets_sent", "packets sent, summed over links"),
    ("packets_lost", "packets lost"),
    ("packets_late", "packets that arrived too late"),
    ("packets_rejected", "packets rejected"),
    ("packets_duplicated", "packets duplicated"),
    ("energy_in_j", "wave energy into the links (J)"),
    ("energy_out_j", "wave energy out of the links (J)"),
    ("energy_lost_j", "energy of lost packets (J)"),
    ("energy_in_transit_j", "energy in flight at the end (J)"),
    ("energy_held_back_j", "energy arrived but not released (J)"),
    ("steps", "control steps simulated"),
    (
        "wall_time_s",
        "wall time of the run (s); the only value that differs between identical runs",
    ),
];

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Finite to the end and every edge's error stays below 1 cm from some time on.
    Converged,
    /// Finite to the end, but some edge's error is at or above 1 cm at the end.
    NotConverged,
    /// A non-finite value: the engine refused a non-finite input, or the summary holds one.
    Diverged,
    /// Another engine error (a backend fault, a link that cannot be built) or a panic.
    Failed,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::NotConverged => "not-converged",
            Status::Diverged => "diverged",
            Status::Failed => "failed",
        }
    }
}

/// One run's result: its status, the engine's message when it stopped early, and its summary
/// when it ran to the end.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub status: Status,
    pub error: Option<String>,
    pub summary: Option<Summary>,
}

impl RunOutcome {
    /// The outcome of a finished run.
    pub fn finished(summary: Summary) -> Self {
        let status = if !summary_finite(&summary) {
            Status::Diverged
        } else if summary.edges.iter().all(|e| e.t_below_1cm_s.is_some()) {
            Status::Converged
        } else {
            Status::NotConverged
        };
        let error = (status == Status::Diverged)
            .then(|| "the run ended with a non-finite value in its summary".to_string());
        Self {
            status,
            error,
            summary: Some(summary),
        }
    }

    /// The outcome of a run the engine stopped, or that panicked.
    pub fn stopped(status: Status, message: String) -> Self {
        Self {
            status,
            error: Some(message),
            summary: None,
        }
    }

    /// Report `name`'s columns: `(column suffix, value)`; the aggregate has an empty suffix,
    /// per-agent columns `.<agent>`. NaN where the run has no such value.
    pub fn values(&self, name: &str) -> Vec<(String, f64)> {
        let Some(s) = &self.summary else {
            return vec![(String::new(), f64::NAN)];
        };
        let worst_time = |f: fn(&coop_engine::summary::EdgeSummary) -> Option<f64>| {
            s.edges
                .iter()
                .map(|e| f(e).unwrap_or(f64::NAN))
                .fold(0.0, nan_max)
        };
        let links = |f: fn(&coop_engine::summary::LinkSummary) -> f64| -> f64 {
            s.links.iter().map(f).sum()
        };
        let one = |v: f64| vec![(String::new(), v)];
        match name {
            "t_below_1cm_s" => one(worst_time(|e| e.t_below_1cm_s)),
            "t_below_1mm_s" => one(worst_time(|e| e.t_below_1mm_s)),
            "error_final_m" => one(s.edges.iter().map(|e| e.error_final_m).fold(0.0, nan_max)),
            "path_length_m" => per_agent(s, |a| a.path_length_m, |v| v.sum()),
            "max_abs_tau" => per_agent(
                s,
                |a| a.max_abs_tau.iter().copied().fold(0.0, nan_max),
                |v| v.fold(0.0, nan_max),
            ),
            "channel_min_j" => one(s.energy.channel_min_j.unwrap_or(f64::NAN)),
            "hd_max_increase_j" => one(s.energy.hd_max_increase_per_step_j.unwrap_or(f64::NAN)),
            "singular_steps" => one(s.agents.iter().map(|a| a.singular_steps as f64).sum()),
            "packets_sent" => one(links(|l| l.packets_sent as f64)),
            "packets_lost" => one(links(|l| l.packets_lost as f64)),
            "packets_late" => one(links(|l| l.packets_late as f64)),
            "packets_rejected" => one(links(|l| l.packets_rejected as f64)),
            "packets_duplicated" => one(links(|l| l.packets_duplicated as f64)),
            "energy_in_j" => one(links(|l| l.energy_in_j)),
            "energy_out_j" => one(links(|l| l.energy_out_j)),
            "energy_lost_j" => one(links(|l| l.energy_lost_j)),
            "energy_in_transit_j" => one(links(|l| l.energy_in_transit_j)),
            "energy_held_back_j" => one(links(|l| l.energy_held_back_j)),
            "steps" => one(s.steps as f64),
            "wall_time_s" => one(s.wall_time_s),
            _ => one(f64::NAN),
        }
    }
}

/// The aggregate first, then one column per agent.
fn per_agent(
    s: &Summary,
    each: impl Fn(&coop_engine::summary::AgentSummary) -> f64,
    total: impl Fn(&mut dyn Iterator<Item = f64>) -> f64,
) -> Vec<(String, f64)> {
    let mut out = vec![(String::new(), total(&mut s.agents.iter().map(&each)))];
    out.extend(s.agents.iter().map(|a| (format!(".{}", a.name), each(a))));
    out
}

/// The larger of two values; NaN if either is NaN (a "never" must not hide behind a maximum).
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Every number of the summary that a finite run has is finite.
fn summary_finite(s: &Summary) -> bool {
    let agents = s.agents.iter().all(|a| {
        a.z_final.iter().all(|v| v.is_finite())
            && a.q_final.iter().all(|v| v.is_finite())
            && a.path_length_m.is_finite()
            && a.max_abs_tau.iter().all(|v| v.is_finite())
    });
    let edges = s
        .edges
        .iter()
        .all(|e| e.error_final_m.is_finite() && e.channel_min_j.is_none_or(|c| c.is_finite()));
    let links = s.links.iter().all(|l| {
        [
            l.energy_in_j,
            l.energy_out_j,
            l.energy_lost_j,
            l.energy_in_transit_j,
            l.energy_held_back_j,
        ]
        .iter()
        .all(|v| v.is_finite())
    });
    agents && edges && links
}
