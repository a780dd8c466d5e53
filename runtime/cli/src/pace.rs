//! `coop sim --pace realtime`: an observer that holds the simulator back to the wall clock, so
//! that a live view shows the run at the speed it would have on the robots.

use coop_engine::observe::{AgentSample, EdgeSample, ObserverError, RunMeta, RunObserver};
use std::time::{Duration, Instant};

/// Sleeps until each step's sample time has passed on the wall clock since the first step.
#[derive(Debug, Default)]
pub struct RealTimePace {
    start: Option<Instant>,
}

/// Waits only when this far ahead of the wall clock (fewer, longer sleeps).
const SLACK: Duration = Duration::from_millis(1);

impl RunObserver for RealTimePace {
    fn start(&mut self, _meta: &RunMeta) -> Result<(), ObserverError> {
        self.start = Some(Instant::now());
        Ok(())
    }

    fn agent(&mut self, index: usize, s: &AgentSample<'_>) {
        // Once per step: the first agent's sample.
        if index != 0 || !(s.t_s.is_finite() && s.t_s >= 0.0) {
            return;
        }
        let start = *self.start.get_or_insert_with(Instant::now);
        let due = start + Duration::from_secs_f64(s.t_s);
        let now = Instant::now();
        if due > now + SLACK {
            std::thread::sleep(due - now);
        }
    }

    fn edge(&mut self, _index: usize, _s: &EdgeSample<'_>) {}

    fn finish(&mut self) -> Result<(), ObserverError> {
        Ok(())
    }
}
