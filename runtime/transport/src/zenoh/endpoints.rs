//! Where a host's Zenoh session listens and what it connects to, and the Zenoh configuration
//! made from them. The scenario loader checks the endpoints (syntax, no unspecified listening
//! address unless asked for, TLS endpoints with certificates); Zenoh checks them again.
//!
//! Security defaults: peer mode, multicast scouting off (it would open a socket on every
//! interface), listening only on the endpoints given (loopback when none are), never on an
//! unspecified address (`0.0.0.0`, `[::]`) unless a scenario asks for it explicitly. With TLS
//! both sides must show a certificate of the scenario's certificate authority (mutual TLS).

use crate::TransportError;
use std::path::PathBuf;

/// Certificates of a host for TLS links (PEM files).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TlsFiles {
    /// The certificate authority every host's certificate must be signed by.
    pub root_ca: PathBuf,
    /// This host's certificate and its private key.
    pub certificate: PathBuf,
    pub private_key: PathBuf,
}

/// A host's Zenoh endpoints.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ZenohEndpoints {
    /// Endpoints to listen on, e.g. `tcp/10.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints of other hosts (or of a router) to connect to.
    pub connect: Vec<String>,
    pub tls: Option<TlsFiles>,
    /// Link lease (ms): a peer that sends nothing, not even keep-alives, for this long is
    /// gone. A killed process's links close at once; this bounds a silent network.
    pub lease_ms: u64,
}

/// Lease of coop's links (ms); Zenoh's default is 10 s. A killed peer's TCP connection closes
/// at once (noticed within milliseconds); the lease only bounds a silent network, and must
/// outlast a short partition (the tests cut the network for 1 s).
pub const DEFAULT_LEASE_MS: u64 = 3000;

impl ZenohEndpoints {
    /// Listening on an ephemeral loopback port, connecting nowhere: one machine.
    pub fn loopback() -> Self {
        Self {
            listen: vec!["tcp/127.0.0.1:0".into()],
            connect: Vec::new(),
            tls: None,
            lease_ms: DEFAULT_LEASE_MS,
        }
    }

    /// A short description for messages.
    pub fn describe(&self) -> String {
        format!(
            "listen [{}] connect [{}]{}",
            self.listen.join(", "),
            self.connect.join(", "),
            if self.tls.is_some() { " (TLS)" } else { "" }
        )
    }

    /// The Zenoh configuration of these endpoints.
    pub fn config(&self) -> Result<zenoh::Config, TransportError> {
        let mut c = zenoh::Config::default();
        let mut set = |key: &str, value: String| {
            c.insert_json5(key, &value)
                .map_err(|e| TransportError::Node {
                    node: format!("zenoh config {key} = {value}"),
                    reason: e.to_string(),
                })
        };
        let list = |v: &[String]| serde_json::to_string(v).expect("a list of strings serialises");
        set("mode", "\"peer\"".into())?;
        set("listen/endpoints", list(&self.listen))?;
        set("connect/endpoints", list(&self.connect))?;
        // Peers keep trying their connect endpoints, quickly, so a host that comes back (or a
        // healed partition) is found again within a fraction of a second.
        set("connect/timeout_ms", "-1".into())?;
        set("connect/exit_on_failure", "false".into())?;
        set(
            "connect/retry",
            "{ period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2 }".into(),
        )?;
        set("scouting/multicast/enabled", "false".into())?;
        set("transport/link/tx/lease", self.lease_ms.to_string())?;
        set("transport/link/tx/keep_alive", "4".into())?;
        if let Some(tls) = &self.tls {
            let path = |p: &PathBuf| serde_json::to_string(&p.display().to_string()).unwrap();
            set("transport/link/tls/root_ca_certificate", path(&tls.root_ca))?;
            set(
                "transport/link/tls/listen_certificate",
                path(&tls.certificate),
            )?;
            set(
                "transport/link/tls/listen_private_key",
                path(&tls.private_key),
            )?;
            set(
                "transport/link/tls/connect_certificate",
                path(&tls.certificate),
            )?;
            set(
                "transport/link/tls/connect_private_key",
                path(&tls.private_key),
            )?;
            set("transport/link/tls/enable_mtls", "true".into())?;
        }
        Ok(c)
    }
}
