//! Service names of a run. Every name starts with `coop/<run id>/` so that two runs on one
//! machine never share a service, and a crashed run's leftovers never collide with a new one.
//!
//! | service | pattern | pattern | writer → reader |
//! |---|---|---|---|
//! | waves sent on link from→to | pub-sub | `coop/<run>/link/<from>/<to>/tx` | agent `from` → emulator |
//! | waves released on link from→to | pub-sub | `coop/<run>/link/<from>/<to>/rx` | emulator → agent `to` |
//! | output sample of an agent | pub-sub | `coop/<run>/agent/<name>/out` | agent → recorder |
//! | lock-step clock ticks | pub-sub | `coop/<run>/clock/tick` | launcher → every process |
//! | wake-up of a process | event | `coop/<run>/wake/<process>` | any writer → that process |
//!
//! One wake-up event per receiving process (not per service): a process that reads several
//! links waits on one listener, and every writer to it notifies that one event after sending.

use super::error::TransportError;

/// Identifies one run; 1 to 32 characters from `[A-Za-z0-9_-]`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

fn check_segment(what: &'static str, value: &str) -> Result<(), TransportError> {
    let bad = |reason: &str| TransportError::InvalidName {
        what,
        value: value.to_string(),
        reason: reason.to_string(),
    };
    if value.is_empty() || value.len() > 32 {
        return Err(bad("must be 1 to 32 characters long"));
    }
    if !value
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(bad("only ASCII letters, digits, '-' and '_' are allowed"));
    }
    Ok(())
}

impl RunId {
    /// Checks and wraps a run id.
    pub fn new(id: &str) -> Result<Self, TransportError> {
        check_segment("run id", id)?;
        Ok(Self(id.to_string()))
    }

    /// A fresh id from this process id and the monotonic clock: unique on this machine.
    pub fn fresh() -> Self {
        let t = coop_rt::MonotonicClock::read();
        Self(format!("r{}-{:x}", std::process::id(), t & 0xffff_ffff))
    }

    /// The id of one host's part of a run across hosts, for its shared-memory services: hosts
    /// that share a machine (and its `/dev/shm`) then never meet in iceoryx2, only over Zenoh.
    pub fn on_host(&self, host: usize) -> Result<Self, TransportError> {
        Self::new(&format!("{}-h{host}", self.0))
    }

    /// The id text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The names of one run's services (see the module table).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    run: RunId,
}

impl ServiceNames {
    /// Names for run `run`.
    pub fn for_run(run: &RunId) -> Self {
        Self { run: run.clone() }
    }

    /// The run these names belong to.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// Waves sent by agent `from` on its link to `to` (agent → emulator).
    pub fn link_tx(&self, from: &str, to: &str) -> Result<String, TransportError> {
        check_segment("agent name", from)?;
        check_segment("agent name", to)?;
        Ok(format!("coop/{}/link/{from}/{to}/tx", self.run))
    }

    /// Waves released by the emulator on the link from `from` to agent `to` (emulator → agent).
    pub fn link_rx(&self, from: &str, to: &str) -> Result<String, TransportError> {
        check_segment("agent name", from)?;
        check_segment("agent name", to)?;
        Ok(format!("coop/{}/link/{from}/{to}/rx", self.run))
    }

    /// Output samples of agent `agent` (agent → recorder).
    pub fn agent_out(&self, agent: &str) -> Result<String, TransportError> {
        check_segment("agent name", agent)?;
        Ok(format!("coop/{}/agent/{agent}/out", self.run))
    }

    /// Lock-step clock ticks (launcher → every process).
    pub fn clock_tick(&self) -> String {
        format!("coop/{}/clock/tick", self.run)
    }

    /// The wake-up event of process `process`.
    pub fn wake(&self, process: &str) -> Result<String, TransportError> {
        check_segment("process name", process)?;
        Ok(format!("coop/{}/wake/{process}", self.run))
    }

    /// A service of this run outside the fixed table (benchmarks, tests): `coop/<run>/<rest>`.
    pub fn custom(&self, rest: &str) -> Result<String, TransportError> {
        for segment in rest.split('/') {
            check_segment("service name segment", segment)?;
        }
        Ok(format!("coop/{}/{rest}", self.run))
    }
}
