//! The two arms of `scenarios/paper-s2-rpbc-two-arms.toml` (r-PBC, scattering transformation)
//! stepped in your own loop over the scenario's simulated network, printing the formation error
//! each second; at the end, the same run by `coop sim` from code, which must agree to the bit.
//!
//! `cargo run -p coop-examples --bin own_loop [SCENARIO]`

use std::path::PathBuf;

use coop::{CooperativeAgent, SimulatedNetwork};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../scenarios/paper-s2-rpbc-two-arms.toml")
        });
    let scenario = coop::scenario::load(&path)?;
    let mut network = SimulatedNetwork::of(&scenario)?;
    let mut agents = scenario
        .agents
        .iter()
        .map(|a| CooperativeAgent::from_scenario(&scenario, &a.name))
        .collect::<Result<Vec<_>, _>>()?;
    let every_second = (1.0 / scenario.period_s).round() as u64;
    for k in 0..=agents[0].last_step() {
        for agent in agents.iter_mut() {
            agent.step(&mut network)?;
        }
        if k % every_second == 0 {
            let line: Vec<String> = scenario
                .edges
                .iter()
                .map(|e| {
                    let (za, zb) = (agents[e.a].signals().z, agents[e.b].signals().z);
                    let err = ((za[0] - zb[0] + e.z_star[0]).powi(2)
                        + (za[1] - zb[1] + e.z_star[1]).powi(2))
                    .sqrt();
                    format!("{}-{} {:.4} m", agents[e.a].name(), agents[e.b].name(), err)
                })
                .collect();
            println!(
                "t = {:4.1} s  {}",
                k as f64 * scenario.period_s,
                line.join("  ")
            );
        }
    }
    let sim = coop::engine::run(&scenario, &Default::default(), &mut [])?;
    let same = agents
        .iter()
        .zip(&sim.agents)
        .all(|(a, s)| a.signals().z == s.z_final);
    println!("equal to coop sim to the bit: {same}");
    if !same {
        return Err("the loop and coop sim differ".into());
    }
    Ok(())
}
