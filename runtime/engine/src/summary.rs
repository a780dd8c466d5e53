//! The run summary: what `--summary FILE.json` writes and what is printed as a table.

use serde::{Deserialize, Deserializer, Serialize};

/// A number that may be unknown (NaN: e.g. an agent that died before its first step) is written
/// by serde_json as `null`; read `null` back as NaN so that such a summary still loads.
fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn nan_if_null_each<'de, D: Deserializer<'de>, C>(d: D) -> Result<C, D::Error>
where
    C: FromIterator<f64>,
{
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect())
}

fn nan_if_null_pair<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v: Vec<f64> = nan_if_null_each(d)?;
    Ok([
        v.first().copied().unwrap_or(f64::NAN),
        v.get(1).copied().unwrap_or(f64::NAN),
    ])
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    pub scenario: String,
    pub duration_s: f64,
    pub agents: Vec<AgentSummary>,
    pub edges: Vec<EdgeSummary>,
    pub energy: EnergySummary,
    pub wall_time_s: f64,
    /// More fields: how the run was made.
    pub method: String,
    pub period_s: f64,
    pub steps: u64,
    /// Plant integrator, e.g. "rk4 x2 per period (zero-order hold)".
    pub integrator: String,
    pub links: Vec<LinkSummary>,
    /// Where and why the run stopped before its end (absent when it ran to the end): then
    /// `steps` and `duration_s` are what was run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<RunStop>,
}

