//! [`Capture`]: picks the steps to show and copies them out of the borrowed samples.
//!
//! A run reports a step as its edge samples, then its agent samples, all with the step's time
//! (`coop sim` and the recorder of `coop run` alike); a sample with a new time begins the next
//! step and completes the one before. Only the steps the [`Decimation`] picks are copied: the
//! others cost one comparison per sample.

use super::frame::{Frame, LinkFrame, TimingFrame};
use coop_engine::observe::{AgentSample, EdgeSample, LinkSample};
use std::time::{Duration, Instant};

/// Which steps to keep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decimation {
    /// At most one step per this much wall time (the live view: a free-running simulation's
    /// thousands of steps per second become a steady rate).
    Wall(Duration),
    /// One step per this much sample time (s), from t = 0 (a recording: the same steps every run).
    SampleTime(f64),
}

/// Collects the kept steps into frames.
#[derive(Debug)]
pub struct Capture {
    decimation: Decimation,
    /// The step being reported now, and whether it is kept.
    current_t: Option<f64>,
    keeping: bool,
    frame: Frame,
    /// The last completed kept step, until taken.
    done: Frame,
    done_ready: bool,
    last_wall: Option<Instant>,
    next_t_s: f64,
}

impl Capture {
    /// A capture for `agents` agents and `edges` edges.
    pub fn new(agents: usize, edges: usize, decimation: Decimation) -> Self {
        Self {
            decimation,
            current_t: None,
            keeping: false,
            frame: Frame::sized(agents, edges),
            done: Frame::sized(agents, edges),
            done_ready: false,
            last_wall: None,
            next_t_s: 0.0,
        }
    }

    /// Notes a sample at `t_s`; true when it belongs to a kept step.
    fn at(&mut self, t_s: f64) -> bool {
        if self.current_t != Some(t_s) {
            self.complete();
            self.current_t = Some(t_s);
            self.keeping = self.keep(t_s);
            if self.keeping {
                self.frame.clear();
                self.frame.t_s = t_s;
            }
        }
        self.keeping
    }

    fn keep(&mut self, t_s: f64) -> bool {
        match self.decimation {
            Decimation::Wall(period) => {
                let now = Instant::now();
                let due = self
                    .last_wall
                    .is_none_or(|last| now.duration_since(last) >= period);
                if due {
                    self.last_wall = Some(now);
                }
                due
            }
            Decimation::SampleTime(period_s) => {
                // Half a control period of slack against rounding of k * Ts.
                let due = t_s >= self.next_t_s - 1e-9;
                if due {
                    self.next_t_s = (self.next_t_s + period_s).max(t_s + 0.5 * period_s);
                }
                due
            }
        }
    }

    /// Ends the step being reported (the run's last, or before a pause).
    pub fn complete(&mut self) {
        if self.keeping && self.current_t.is_some() {
            self.done.clone_from(&self.frame);
            self.done_ready = true;
        }
        self.keeping = false;
        self.current_t = None;
    }

    /// The step completed last, once.
    pub fn take(&mut self) -> Option<&Frame> {
        if self.done_ready {
            self.done_ready = false;
            Some(&self.done)
        } else {
            None
        }
    }

    pub fn agent(&mut self, index: usize, s: &AgentSample<'_>) {
        if !self.at(s.t_s) {
            return;
        }
        let Some(a) = self.frame.agents.get_mut(index) else {
            return;
        };
        a.present = true;
        set(&mut a.q, s.q);
        set(&mut a.z, s.z);
        set(&mut a.z_dot, s.z_dot);
        set(&mut a.tau, s.tau);
        a.storage_j = s.storage_j;
        a.energy_j = s.energy_j;
        a.singular = s.singular;
        a.outline.clear();
        a.outline.extend_from_slice(s.outline);
    }

    pub fn edge(&mut self, index: usize, s: &EdgeSample<'_>) {
        if !self.at(s.t_s) {
            return;
        }
        if let Some(e) = self.frame.edges.get_mut(index) {
            e.present = true;
            e.error_m = s.error_m;
            e.ledger_j = s.ledger_j;
            e.power_a_w = s.power_a_w;
            e.power_b_w = s.power_b_w;
        }
    }

    /// Directed link `index` (edge e's a -> b at 2 e, b -> a at 2 e + 1).
    pub fn link(&mut self, index: usize, s: &LinkSample<'_>) {
        if !self.at(s.t_s) {
            return;
        }
        if let Some(l) = self.frame.links.get_mut(index) {
            *l = LinkFrame {
                present: true,
                packets_sent: s.sender.packets_sent,
                packets_received: s.receiver.packets_received,
                packets_used: s.receiver.packets_used,
                packets_late: s.receiver.packets_late,
                packets_rejected: s.receiver.packets_rejected,
                packets_lost: s.link.map(|l| l.packets_lost),
                packets_in_flight: s.link.map(|l| l.packets_in_flight),
                energy_sent_j: s.sender.energy_sent_j,
                energy_drawn_j: s.receiver.energy_drawn_j,
            };
        }
    }

    /// Agent `index`'s process timing at step time `t_s` (`coop run`).
    pub fn timing(&mut self, index: usize, t_s: f64, timing: &TimingFrame) {
        if !self.at(t_s) {
            return;
        }
        if let Some(t) = self.frame.timing.get_mut(index) {
            *t = TimingFrame {
                present: true,
                ..*timing
            };
        }
    }
}

fn set(to: &mut Vec<f64>, from: &[f64]) {
    to.clear();
    to.extend_from_slice(from);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edge(t_s: f64) -> EdgeSample<'static> {
        EdgeSample {
            t_s,
            wave_a: &[],
            wave_b: &[],
            power_a_w: 0.0,
            power_b_w: 0.0,
            ledger_j: t_s,
            error_m: 0.0,
        }
    }

    #[test]
    fn sample_time_decimation_keeps_one_step_per_period() {
        let mut c = Capture::new(0, 1, Decimation::SampleTime(0.01));
        let mut kept = Vec::new();
        for k in 0..=100 {
            c.edge(0, &edge(k as f64 * 0.001));
            if let Some(f) = c.take() {
                kept.push(f.t_s);
            }
        }
        c.complete();
        if let Some(f) = c.take() {
            kept.push(f.t_s);
        }
        assert_eq!(kept.len(), 11, "{kept:?}");
        assert!((kept[1] - 0.01).abs() < 1e-12);
    }
}
