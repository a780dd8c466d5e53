//! Per-stage timing of the real-time processes, for `coop bench loop`: where an agent's step
//! and a packet's trip go. Recorded on the real-time path into [`LatencyStats`] (no allocation,
//! relaxed atomics); written as JSON after the loop, into the directory named by the
//! [`TIMING_DIR_ENV`] environment variable when it is set (the bench sets it for the processes
//! the launcher starts, which inherit it; `coop run` itself never does).

use super::error::DeployError;
use super::wire::{WireWave, NO_STEP};
use coop_rt::{LatencyStats, LatencySummary};
use std::path::{Path, PathBuf};

/// Environment variable naming the directory the processes write their timing reports into.
pub const TIMING_DIR_ENV: &str = "COOP_TIMING_DIR";

/// The directory of [`TIMING_DIR_ENV`], if set.
pub fn timing_dir() -> Option<PathBuf> {
    std::env::var_os(TIMING_DIR_ENV).map(PathBuf::from)
}

/// File name of agent `name`'s report in the timing directory.
pub fn agent_file(name: &str) -> String {
    format!("agent-{name}.json")
}

/// File name of the emulator's report in the timing directory.
pub const NETEM_FILE: &str = "netem.json";

/// Writes `report` as JSON to `dir/file`.
pub fn write_report<T: serde::Serialize>(
    dir: &Path,
    file: &str,
    report: &T,
) -> Result<(), DeployError> {
    let path = dir.join(file);
    let json = serde_json::to_string_pretty(report).map_err(|source| DeployError::Json {
        what: format!("timing report {}", path.display()),
        source,
    })?;
    std::fs::write(&path, json).map_err(|e| DeployError::file("writing timing report", path, e))
}

/// The stages of one agent step, in the order the step runs them (ns).
pub struct AgentStages {
    /// Grid point → the loop runs (wake-up latency).
    pub wake: LatencyStats,
    /// `measure`: reading the plant's state.
    pub state_read: LatencyStats,
    /// Draining the rx services into the edge ends.
    pub receive: LatencyStats,
    /// `exchange` without the publishing: the wave / coordinate computation.
    pub control: LatencyStats,
    /// Publishing this step's packets (tx send and the emulator's wake-up).
    pub publish: LatencyStats,
    /// `command`: the torque.
    pub command: LatencyStats,
    /// Filling and publishing the recorder's sample.
    pub output: LatencyStats,
    /// `advance`: integrating the (simulated) plant over the period.
    pub plant: LatencyStats,
    /// The whole step, wake-up to done.
    pub step: LatencyStats,
    /// Per packet read: agent publish → emulator read.
    pub agent_to_netem: LatencyStats,
    /// Per packet read: emulator read → emulator release (the link delay plus its wait).
    pub netem_hold: LatencyStats,
    /// Per packet read: emulator release minus its scheduled release instant.
    pub release_error: LatencyStats,
    /// Per packet read: emulator release → read by this agent (waits for this agent's step).
    pub netem_to_agent: LatencyStats,
    /// Per packet read: agent publish → read by this agent.
    pub end_to_end: LatencyStats,
    /// Packets read at the step the emulator meant, earlier, later.
    pub reads_on_time: u64,
    pub reads_early: u64,
    pub reads_late: u64,
}

impl AgentStages {
    /// Allocates every histogram (once, before the loop); the step counts over `period_ns`.
    pub fn new(period_ns: u64) -> Self {
        let h = || LatencyStats::new(0);
        Self {
            wake: LatencyStats::new(period_ns),
            state_read: h(),
            receive: h(),
            control: h(),
            publish: h(),
            command: h(),
            output: h(),
            plant: h(),
            step: LatencyStats::new(period_ns),
            agent_to_netem: h(),
            netem_hold: h(),
            release_error: h(),
            netem_to_agent: h(),
            end_to_end: h(),
            reads_on_time: 0,
            reads_early: 0,
            reads_late: 0,
        }
    }

    /// One packet read at `read_ns` by step `k`. RT-safe. Stamps the emulator could not
    /// attach (0) are skipped.
    pub fn record_packet(&mut self, w: &WireWave, read_ns: u64, k: u64) {
        if w.sent_ns != 0 {
            self.end_to_end.record(read_ns.saturating_sub(w.sent_ns));
            if w.netem_in_ns != 0 {
                self.agent_to_netem
                    .record(w.netem_in_ns.saturating_sub(w.sent_ns));
            }
        }
        if w.netem_out_ns != 0 {
            self.netem_to_agent
                .record(read_ns.saturating_sub(w.netem_out_ns));
            if w.netem_in_ns != 0 {
                self.netem_hold
                    .record(w.netem_out_ns.saturating_sub(w.netem_in_ns));
            }
            if w.due_ns != 0 {
                self.release_error
                    .record(w.netem_out_ns.saturating_sub(w.due_ns));
            }
        }
        if w.due_k != NO_STEP {
            match k.cmp(&w.due_k) {
                std::cmp::Ordering::Equal => self.reads_on_time += 1,
                std::cmp::Ordering::Less => self.reads_early += 1,
                std::cmp::Ordering::Greater => self.reads_late += 1,
            }
        }
    }

