//! `coop join`: the summaries of a run's hosts as one (docs/architecture.md 4.6).
//!
//! Every host's recorder sees every agent ([`super::samples_across`]), so the agents' part of
//! the summaries agrees between hosts; what differs is what only one host knows: the links
//! into its agents (its emulator emulated them), its processes' events, its failure. The join
//! checks that the parts belong to one run, takes each link's ledger from its receiving host,
//! adds the sender's count of what it sent from the sending host's report, and merges the
//! events in time order.

use super::launch::{ProcessEvent, RunSummary};
use thiserror::Error;

/// Why summaries cannot be joined.
#[derive(Debug, Error, PartialEq)]
pub enum JoinError {
    #[error("nothing to join")]
    Empty,
    #[error("{file}: not a host's summary of a run across hosts (it has no host)")]
    NotAHost { file: String },
    #[error("{file}: run {found}, but {first} is of run {expected}")]
    OtherRun {
        file: String,
        found: String,
        first: String,
        expected: String,
    },
    #[error("{file}: host {host} twice (also in {other})")]
    SameHost {
        file: String,
        host: String,
        other: String,
    },
    #[error("{file}: scenario {found:?}, but {first} ran {expected:?}")]
    OtherScenario {
        file: String,
        found: String,
        first: String,
        expected: String,
    },
}

/// One host's summary and the file it came from (for the messages).
pub struct HostSummary {
    pub file: String,
    pub summary: RunSummary,
}

/// What the join found beyond the merged summary.
#[derive(Debug, Default, PartialEq)]
pub struct JoinNotes {
    /// Links no host emulated (its receiving host's summary is missing): `from -> to`.
    pub links_missing: Vec<String>,
    /// Hosts whose agents' results differ from the first host's (they should agree to the bit:
    /// every recorder reads the same samples): host name and the first field that differs.
    pub disagreements: Vec<(String, String)>,
    /// Each link seen from both ends: `from -> to`, the packets its sender says it sent, and
    /// the packets its receiving host's emulator counted as sent (received, or missing from the
    /// sequence: lost on the network).
    pub link_ends: Vec<(String, u64, u64)>,
}

/// Joins the hosts' summaries of one run, in the order of `parts`.
pub fn join(parts: Vec<HostSummary>) -> Result<(RunSummary, JoinNotes), JoinError> {
    let first = parts.first().ok_or(JoinError::Empty)?;
    let first_file = first.file.clone();
    let mut hosts: Vec<(String, String)> = Vec::new();
    for p in &parts {
        let host = p
            .summary
            .run
            .host
            .clone()
            .ok_or_else(|| JoinError::NotAHost {
                file: p.file.clone(),
            })?;
        if p.summary.run.run_id != first.summary.run.run_id {
            return Err(JoinError::OtherRun {
                file: p.file.clone(),
                found: p.summary.run.run_id.clone(),
                first: first_file.clone(),
                expected: first.summary.run.run_id.clone(),
            });
        }
        if p.summary.summary.scenario != first.summary.summary.scenario {
            return Err(JoinError::OtherScenario {
                file: p.file.clone(),
                found: p.summary.summary.scenario.clone(),
                first: first_file.clone(),
                expected: first.summary.summary.scenario.clone(),
            });
        }
        if let Some((_, other)) = hosts.iter().find(|(h, _)| *h == host) {
            return Err(JoinError::SameHost {
                file: p.file.clone(),
                host,
                other: other.clone(),
            });
        }
        hosts.push((host, p.file.clone()));
    }
    let mut notes = JoinNotes::default();
    let mut joined = first.summary.clone();
    let reference = serde_json::to_value(&first.summary.summary.agents).ok();
    for (p, (host, _)) in parts.iter().zip(&hosts).skip(1) {
        if serde_json::to_value(&p.summary.summary.agents).ok() != reference {
            notes
                .disagreements
                .push((host.clone(), "agents (final states and statistics)".into()));
        }
        if p.summary.summary.edges.len() != joined.summary.edges.len() {
            notes.disagreements.push((host.clone(), "edges".into()));
        }
    }
    // Each link from the host that emulated it (its receiver's host), in the first summary's
    // edge order; the order `coop sim` lists them in is kept by sorting on the edge list.
    let mut links = Vec::new();
    for (edge, e) in joined.summary.edges.iter().enumerate() {
        for (from, to) in [(&e.a, &e.b), (&e.b, &e.a)] {
            let found = parts.iter().find_map(|p| {
                p.summary
                    .summary
                    .links
                    .iter()
                    .find(|l| &l.from == from && &l.to == to)
                    .cloned()
            });
            let sender_sent = joined
                .run
                .agents
                .iter()
                .find(|a| &a.name == from)
                .and_then(|a| a.ends.iter().find(|x| x.edge as usize == edge))
                .map(|x| x.sent);
            match found {
                Some(l) => {
                    if let Some(sent) = sender_sent {
                        notes
                            .link_ends
                            .push((format!("{from} -> {to}"), sent, l.packets_sent));
                    }
                    links.push(l)
                }
                None => notes.links_missing.push(format!("{from} -> {to}")),
            }
        }
    }
    joined.summary.links = links;
    // Events of every host, named by host, in time order (each host's run time starts at its
    // own start, which the start barrier made common to within its network latency).
    let mut events: Vec<ProcessEvent> = Vec::new();
    for (p, (host, _)) in parts.iter().zip(&hosts) {
        events.extend(p.summary.run.events.iter().map(|e| ProcessEvent {
            t_s: e.t_s,
            process: format!("{host}: {}", e.process),
            what: e.what.clone(),
        }));
    }
    events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    joined.run.events = events;
    let failures: Vec<String> = parts
        .iter()
        .zip(&hosts)
        .filter_map(|(p, (host, _))| {
            p.summary
                .run
                .failure
                .as_ref()
                .map(|f| format!("{host}: {f}"))
        })
        .collect();
    joined.run.failure = (!failures.is_empty()).then(|| failures.join("; "));
    joined.summary.wall_time_s = parts
        .iter()
        .map(|p| p.summary.summary.wall_time_s)
        .fold(0.0, f64::max);
    joined.run.host = None;
    joined.run.joined_hosts = hosts.into_iter().map(|(h, _)| h).collect();
    Ok((joined, notes))
}
