//! Transport errors: each names the service (or node) and what iceoryx2 said.

/// Failure of a transport operation.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("invalid {what} {value:?}: {reason}")]
    InvalidName {
        what: &'static str,
        value: String,
        reason: String,
    },
    #[error("cannot create iceoryx2 node {node:?}: {reason}")]
    Node { node: String, reason: String },
    #[error("cannot open or create service {service:?}: {reason}")]
    Service { service: String, reason: String },
    #[error("cannot create a {port} on service {service:?}: {reason}")]
    Port {
        service: String,
        port: &'static str,
        reason: String,
    },
    #[error("cannot send on service {service:?}: {reason}")]
    Send { service: String, reason: String },
    #[error("cannot receive on service {service:?}: {reason}")]
    Receive { service: String, reason: String },
    #[error("cannot wait on event {service:?}: {reason}")]
    Wait { service: String, reason: String },
    #[error(
        "environment variable ZENOH_RUNTIME = {value:?}: TLS links need {wanted:?} (Zenoh's TLS \
         link closes when its reader and writer run at once); unset it or set it to that"
    )]
    ZenohRuntime { value: String, wanted: &'static str },
    #[error("unsafe or unusable transport location {path}: {reason}")]
    Domain {
        path: std::path::PathBuf,
        reason: String,
    },
}
