//! The live status line of `coop run` on a terminal: per agent the loop rate, deadline misses,
//! the newest wake-up latency and the cooperative error. Quiet when stderr is not a TTY.

use super::wire::{AgentOut, Services};
use coop_scenario::Scenario;
use coop_transport::{Receiver, TransportError, TransportNode};
use std::io::{IsTerminal, Write};
use std::time::Instant;

pub struct Status {
    outs: Vec<Receiver<AgentOut>>,
    names: Vec<String>,
    last: Vec<Option<AgentOut>>,
    prev_cycles: Vec<u64>,
    edges: Vec<(usize, usize, [f64; 2])>,
    shown: Instant,
    enabled: bool,
}

impl Status {
    pub fn new(
        want: bool,
        scenario: &Scenario,
        node: &TransportNode,
        services: &Services,
    ) -> Result<Self, TransportError> {
        let enabled = want && std::io::stderr().is_terminal();
        let mut outs = Vec::new();
        if enabled {
            for a in &scenario.agents {
                outs.push(services.out_receiver(node, &a.name)?);
            }
        }
        let n = scenario.agents.len();
        Ok(Self {
            outs,
            names: scenario.agents.iter().map(|a| a.name.clone()).collect(),
            last: vec![None; n],
            prev_cycles: vec![0; n],
            edges: scenario
                .edges
                .iter()
                .map(|e| (e.a, e.b, e.z_star))
                .collect(),
            shown: Instant::now(),
            enabled,
        })
    }

    /// Reads the newest samples and redraws at most twice a second.
    pub fn update(&mut self) {
        if !self.enabled {
            return;
        }
        for (i, r) in self.outs.iter().enumerate() {
            if let Ok(Some((s, _))) = r.latest() {
                self.last[i] = Some(s);
            }
        }
        let dt = self.shown.elapsed().as_secs_f64();
        if dt < 0.5 {
            return;
        }
        self.shown = Instant::now();
        let mut line = String::new();
        for (i, s) in self.last.iter().enumerate() {
            if let Some(s) = s {
                let rate = (s.timing.cycles - self.prev_cycles[i]) as f64 / dt;
                self.prev_cycles[i] = s.timing.cycles;
                line += &format!(
                    "{} {:.0} Hz miss {} wake {:.0} us | ",
                    self.names[i],
                    rate,
                    s.timing.deadline_misses,
                    s.timing.wake_latency_ns as f64 * 1e-3
                );
            }
        }
        let err = self
            .edges
            .iter()
            .filter_map(|(a, b, zs)| {
                let (sa, sb) = (self.last[*a]?, self.last[*b]?);
                let e0 = sa.z[0] - sb.z[0] + zs[0];
                let e1 = sa.z[1] - sb.z[1] + zs[1];
                Some((e0 * e0 + e1 * e1).sqrt())
            })
            .fold(0.0, f64::max);
        line += &format!("error {:.4} m", err);
        eprint!("\r\x1b[2K{line}");
        let _ = std::io::stderr().flush();
    }

    pub fn finish(&mut self) {
        if self.enabled {
            eprintln!();
        }
    }
}