/// An agent stopped the run: at which control step, and why (its fault, e.g. an input beyond
/// its bound). Nothing of that step's command reached its robot.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RunStop {
    pub agent: String,
    pub step: u64,
    pub t_s: f64,
    pub reason: String,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AgentSummary {
    pub name: String,
    pub model: String,
    pub method: String,
    #[serde(deserialize_with = "nan_if_null_pair")]
    pub z_final: [f64; 2],
    #[serde(deserialize_with = "nan_if_null_each")]
    pub q_final: Vec<f64>,
    /// Length of the end-effector path in the plane (m).
    #[serde(deserialize_with = "nan_if_null")]
    pub path_length_m: f64,
    /// Largest |tau_k| over the run, per input.
    #[serde(deserialize_with = "nan_if_null_each")]
    pub max_abs_tau: Vec<f64>,
    /// Steps that used damped least squares near a singularity (r-PBC); exact r-passivity does
    /// not hold on those steps.
    pub singular_steps: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EdgeSummary {
    pub a: String,
    pub b: String,
    /// |z_a - z_b + z*_ab| at the end (m).
    #[serde(deserialize_with = "nan_if_null")]
    pub error_final_m: f64,
    /// First time after which the error stays below 1 cm to the end (s); null if it never does.
    pub t_below_1cm_s: Option<f64>,
    pub t_below_1mm_s: Option<f64>,
    /// Smallest channel energy E_ch(k) over the run (J), r-PBC only.
    pub channel_min_j: Option<f64>,
    /// E_ch at the end (J), r-PBC only: equals the sum of `energy_in_j - energy_out_j` over the
    /// edge's two links, to rounding (docs/algorithms.md 1.3).
    #[serde(default)]
    pub channel_energy_j: Option<f64>,
    /// Scaled coupling (r-PBC): samples whose loop had several solutions, and which was taken.
    #[serde(default)]
    pub loop_solutions: Option<LoopSummary>,
}

/// The scaled coupling's loop over a run, both ends together (docs/algorithms.md 1.2): how many
/// end-samples had more than one solution, and on which piece of the profile the one taken lay.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct LoopSummary {
    pub samples_multiple: u64,
    pub taken_inner: u64,
    pub taken_outer: u64,
    pub taken_flat: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EnergySummary {
    /// IDA-PBC: the largest one-step increase of the network's H_d = sum_i (1/2 p^T Md^-1 p + Vs)
    /// + Vc (J); without delay only integration error can make it positive.
    pub hd_max_increase_per_step_j: Option<f64>,
    /// r-PBC: the smallest E_ch(k) over all edges and samples (J); negative would mean a channel
    /// created energy.
    pub channel_min_j: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LinkSummary {
    pub from: String,
    pub to: String,
    pub packets_sent: u64,
    pub packets_lost: u64,
    pub packets_late: u64,
    pub packets_rejected: u64,
    #[serde(deserialize_with = "nan_if_null")]
    pub energy_in_j: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub energy_out_j: f64,
    pub packets_duplicated: u64,
    /// Used by the receiver; in the link, between processes or buffered at the end; and
    /// `sent + duplicated - (delivered + lost + late + rejected + in_flight)`, 0 when the ledger
    /// balances (coop_network::LinkLedger).
    #[serde(default)]
    pub packets_delivered: u64,
    #[serde(default)]
    pub packets_in_flight: u64,
    #[serde(default)]
    pub packets_unaccounted: i64,
    /// Energy of lost packets, of packets still in flight, and arrived but not drawn (J).
    #[serde(deserialize_with = "nan_if_null")]
    pub energy_lost_j: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub energy_in_transit_j: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub energy_held_back_j: f64,
    /// `in - out - lost - in_transit - held_back` (J): rounding only.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub energy_unaccounted_j: f64,
}

impl LinkSummary {
    /// Whether the packet ledger balances: every packet sent is delivered, lost, late,
    /// rejected or still in flight.
    pub fn balanced(&self) -> bool {
        self.packets_unaccounted == 0
    }
}

/// Each directed link's ledger, in edge order, a -> b then b -> a: the counters of edge `e`'s
/// link in direction `d` (0: a -> b) from `link(e, d)`, merged with what its sending and
/// receiving agents' ends counted, `end(agent, e)`; a link with an unknown end is left out.
/// `coop sim` reads both from its own objects, `coop run` from the emulator's and the agents'
/// reports.
pub fn link_ledger(
    scenario: &coop_scenario::Scenario,
    link: impl Fn(usize, usize) -> coop_network::LinkStats,
    end: impl Fn(usize, usize) -> Option<coop_network::EndCounters>,
) -> Vec<LinkSummary> {
    let mut out = Vec::with_capacity(2 * scenario.edges.len());
    for (e, spec) in scenario.edges.iter().enumerate() {
        let ends = [spec.a, spec.b];
        for d in 0..2 {
            let (from, to) = (ends[d], ends[1 - d]);
            let (Some(sender), Some(received)) = (end(from, e), end(to, e)) else {
                continue;
            };
            out.push(LinkSummary::from(coop_network::LinkLedger::from_parts(
                &scenario.agents[from].name,
                &scenario.agents[to].name,
                &link(e, d),
                &sender,
                &received,
            )));
        }
    }
    out
}

impl From<coop_network::LinkLedger> for LinkSummary {
    fn from(l: coop_network::LinkLedger) -> Self {
        Self {
            from: l.from,
            to: l.to,
            packets_sent: l.packets_sent,
            packets_lost: l.packets_lost,
            packets_late: l.packets_late,
            packets_rejected: l.packets_rejected,
            energy_in_j: l.energy_in_j,
            energy_out_j: l.energy_out_j,
            packets_duplicated: l.packets_duplicated,
            packets_delivered: l.packets_delivered,
            packets_in_flight: l.packets_in_flight,
            packets_unaccounted: l.packets_unaccounted,
            energy_lost_j: l.energy_lost_j,
            energy_in_transit_j: l.energy_in_transit_j,
            energy_held_back_j: l.energy_held_back_j,
            energy_unaccounted_j: l.energy_unaccounted_j,
        }
    }
}

impl Summary {
    /// A readable table for the terminal.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "scenario {}  ({}, {:.1} s simulated in {:.3} s wall, {} steps of {} ms, {})",
            self.scenario,
            self.method,
            self.duration_s,
            self.wall_time_s,
            self.steps,
            self.period_s * 1e3,
            self.integrator
        );
        if let Some(stop) = &self.stopped {
            let _ = writeln!(
                s,
                "STOPPED at step {} (t = {:.4} s) by agent {}: {}",
                stop.step, stop.t_s, stop.agent, stop.reason
            );
        }
        let _ = writeln!(
            s,
            "{:<10} {:<11} {:>20} {:>10} {:>14} {:>9}",
            "agent", "model", "z_final (m)", "path (m)", "max|tau|", "singular"
        );
        for a in &self.agents {
            let tau = a.max_abs_tau.iter().cloned().fold(0.0, f64::max);
            let _ = writeln!(
                s,
                "{:<10} {:<11} {:>9.4} {:>10.4} {:>10.3} {:>14.3} {:>9}",
                a.name, a.model, a.z_final[0], a.z_final[1], a.path_length_m, tau, a.singular_steps
            );
        }
        let _ = writeln!(
            s,
            "{:<22} {:>14} {:>12} {:>12} {:>14} {:>14}",
            "edge", "error (m)", "<1 cm at s", "<1 mm at s", "min E_ch (J)", "E_ch end (J)"
        );
        let opt =
            |x: Option<f64>, p: usize| x.map_or("never".to_string(), |v| format!("{v:.*}", p));
        for e in &self.edges {
            let _ = writeln!(
                s,
                "{:<22} {:>14.3e} {:>12} {:>12} {:>14} {:>14}",
                format!("{} - {}", e.a, e.b),
                e.error_final_m,
                opt(e.t_below_1cm_s, 3),
                opt(e.t_below_1mm_s, 3),
                e.channel_min_j.map_or("-".into(), |v| format!("{v:.3e}")),
                e.channel_energy_j
                    .map_or("-".into(), |v| format!("{v:.4e}"))
            );
            if let Some(l) = e.loop_solutions.as_ref().filter(|l| l.samples_multiple > 0) {
                let _ = writeln!(
                    s,
                    "  loop: {} end-samples with several solutions; taken: {} inner, {} outer, {} flat",
                    l.samples_multiple, l.taken_inner, l.taken_outer, l.taken_flat
                );
            }
        }
        if let Some(h) = self.energy.hd_max_increase_per_step_j {
            let _ = writeln!(s, "H_d largest one-step increase: {h:.3e} J");
        }
        if !self.links.is_empty()
            && self.links.iter().any(|l| {
                l.packets_lost + l.packets_late + l.packets_rejected > 0 || l.energy_in_j > 0.0
            })
        {
            let _ = writeln!(
                s,
                "{:<22} {:>8} {:>7} {:>7} {:>9} {:>9} {:>12} {:>12}",
                "link", "sent", "lost", "late", "rejected", "in flight", "E in (J)", "E out (J)"
            );
            for l in &self.links {
                let _ = writeln!(
                    s,
                    "{:<22} {:>8} {:>7} {:>7} {:>9} {:>9} {:>12.4e} {:>12.4e}{}",
                    format!("{} -> {}", l.from, l.to),
                    l.packets_sent,
                    l.packets_lost,
                    l.packets_late,
                    l.packets_rejected,
                    l.packets_in_flight,
                    l.energy_in_j,
                    l.energy_out_j,
                    if l.balanced() {
                        String::new()
                    } else {
                        format!("  ({} packets unaccounted)", l.packets_unaccounted)
                    }
                );
            }
        }
        if let Some(c) = self.energy.channel_min_j {
            let _ = writeln!(
                s,
                "channel energy minimum: {c:.3e} J (never below zero = no channel created energy)"
            );
        }
        s
    }
}
