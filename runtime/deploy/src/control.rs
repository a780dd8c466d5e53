//! What every child process of a run shares: the scenario, the run's services, the mode, and its
//! control port (ticks from the launcher, acks back).

use super::error::DeployError;
use super::wire::{Ack, Phase, Services, Tick};
use coop_scenario::Scenario;
use coop_transport::{Receiver, RunId, Sender, TransportError, TransportNode, Waiter};
use std::time::{Duration, Instant};

/// Lock-step (virtual time, the launcher's ticks) or real time (each process at its period).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    LockStep,
    RealTime,
}

/// A child gives up when the launcher sent nothing for this long (it is gone or wedged).
pub const LAUNCHER_SILENCE: Duration = Duration::from_secs(30);

pub struct Control {
    pub scenario: Scenario,
    pub run: RunId,
    pub services: Services,
    pub mode: Mode,
    /// Last step index (the run has steps + 1 samples, like `coop sim`).
    pub steps: u64,
    /// In a run across hosts, the index of this process's host in `scenario.hosts`.
    pub host: Option<usize>,
}

impl Control {
    pub fn new(
        scenario: Scenario,
        run: &RunId,
        mode: Mode,
        duration_s: Option<f64>,
        host: Option<usize>,
    ) -> Self {
        let duration = duration_s.unwrap_or(scenario.duration_s);
        let steps = (duration / scenario.period_s).round() as u64;
        // Across hosts each host's shared memory is its own, even when hosts share a machine.
        let local = match host {
            Some(h) => run.on_host(h).unwrap_or_else(|_| run.clone()),
            None => run.clone(),
        };
        let services = Services::new(&local, scenario.agents.len());
        Self {
            scenario,
            run: run.clone(),
            services,
            mode,
            steps,
            host,
        }
    }

    /// Whether agent `index` runs on this process's host (every agent does on one host).
    pub fn is_here(&self, index: usize) -> bool {
        self.host
            .is_none_or(|h| self.scenario.agents[index].host == h)
    }

    /// This process's control port; `process` names its wake-up, `who` its acks.
    pub fn port(
        &self,
        node: &TransportNode,
        process: &str,
        who: u32,
    ) -> Result<Port, TransportError> {
        Ok(Port {
            ticks: self.services.tick_receiver(node)?,
            acks: self.services.ack_sender(node)?,
            waiter: self.services.waiter(node, process)?,
            who,
        })
    }
}

/// Ticks in, acks out.
pub struct Port {
    ticks: Receiver<Tick>,
    acks: Sender<Ack>,
    pub waiter: Waiter,
    who: u32,
}

impl Port {
    pub fn ack(&self, phase: Phase, k: u64) -> Result<(), TransportError> {
        self.acks.send(Ack {
            who: self.who,
            phase: phase as u32,
            k,
        })?;
        Ok(())
    }

    /// A tick if one is waiting; else [`Phase::Stop`] when this process was asked to stop
    /// by a signal ([`super::signals`]).
    pub fn try_tick(&self) -> Result<Option<(Phase, u64)>, DeployError> {
        match self.ticks.try_receive()? {
            Some(t) => Ok(Some((
                Phase::from_u32(t.phase).ok_or(DeployError::BadTickPhase { phase: t.phase })?,
                t.k,
            ))),
            None if super::signals::stop_requested().is_some() => Ok(Some((Phase::Stop, 0))),
            None => Ok(None),
        }
    }

    /// Sleeps on the wake-up until the next tick; an error after [`LAUNCHER_SILENCE`]. A stop
    /// request of this process (SIGTERM, SIGHUP: [`super::signals`]) reads as [`Phase::Stop`],
    /// so every loop that waits for ticks ends the way a stop from the launcher ends it.
    pub fn next_tick(&self) -> Result<(Phase, u64), DeployError> {
        self.next_tick_polling(|| Ok(()))
    }

    /// [`Port::next_tick`], calling `poll` after every wake-up without a tick (the recorder
    /// answers an agent's fault while the launcher waits for that agent).
    pub fn next_tick_polling(
        &self,
        mut poll: impl FnMut() -> Result<(), DeployError>,
    ) -> Result<(Phase, u64), DeployError> {
        let since = Instant::now();
        loop {
            if let Some(t) = self.try_tick()? {
                return Ok(t);
            }
            poll()?;
            if since.elapsed() > LAUNCHER_SILENCE {
                return Err(DeployError::LauncherSilent {
                    secs: LAUNCHER_SILENCE.as_secs(),
                });
            }
            self.waiter.wait(Duration::from_millis(100))?;
        }
    }
}

/// For child processes: Ctrl-C ignored (the launcher stops us), SIGTERM and SIGHUP (also sent
/// when the launcher dies) stop us in order; see [`super::signals`].
pub fn child_signals() {
    super::signals::install_child();
}
