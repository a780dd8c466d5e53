//! Scenario files: the TOML schema ([`schema`]), its validation into typed, checked values
//! ([`validate`]), the graph checks every file passes ([`feasibility`]: connected, feasible
//! formation), and errors that name the file, line, field and bad value ([`ScenarioError`]).
//! The schema is documented for users in `scenarios/README.md`.

pub mod error;
pub mod feasibility;
pub mod schema;
pub mod validate;

pub use error::ScenarioError;
pub use validate::{
    load, parse, AgentSpec, BackendSpec, EdgeSpec, LeaderSpec, Method, ModelSpec, PotentialSpec,
    Scenario,
};
