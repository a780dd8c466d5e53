//! Why the launchers of a run across hosts could not meet, start, tick or ack together. Each
//! names the host (or hosts) that did not do its part.

use crate::wire::Phase;
use coop_transport::TransportError;

/// Failure of the multi-host rendezvous.
#[derive(Debug, thiserror::Error)]
pub enum RendezvousError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("host {host}: opening its Zenoh session ({endpoints})")]
    Session {
        host: String,
        endpoints: String,
        #[source]
        source: TransportError,
    },
    /// Another host validated other scenario bytes (SHA-256 prefixes, hex).
    #[error(
        "host {host} runs another scenario (SHA-256 {theirs}..., this host's is {ours}...): every host must run the same file"
    )]
    OtherScenario {
        host: String,
        theirs: String,
        ours: String,
    },
    #[error(
        "host{} {} did not come within {secs} s (is `coop run {scenario} --host NAME` running there, and can it reach this host at {listen}?)",
        plural(.hosts),
        .hosts.join(", ")
    )]
    DidNotCome {
        hosts: Vec<String>,
        secs: u64,
        scenario: String,
        /// This host's listen endpoints, comma-separated.
        listen: String,
    },
    #[error("the leader announced run id {id:?}")]
    BadRunId {
        id: String,
        #[source]
        source: TransportError,
    },
    #[error(
        "the leading host {leader} did not announce a run within {secs} s (is it running, with the same scenario?)"
    )]
    NoRunAnnounced { leader: String, secs: u64 },
    #[error("hosts {} did not join run {run}", .hosts.join(", "))]
    DidNotJoin { hosts: Vec<String>, run: String },
    #[error("host(s) {hosts:?} did not get their processes ready within {secs} s")]
    NotReady { hosts: Vec<String>, secs: u64 },
    #[error("the leading host {leader} did not start the run within {secs} s")]
    NotStarted { leader: String, secs: u64 },
    /// `event` is the presence change that told, when this launcher saw it in the same pass.
    #[error(
        "host {host} left the run during {phase:?} of step {k}{}",
        in_parens(.event)
    )]
    HostLeft {
        host: String,
        phase: Phase,
        k: u64,
        event: Option<String>,
    },
    #[error(
        "host(s) {} did not answer {phase:?} for step {k} within {ms} ms",
        .hosts.join(", ")
    )]
    AckTimeout {
        hosts: Vec<String>,
        phase: Phase,
        k: u64,
        ms: u128,
    },
    #[error("the leading host {leader} left the run")]
    LeaderLeft { leader: String },
    #[error("no tick from the leading host {leader} for {secs} s")]
    TickTimeout { leader: String, secs: u64 },
    #[error("stopped by {signal}")]
    Stopped { signal: &'static str },
}

/// "s" after "host" when more than one host is named.
fn plural(hosts: &[String]) -> &'static str {
    if hosts.len() > 1 {
        "s"
    } else {
        ""
    }
}

/// ` (what)`, or nothing.
fn in_parens(what: &Option<String>) -> String {
    what.as_ref().map(|e| format!(" ({e})")).unwrap_or_default()
}
