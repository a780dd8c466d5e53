//! The live view's topics, and the JSON schemas of its JSON channels (schema encoding
//! `jsonschema`, message encoding `json`). The scene, transforms and log use Foxglove's
//! well-known protobuf schemas (`foxglove.SceneUpdate`, `foxglove.FrameTransforms`,
//! `foxglove.Log`) as the `foxglove` crate ships them.

/// The 3D scene: every agent, edge, the consensus point and the leaders' references.
pub const SCENE: &str = "/scene";
/// A frame per agent (`<name>`, at its z) and `consensus`, in the fixed frame `world`; a Panda's
/// link frames (`<name>/base`, `<name>/panda_link0` .. `panda_link8`).
pub const TF: &str = "/tf";
/// Events: the run's start and end, faults, reflexes, watchdogs, silent links, stalls.
pub const LOG: &str = "/log";
/// The fixed frame of the scene.
pub const WORLD: &str = "world";

/// Agent `name`: z, z_dot, tau, storage.
pub fn agent(name: &str) -> String {
    format!("/agent/{name}")
}

/// Edge `a`-`b`: formation error, channel energy, port powers.
pub fn edge(a: &str, b: &str) -> String {
    format!("/edge/{a}-{b}")
}

/// Directed link `from` -> `to`: its packet and energy ledger.
pub fn link(from: &str, to: &str) -> String {
    format!("/link/{from}-{to}")
}

/// Agent process `name`'s loop timing (`coop run`).
pub fn timing(name: &str) -> String {
    format!("/timing/{name}")
}

pub const AGENT_SCHEMA_NAME: &str = "coop.LiveAgent";
pub const EDGE_SCHEMA_NAME: &str = "coop.LiveEdge";
pub const LINK_SCHEMA_NAME: &str = "coop.LiveLink";
pub const TIMING_SCHEMA_NAME: &str = "coop.LiveTiming";

pub const AGENT_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "coop.LiveAgent",
  "description": "One agent at one shown control step.",
  "type": "object",
  "properties": {
    "t": {"type": ["number", "null"], "description": "sample time (s)"},
    "z": {"type": "array", "items": {"type": ["number", "null"]}, "description": "cooperative coordinates z (m)"},
    "z_dot": {"type": "array", "items": {"type": ["number", "null"]}, "description": "dz/dt (m/s)"},
    "tau": {"type": "array", "items": {"type": ["number", "null"]}, "description": "applied input after limits (N m or N)"},
    "storage_j": {"type": ["number", "null"], "description": "closed-loop storage: H_d for IDA-PBC, U for r-PBC (J)"},
    "energy_j": {"type": ["number", "null"], "description": "physical energy H (J)"},
    "singular": {"type": "boolean", "description": "damped least squares used near a singularity"}
  },
  "required": ["t", "z", "z_dot", "tau", "storage_j", "energy_j", "singular"]
}"#;

pub const EDGE_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "coop.LiveEdge",
  "description": "One edge at one shown control step.",
  "type": "object",
  "properties": {
    "t": {"type": ["number", "null"], "description": "sample time (s)"},
    "error_m": {"type": ["number", "null"], "description": "formation error |z_a - z_b + z*_ab| (m)"},
    "ledger_j": {"type": ["number", "null"], "description": "channel energy E_ch (J), never negative for a passive channel"},
    "power_a_w": {"type": ["number", "null"], "description": "power into the channel at port a (W)"},
    "power_b_w": {"type": ["number", "null"], "description": "power into the channel at port b (W)"}
  },
  "required": ["t", "error_m", "ledger_j", "power_a_w", "power_b_w"]
}"#;

pub const LINK_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "coop.LiveLink",
  "description": "One directed link's ledger so far, from its ends' counters.",
  "type": "object",
  "properties": {
    "t": {"type": ["number", "null"], "description": "sample time (s)"},
    "packets_sent": {"type": "integer"},
    "packets_received": {"type": "integer", "description": "handed to the receiving end"},
    "packets_used": {"type": "integer"},
    "packets_late": {"type": "integer"},
    "packets_rejected": {"type": "integer"},
    "packets_lost": {"type": ["integer", "null"], "description": "coop sim only; coop run reports it at the end"},
    "packets_in_flight": {"type": ["integer", "null"], "description": "coop sim only"},
    "energy_sent_j": {"type": ["number", "null"], "description": "energy sent into the link (J)"},
    "energy_drawn_j": {"type": ["number", "null"], "description": "energy the receiving end drew from it (J)"}
  },
  "required": ["t", "packets_sent", "packets_received", "packets_used", "packets_late", "packets_rejected", "energy_sent_j", "energy_drawn_j"]
}"#;

pub const TIMING_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "coop.LiveTiming",
  "description": "One agent process's loop timing at one shown control step.",
  "type": "object",
  "properties": {
    "t": {"type": ["number", "null"], "description": "sample time (s)"},
    "k": {"type": "integer", "description": "control step"},
    "cycles": {"type": "integer"},
    "deadline_misses": {"type": "integer"},
    "skipped": {"type": "integer", "description": "grid points skipped"},
    "wake_latency_ns": {"type": "integer", "description": "this cycle's wake-up latency (ns)"},
    "compute_ns": {"type": "integer", "description": "this cycle's compute time (ns)"},
    "wake_q_ns": {"type": "array", "items": {"type": "integer"}, "description": "the loop's last cycle only: wake-up latency p50, p90, p99, p99.9, p99.99, max (ns)"},
    "compute_q_ns": {"type": "array", "items": {"type": "integer"}, "description": "the loop's last cycle only: compute time p50, p99, max (ns)"}
  },
  "required": ["t", "k", "cycles", "deadline_misses", "skipped", "wake_latency_ns", "compute_ns"]
}"#;
