//! [`SampleEvents`]: the events a run's samples tell by themselves (its start and end, an agent
//! entering or leaving a singularity's neighbourhood), for the live view's and the recording's
//! `/log`. Events from processes (stalls, silent links, faults) come from whoever sees them.

use super::frame::{Event, Level};
use coop_engine::observe::{AgentSample, RunMeta};

#[derive(Clone, Debug, Default)]
pub struct SampleEvents {
    names: Vec<String>,
    singular: Vec<bool>,
    last_t_s: f64,
}

impl SampleEvents {
    pub fn new(names: Vec<String>) -> Self {
        Self {
            singular: vec![false; names.len()],
            names,
            last_t_s: 0.0,
        }
    }

    pub fn start(&mut self, meta: &RunMeta) -> Event {
        Event {
            t_s: 0.0,
            level: Level::Info,
            process: "run".into(),
            what: format!(
                "run of {} started: {} agents, {} edges, control period {} s",
                meta.scenario,
                meta.agents.len(),
                meta.edges.len(),
                meta.period_s
            ),
        }
    }

    /// The event of agent `index`'s sample, if it has one.
    pub fn agent(&mut self, index: usize, s: &AgentSample<'_>) -> Option<Event> {
        self.last_t_s = s.t_s;
        let was = self.singular.get_mut(index)?;
        if *was == s.singular {
            return None;
        }
        *was = s.singular;
        Some(Event {
            t_s: s.t_s,
            level: if s.singular {
                Level::Warning
            } else {
                Level::Info
            },
            process: format!("agent {}", self.names[index]),
            what: match s.singular {
                true => "near a singularity: damped least squares".into(),
                false => "away from the singularity again".into(),
            },
        })
    }

    /// The run's end, with a note (e.g. what the live view dropped).
    pub fn finish(&self, note: &str) -> Event {
        Event {
            t_s: self.last_t_s,
            level: Level::Info,
            process: "run".into(),
            what: format!("run finished at t = {:.3} s{note}", self.last_t_s),
        }
    }
}
