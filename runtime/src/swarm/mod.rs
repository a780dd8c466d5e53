//! The many-agent path of `coop sim`: networks of point masses (the feedback-linearised Elisa-3)
//! stepped in parallel across cores.
//!
//! Same math, same order of floating-point operations as [`crate::sim::run`], so trajectories
//! are bit-identical: each agent is the general simulator's [`SimAgent`] monomorphised for
//! `PointMass<2>` and its law (no boxing, one contiguous array), each edge is the general
//! [`SimEdge`] (the same coop_network edge sides, links and scattering). A step is
//! 1. measure every agent (parallel), 2. step every edge (parallel, ticks into a preallocated
//!    buffer), 3. gather each agent's cooperative input from its incident edges in ascending edge
//!    order (parallel; the same summation order as the general loop's `coop[a] += ...`), then the
//!    leader term, 4. command and integrate every agent (parallel). Observers, when given, see
//!    the same calls in the same order as in the general path, from the calling thread.
//!
//! No allocation per step: every buffer is sized before the loop.

mod run;

pub use run::{run, run_parallel};

use crate::scenario::{ModelSpec, PotentialSpec, Scenario};

/// Whether [`run`] can take this scenario: every agent a point mass without a null-space term,
/// every edge a quadratic potential, and the network the canonical one (one period of transport
/// delay, no loss; the general path's edges are built the same way for any `[network]` table, so
/// only the agent and edge kinds matter).
pub fn supports(scenario: &Scenario) -> bool {
    scenario
        .agents
        .iter()
        .all(|a| matches!(a.model, ModelSpec::PointMass { .. }))
        && scenario
            .edges
            .iter()
            .all(|e| e.potential == PotentialSpec::Quadratic)
}

/// Below this many agents the threads cost more than they save; the loop runs on the caller.
pub const PARALLEL_MIN_AGENTS: usize = 256;
