//! A run across hosts, as this host's processes see it (docs/architecture.md 4.6).
//!
//! Each host runs its own launcher, agents, emulator and recorder (`coop run SCENARIO --host
//! NAME`). Agents never speak Zenoh: they publish on iceoryx2 as on one host. A link between
//! hosts is forwarded by the sending host's emulator over Zenoh and emulated (delay, loss) by
//! the receiving host's emulator, on top of what the network adds. Launchers meet over Zenoh
//! ([`super::rendezvous`]): they agree on the run id and a common start, relay lock-step ticks,
//! and watch each other's liveliness.
//!
//! Keys (all under `coop/<run>/`):
//!
//! | key | frames | writer → reader |
//! |---|---|---|
//! | `link/<from>/<to>` | wave packets (+ end-of-step markers in lock-step) | emulator of `from`'s host → emulator of `to`'s host |
//! | `ctl/tick` | lock-step phase and step | leading launcher → other launchers |
//! | `ctl/ack/<host>` | acks of a phase | each launcher → leading launcher |
//! | `ctl/ready/<host>`, `ctl/start` | the start barrier | launchers |
//! | `alive/<host>` | liveliness | each launcher |
//! | `samples/<agent>/to/<host>` | the agent's output samples (reliable) | recorder of the agent's host → recorder of `host` |
//!
//! Each host's emulator has a Zenoh session of its own: it listens on the host's addresses on an
//! ephemeral port and connects to the host's launcher (and the scenario's connect endpoints);
//! Zenoh's gossip then connects it to the other hosts' sessions.

use super::error::DeployError;
use coop_scenario::{HostSpec, Scenario};
use coop_transport::zenoh::{TlsFiles, ZenohEndpoints, ZenohNode, DEFAULT_LEASE_MS};
use coop_transport::RunId;

/// Packets from another host held until the emulator reads them (per link): at 1 kHz, 2 s.
pub const REMOTE_QUEUE: usize = 2048;

/// Samples of another host's agent held until the recorder reads them (per agent): it drains
/// every 10 ms, so at 1 kHz this is 40 drains of slack.
pub const REMOTE_SAMPLES: usize = 400;

/// The key of agent `name`'s output samples for the recorder of host `reader`. Every host's
/// recorder reads every agent, and each reader has a key of its own: a key with one subscriber
/// tells the sender exactly when that reader is there (Zenoh's matching status only says that
/// *some* subscriber is).
pub fn samples_key(name: &str, reader: &str) -> String {
    format!("samples/{name}/to/{reader}")
}

/// The key of directed link `from -> to`.
pub fn link_key(from: &str, to: &str) -> String {
    format!("link/{from}/{to}")
}

fn tls(host: &HostSpec) -> Option<TlsFiles> {
    host.tls.as_ref().map(|t| TlsFiles {
        root_ca: t.root_ca.clone(),
        certificate: t.certificate.clone(),
        private_key: t.private_key.clone(),
    })
}

/// The launcher's endpoints: the host's own, from the scenario.
pub fn launcher_endpoints(host: &HostSpec) -> ZenohEndpoints {
    ZenohEndpoints {
        listen: host.listen.clone(),
        connect: host.connect.clone(),
        tls: tls(host),
        lease_ms: DEFAULT_LEASE_MS,
    }
}

/// The emulator's endpoints: the host's addresses on ephemeral ports (never another
/// interface), connecting to the host's own launcher and to the scenario's connect endpoints.
pub fn emulator_endpoints(host: &HostSpec) -> ZenohEndpoints {
    let listen = host
        .listen
        .iter()
        .map(|e| match e.rsplit_once(':') {
            Some((addr, _port)) => format!("{addr}:0"),
            None => e.clone(),
        })
        .collect();
    let mut connect: Vec<String> = host
        .listen
        .iter()
        .filter(|e| !e.ends_with(":0"))
        .cloned()
        .collect();
    connect.extend(host.connect.iter().cloned());
    ZenohEndpoints {
        listen,
        connect,
        tls: tls(host),
        lease_ms: DEFAULT_LEASE_MS,
    }
}

/// The Zenoh node of host `host`'s emulator (or recorder: the same endpoints) for `run`.
pub fn emulator_node(sc: &Scenario, host: usize, run: &RunId) -> Result<ZenohNode, DeployError> {
    let h = sc.hosts.get(host).ok_or(DeployError::NoSuchHost {
        host,
        hosts: sc.hosts.len(),
    })?;
    ZenohNode::open(&emulator_endpoints(h), run).map_err(|source| DeployError::EmulatorSession {
        host: h.name.clone(),
        source,
    })
}
