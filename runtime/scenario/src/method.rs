//! Which agents can use which method: the rule, once. The loader asks it of every agent for the
//! file's `method` (and names the field), [`with_method`] asks it again for `--method`.

use crate::spec::{AgentSpec, Method, Scenario};

/// Why an agent cannot be run with a method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodMismatch {
    /// IDA-PBC needs the agent's `[agents.ida_pbc]` gains.
    NoIdaGains,
    /// r-PBC needs the agent's `[agents.r_pbc]` gains.
    NoRpbcGains,
    /// r-PBC needs a fully actuated agent, n = m (Section 5).
    Underactuated,
}

/// Whether an agent with these gain tables and dimensions `(n, m)` can run `method`; checked in
/// this order, so the first missing piece is named.
pub fn method_fits(
    method: Method,
    has_ida: bool,
    has_rpbc: bool,
    (n, m): (usize, usize),
) -> Result<(), MethodMismatch> {
    match method {
        Method::IdaPbc if !has_ida => Err(MethodMismatch::NoIdaGains),
        Method::RPbc if !has_rpbc => Err(MethodMismatch::NoRpbcGains),
        Method::RPbc if n != m => Err(MethodMismatch::Underactuated),
        _ => Ok(()),
    }
}

/// [`method_fits`] for a checked agent.
pub fn agent_fits(agent: &AgentSpec, method: Method) -> Result<(), MethodMismatch> {
    method_fits(
        method,
        agent.ida.is_some(),
        agent.rpbc.is_some(),
        agent.model.dims(),
    )
}

/// The scenario run with `method` instead of its own: every agent must carry that method's gains,
/// and r-PBC needs fully actuated agents.
pub fn with_method(mut scenario: Scenario, method: &str) -> Result<Scenario, String> {
    let m = Method::parse(method)
        .ok_or_else(|| "unknown method; use \"ida-pbc\" or \"r-pbc\"".to_string())?;
    for a in &scenario.agents {
        match agent_fits(a, m) {
            Ok(()) => {}
            Err(MethodMismatch::NoIdaGains) => {
                return Err(format!("agent {} has no [agents.ida_pbc] gains", a.name))
            }
            Err(MethodMismatch::NoRpbcGains) => {
                return Err(format!("agent {} has no [agents.r_pbc] gains", a.name))
            }
            Err(MethodMismatch::Underactuated) => {
                return Err(format!(
                    "agent {} ({}) is underactuated; r-PBC needs fully actuated agents",
                    a.name,
                    a.model.kind()
                ))
            }
        }
    }
    scenario.method = m;
    Ok(scenario)
}
