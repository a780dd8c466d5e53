//! Why a process with TLS sessions runs Zenoh's link tasks on one worker thread.
//!
//! Zenoh's TLS link (zenoh-link-tls 1.10) reads and writes one rustls connection from two tasks
//! at once: the link's receive task and its transmit task (eclipse-zenoh/zenoh#2557). rustls
//! does not allow that. While the receive side decrypts what arrived (`process_new_packets`) it
//! holds the connection's state out of place; a write at that moment fails with "handshake not
//! complete" and Zenoh closes the link. Peers that met through gossip do not reconnect, so a run
//! across hosts loses what that link carried (in lock-step: every host stalls). It takes
//! traffic in both directions at the same instant, which lock-step makes the rule.
//!
//! Until Zenoh serialises its TLS link, every coop process with TLS sessions hands Zenoh's
//! transmit runtime over to its receive runtime, with one worker thread
//! ([`SERIAL_LINK_TASKS`]): a link's reader and writer then take turns on that thread. Zenoh
//! reads this setting ([`ZENOH_RUNTIME`]) once, when its first session starts its runtimes, so
//! it is set before the process's first session opens ([`super::ZenohNode::open`]).

use crate::TransportError;

/// The environment variable Zenoh's runtimes read their parameters from (RON).
pub const ZENOH_RUNTIME: &str = "ZENOH_RUNTIME";

/// Transmit tasks on the receive runtime, which has one worker: no two link tasks run at once.
/// (Not the other way round: Zenoh warns that receive tasks on its transmit runtime deadlock.)
pub const SERIAL_LINK_TASKS: &str = "(tx: (handover: rx), rx: (worker_threads: 1))";

/// Makes this process's Zenoh runtimes run link tasks one at a time (see the module comment).
/// A `ZENOH_RUNTIME` the user set to something else is refused, naming its value: with it, TLS
/// links would close under load.
pub fn serialise_link_tasks() -> Result<(), TransportError> {
    match std::env::var(ZENOH_RUNTIME) {
        Ok(v) if v == SERIAL_LINK_TASKS => Ok(()),
        Ok(v) => Err(TransportError::ZenohRuntime {
            value: v,
            wanted: SERIAL_LINK_TASKS,
        }),
        Err(_) => {
            // A process's sessions are all of one host, all TLS or none: this runs before its
            // first session, when Zenoh has no threads yet to read the environment.
            std::env::set_var(ZENOH_RUNTIME, SERIAL_LINK_TASKS);
            Ok(())
        }
    }
}
