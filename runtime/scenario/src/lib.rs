//! # coop-scenario
//!
//! Scenario files: the TOML schema ([`schema`]), its validation ([`validate`]) into the checked
//! types of [`spec`], within the stated bounds on what a file may cost ([`limits`]: steps,
//! periods, network buffers, file sizes), which agents can use which method ([`method`]), the
//! graph checks every file passes ([`feasibility`]: connected, feasible formation), what
//! `coop run` needs beyond `coop sim` ([`runnable`]), and errors that name the file, line, field
//! and bad value ([`ScenarioError`]).
//! The schema is documented for users in `scenarios/README.md`.

// A ScenarioError carries the file, place, field, value and message (128 bytes); it is returned
// once per load, never on a hot path, so it is not boxed.
#![allow(clippy::result_large_err)]

pub mod analysis;
pub mod error;
pub mod feasibility;
pub mod generate;
pub mod hosts;
pub mod limits;
pub mod method;
pub mod runnable;
pub mod schema;
pub mod spec;
pub mod validate;

pub use analysis::{analyse_graph, scenario_graph, GraphAnalysis};
pub use error::ScenarioError;
pub use hosts::{HostSpec, TlsSpec};
pub use limits::Limits;
pub use spec::{
    AgentSpec, BackendSpec, EdgeSpec, LeaderSpec, Method, ModelSpec, PotentialSpec, Scenario,
};
pub use validate::{load, load_with, parse, parse_with};
