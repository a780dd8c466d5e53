//! Why a process of a run (launcher, agent, emulator, recorder) failed.
//!
//! Convention: a variant's message says what was being done and names who (the agent, the
//! host, the file); the cause is its `source()`, never printed by the variant itself, so that
//! a chain printed cause by cause (`{:#}` of an `anyhow::Error`, [`with_causes`]) says each
//! reason once. Failures of one part of a run have their own enums
//! ([`super::launch::LaunchError`], [`super::rendezvous::RendezvousError`],
//! [`super::robot::RobotError`]).

use super::launch::LaunchError;
use super::rendezvous::RendezvousError;
use super::robot::RobotError;
use coop_engine::agent::AgentFault;
use coop_engine::node::EdgeBuildError;
use coop_engine::simulate::SimError;
use coop_record::RecordError;
use coop_scenario::ScenarioError;
use coop_transport::TransportError;
use std::path::PathBuf;

/// Failure of a process of a run.
#[derive(Debug, thiserror::Error)]
pub enum DeployError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Boxed, as every large payload here: a `Result` of this error stays small.
    #[error(transparent)]
    Scenario(Box<ScenarioError>),
    #[error(transparent)]
    Edge(#[from] EdgeBuildError),
    /// Building the scenario's links (as the simulator does).
    #[error(transparent)]
    Links(#[from] SimError),
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error(transparent)]
    Rendezvous(Box<RendezvousError>),
    #[error(transparent)]
    Launch(#[from] LaunchError),
    /// Something that went wrong in agent `agent`'s process (its set-up, its transport).
    #[error("agent {agent}")]
    InAgent {
        agent: String,
        #[source]
        source: Box<DeployError>,
    },
    /// The law or the robot refused a step (or the robot's configuration or start).
    #[error("agent {agent}")]
    Fault {
        agent: String,
        #[source]
        fault: Box<AgentFault>,
    },
    /// Bringing the robot to its safe stop at the end failed.
    #[error("agent {agent}: stopping the robot")]
    Stopping {
        agent: String,
        #[source]
        fault: Box<AgentFault>,
    },
    #[error("--index {index}: no such agent")]
    NoSuchAgent { index: usize },
    #[error(
        "lock-step runs on virtual time; agent {agent} drives a real robot ({backend}): run it in real time"
    )]
    LockStepOnRobot {
        agent: String,
        backend: &'static str,
    },
    #[error("agent {agent} is on {ends} edges; an agent process carries at most {max}")]
    TooManyEnds {
        agent: String,
        ends: usize,
        max: usize,
    },
    /// The launcher sent a tick this process does not know: it breaks the run's protocol.
    #[error("bad tick phase {phase}")]
    BadTickPhase { phase: u32 },
    #[error("no tick from the launcher for {secs} s; giving up")]
    LauncherSilent { secs: u64 },
    /// Lock-step across hosts: another host's emulator did not close step `k`.
    #[error("the packets of step {k} from another host did not arrive within {secs} s")]
    RemotePackets { k: u64, secs: u64 },
    /// Lock-step across hosts: the other hosts' recorders did not send their agents' step `k`.
    #[error("no sample of step {k} from {agents} (on another host) within {ms} ms")]
    RemoteSamples { k: u64, agents: String, ms: u128 },
    /// Lock-step across hosts: nobody on the receiving host subscribed to link `link` (its key).
    #[error("link {link}: the receiving host's emulator did not subscribe within {secs} s")]
    LinkUnheard { link: String, secs: u64 },
    /// Lock-step across hosts: host `host`'s recorder did not subscribe to agent `agent`'s
    /// samples.
    #[error("samples of {agent}: the recorder of host {host} did not subscribe within {secs} s")]
    SamplesUnheard {
        agent: String,
        host: String,
        secs: u64,
    },
    #[error("host index {host}: the scenario has {hosts}")]
    NoSuchHost { host: usize, hosts: usize },
    #[error("host {host}: the emulator's Zenoh session")]
    EmulatorSession {
        host: String,
        #[source]
        source: TransportError,
    },
    /// Reading or writing one of the run's files (`action` is e.g. "writing").
    #[error("{action} {}", .path.display())]
    File {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A report (`what`) that does not turn into JSON or back.
    #[error("{what}")]
    Json {
        what: String,
        #[source]
        source: serde_json::Error,
    },
}

impl From<ScenarioError> for DeployError {
    fn from(e: ScenarioError) -> Self {
        DeployError::Scenario(Box::new(e))
    }
}

impl From<RendezvousError> for DeployError {
    fn from(e: RendezvousError) -> Self {
        DeployError::Rendezvous(Box::new(e))
    }
}

impl DeployError {
    /// Agent `agent`'s law or robot refused: `fault`.
    pub fn fault(agent: &str, fault: AgentFault) -> Self {
        DeployError::Fault {
            agent: agent.to_string(),
            fault: Box::new(fault),
        }
    }

    /// A file operation's failure.
    pub fn file(action: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DeployError::File {
            action,
            path: path.into(),
            source,
        }
    }

    /// This failure in agent `agent`'s process, named once: a failure that already names the
    /// agent is left as it is.
    pub fn in_agent(self, agent: &str) -> Self {
        match self {
            DeployError::InAgent { .. }
            | DeployError::Fault { .. }
            | DeployError::Stopping { .. }
            | DeployError::LockStepOnRobot { .. }
            | DeployError::TooManyEnds { .. } => self,
            other => DeployError::InAgent {
                agent: agent.to_string(),
                source: Box::new(other),
            },
        }
    }
}

/// An error and its causes, `a: b: c`, each reason once (some causes outside this crate print
/// their own source too): what a run's report keeps as its failure.
pub fn with_causes(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let more = c.to_string();
        if !text.ends_with(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        cause = c.source();
    }
    text
}
