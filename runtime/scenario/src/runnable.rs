//! What `coop run` needs beyond what `coop sim` needs. A run is one process per agent, each named
//! after its agent and talking over shared-memory services named after it, each with a
//! fixed-size output sample, each driving its own robot. The rules live here once: the loader
//! applies them to every file (so `coop check` reports a breach with the file, line and field,
//! and `coop check --run` refuses it), and the launcher refuses such a scenario before it starts
//! a process ([`crate::Scenario::check_runnable`]). Whether a real robot can run in lock-step is
//! a rule of the run's mode, not of the file: `coop run` checks it.

use crate::spec::{AgentSpec, BackendSpec, EdgeSpec};

/// Most agents (agent processes) one `coop run` starts. Each is a process with its own
/// shared-memory node and ports, and every process reads the launcher's tick service; a lab
/// has a handful of robots, and 24 processes are tested (`tests/run_many_agents.rs`). `coop sim`
/// runs larger networks in one process.
pub const MAX_RUN_AGENTS: usize = 64;

/// Most edges (edge ends) one agent process carries: its output sample to the recorder holds a
/// fixed array of this many (`AgentOut::end` in coop-deploy's wire.rs).
pub const MAX_ENDS: usize = 8;

/// How an agent's process is named (`agent-<name>`, its wake-up service `coop/<run>/wake/...`).
pub const AGENT_PROCESS_PREFIX: &str = "agent-";

/// Longest name of a segment of a shared-memory service or node name (coop-transport's names:
/// 1 to 32 characters from `[A-Za-z0-9_-]`).
pub const MAX_SERVICE_SEGMENT_LEN: usize = 32;

/// Longest agent name `coop run` can use: its process name [`AGENT_PROCESS_PREFIX`]`<name>` is
/// the longest segment made from it, 26 characters.
pub const MAX_AGENT_NAME_LEN: usize = MAX_SERVICE_SEGMENT_LEN - AGENT_PROCESS_PREFIX.len();

/// The name of agent `name`'s process (and of its wake-up service segment).
pub fn agent_process(name: &str) -> String {
    format!("{AGENT_PROCESS_PREFIX}{name}")
}

/// Why an agent name cannot name `coop run`'s processes and services.
pub fn name_problem(name: &str) -> Option<String> {
    if name.is_empty() || name.len() > MAX_AGENT_NAME_LEN {
        return Some(format!(
            "coop run names a process and shared-memory services after each agent: the name must be 1 to {MAX_AGENT_NAME_LEN} characters (MAX_AGENT_NAME_LEN)"
        ));
    }
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Some(
            "coop run names a process and shared-memory services after each agent: only ASCII letters, digits, '-' and '_' are allowed"
                .to_string(),
        );
    }
    None
}

/// The first rule of `coop run` a scenario breaks.
#[derive(Clone, Debug, PartialEq)]
pub enum RunProblem {
    /// More than [`MAX_RUN_AGENTS`] agents.
    TooManyAgents { agents: usize },
    /// Agent `agent`'s name cannot name a process or service.
    Name { agent: usize, reason: String },
    /// Edge `edge` is agent `agent`'s (MAX_ENDS + 1)-th.
    Ends { agent: usize, edge: usize },
    /// Agent `agent` drives the robot (or base station) agent `first` drives.
    SharedRobot {
        agent: usize,
        first: usize,
        /// `robot` or `station`.
        setting: &'static str,
    },
}

impl RunProblem {
    /// What is wrong, with the agents' names.
    pub fn describe(&self, agents: &[AgentSpec]) -> String {
        match self {
            RunProblem::TooManyAgents { agents } => format!(
                "coop run starts one process per agent, at most {MAX_RUN_AGENTS} (MAX_RUN_AGENTS); this scenario has {agents} (coop sim runs it in one process)"
            ),
            RunProblem::Name { reason, .. } => reason.clone(),
            RunProblem::Ends { agent, .. } => format!(
                "is agent {}'s edge number {}: an agent process of coop run carries at most {MAX_ENDS} edges (MAX_ENDS; coop sim runs it)",
                agents[*agent].name,
                MAX_ENDS + 1
            ),
            RunProblem::SharedRobot {
                first, setting, ..
            } => format!(
                "is agents[{first}]'s ({}) too: one agent process per robot{}",
                agents[*first].name,
                if *setting == "station" {
                    " and base station (several Elisa-3 on one station in one run are not supported yet)"
                } else {
                    ""
                }
            ),
        }
    }
}

/// The first rule of `coop run` that `agents` and `edges` break, in the order: agent count,
/// names (in agent order), robots shared (in agent order), edges per agent (in edge order).
/// Linear in agents + edges.
pub fn run_problem(agents: &[AgentSpec], edges: &[EdgeSpec]) -> Option<RunProblem> {
    if agents.len() > MAX_RUN_AGENTS {
        return Some(RunProblem::TooManyAgents {
            agents: agents.len(),
        });
    }
    for (i, a) in agents.iter().enumerate() {
        if let Some(reason) = name_problem(&a.name) {
            return Some(RunProblem::Name { agent: i, reason });
        }
    }
    // At most MAX_RUN_AGENTS agents here: the pairwise scan is small.
    for (i, a) in agents.iter().enumerate() {
        for (first, b) in agents[..i].iter().enumerate() {
            let setting = match (&a.backend, &b.backend) {
                (
                    BackendSpec::PandaFci { robot: r1, .. },
                    BackendSpec::PandaFci { robot: r2, .. },
                ) if r1 == r2 => "robot",
                (
                    BackendSpec::Elisa3 { station: s1, .. },
                    BackendSpec::Elisa3 { station: s2, .. },
                ) if s1 == s2 => "station",
                _ => continue,
            };
            return Some(RunProblem::SharedRobot {
                agent: i,
                first,
                setting,
            });
        }
    }
    let mut ends = vec![0usize; agents.len()];
    for (k, e) in edges.iter().enumerate() {
        for agent in [e.a, e.b] {
            ends[agent] += 1;
            if ends[agent] > MAX_ENDS {
                return Some(RunProblem::Ends { agent, edge: k });
            }
        }
    }
    None
}
