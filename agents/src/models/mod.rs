//! Concrete mechanical models of agents.

pub mod panda;