    /// The summaries (off the RT path).
    pub fn report(
        &self,
        name: &str,
        period_ns: u64,
        deadline_misses: u64,
        skipped: u64,
    ) -> AgentTimingReport {
        let s = |h: &LatencyStats| h.snapshot().summary();
        AgentTimingReport {
            name: name.to_string(),
            period_ns,
            cycles: self.step.count(),
            deadline_misses,
            skipped,
            stages: StageSummaries {
                wake: s(&self.wake),
                state_read: s(&self.state_read),
                receive: s(&self.receive),
                control: s(&self.control),
                publish: s(&self.publish),
                command: s(&self.command),
                output: s(&self.output),
                plant: s(&self.plant),
                step: s(&self.step),
            },
            packets: PacketSummaries {
                agent_to_netem: s(&self.agent_to_netem),
                netem_hold: s(&self.netem_hold),
                release_error: s(&self.release_error),
                netem_to_agent: s(&self.netem_to_agent),
                end_to_end: s(&self.end_to_end),
            },
            reads_on_time: self.reads_on_time,
            reads_early: self.reads_early,
            reads_late: self.reads_late,
        }
    }
}

/// An agent step's stages (ns); field names are part of the `coop.bench.loop` JSON schema.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageSummaries {
    pub wake: LatencySummary,
    pub state_read: LatencySummary,
    pub receive: LatencySummary,
    pub control: LatencySummary,
    pub publish: LatencySummary,
    pub command: LatencySummary,
    pub output: LatencySummary,
    pub plant: LatencySummary,
    pub step: LatencySummary,
}

impl StageSummaries {
    /// (label, summary) in step order, for tables.
    pub fn rows(&self) -> [(&'static str, &LatencySummary); 9] {
        [
            ("wake-up", &self.wake),
            ("state read", &self.state_read),
            ("receive", &self.receive),
            ("control compute", &self.control),
            ("publish", &self.publish),
            ("command", &self.command),
            ("output", &self.output),
            ("plant step", &self.plant),
            ("whole step", &self.step),
        ]
    }
}

/// The trip of the packets an agent read (ns); part of the JSON schema.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PacketSummaries {
    pub agent_to_netem: LatencySummary,
    pub netem_hold: LatencySummary,
    pub release_error: LatencySummary,
    pub netem_to_agent: LatencySummary,
    pub end_to_end: LatencySummary,
}

impl PacketSummaries {
    /// (label, summary) along the trip, for tables.
    pub fn rows(&self) -> [(&'static str, &LatencySummary); 5] {
        [
            ("agent -> emulator", &self.agent_to_netem),
            ("emulator hold", &self.netem_hold),
            ("release error", &self.release_error),
            ("emulator -> read", &self.netem_to_agent),
            ("publish -> read", &self.end_to_end),
        ]
    }
}

/// One agent's timing report; part of the JSON schema.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AgentTimingReport {
    pub name: String,
    pub period_ns: u64,
    pub cycles: u64,
    pub deadline_misses: u64,
    pub skipped: u64,
    pub stages: StageSummaries,
    pub packets: PacketSummaries,
    pub reads_on_time: u64,
    pub reads_early: u64,
    pub reads_late: u64,
}

/// The real-time emulator's own statistics (ns).
pub struct NetemStats {
    /// Agent publish → emulator read.
    pub agent_to_netem: LatencyStats,
    /// Emulator read → release.
    pub hold: LatencyStats,
    /// Release minus the scheduled release instant.
    pub release_error: LatencyStats,
}

impl Default for NetemStats {
    fn default() -> Self {
        Self {
            agent_to_netem: LatencyStats::new(0),
            hold: LatencyStats::new(0),
            release_error: LatencyStats::new(0),
        }
    }
}

impl NetemStats {
    pub fn report(&self, lead_ns: u64) -> NetemTimingReport {
        NetemTimingReport {
            lead_ns,
            agent_to_netem: self.agent_to_netem.snapshot().summary(),
            hold: self.hold.snapshot().summary(),
            release_error: self.release_error.snapshot().summary(),
        }
    }
}

/// The emulator's timing report; part of the JSON schema.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NetemTimingReport {
    /// How early before its reading step a packet due at that step was released (ns).
    pub lead_ns: u64,
    pub agent_to_netem: LatencySummary,
    pub hold: LatencySummary,
    pub release_error: LatencySummary,
}
