//! A control law of your own on the simulated plant, cooperating with a scenario's agent.
//!
//! Agent `a` runs the scenario's IDA-PBC law; agent `b` runs `DampedFollower` below, a law
//! written here against `coop::agents::laws::CooperativeLaw` (it depends on nothing else). Both
//! point masses exchange their positions over the scenario's simulated network (50 ms delay),
//! and the formation error shrinks. Prints the error each second.

use coop::agents::laws::{CooperativeLaw, LawStep};
use coop::agents::models::PointMass;
use coop::agents::{MechanicalModel, Vector};
use coop::engine::agent::RobotAgent;
use coop::hal::SimulatedBackend;
use coop::{CooperativeAgent, SimulatedNetwork};

/// `tau = -dVc/dz - k_d z_dot`: the cooperative force of the edges (IDA-PBC hands each agent
/// the gradient of its edge potentials, eq. 24) with damping `k_d` (N s/m).
struct DampedFollower {
    k_d: f64,
}

impl CooperativeLaw<2, 2, 2, PointMass<2>> for DampedFollower {
    type Prepared = (Vector<2>, Vector<2>);
    fn method(&self) -> &'static str {
        "ida-pbc"
    }
    fn prepare(&self, m: &PointMass<2>, q: &Vector<2>, q_dot: &Vector<2>) -> Self::Prepared {
        (m.end_effector(q), m.jacobian(q) * q_dot)
    }
    fn output(p: &Self::Prepared) -> Vector<2> {
        p.0
    }
    fn z(p: &Self::Prepared) -> Vector<2> {
        p.0
    }
    fn z_dot(p: &Self::Prepared) -> Vector<2> {
        p.1
    }
    fn torque(&self, _: &PointMass<2>, p: &Self::Prepared, coop: &Vector<2>, _: f64) -> LawStep<2> {
        LawStep {
            tau: -coop - p.1 * self.k_d,
            storage: 0.0,
            singular: false,
        }
    }
}

const SCENARIO: &str = r#"
name = "custom-law"
method = "ida-pbc"
duration_s = 8.0
[control]
period_s = 0.001
[network.link]
delay = { kind = "constant", delay_s = 0.05 }
[[agents]]
name = "a"
model = "point-mass"
q0 = [0.0, 0.0]
ida_pbc = { kv = [2.0, 2.0] }
[[agents]]
name = "b"
model = "point-mass"
q0 = [0.4, -0.2]
ida_pbc = { kv = [2.0, 2.0] }
[[edges]]
a = "a"
b = "b"
gain = [4.0, 4.0]
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = coop::scenario::parse("custom-law.toml", SCENARIO, "custom-law")?;
    let mut network = SimulatedNetwork::of(&scenario)?;
    let model = PointMass::<2> { mass: 1.0 };
    let plant = SimulatedBackend::new(
        model,
        Vector::<2>::new(0.4, -0.2),
        Vector::<2>::zeros(),
        scenario.period_s,
        scenario.substeps,
    );
    let mine = RobotAgent::new(model, DampedFollower { k_d: 2.0 }, plant);
    let mut agents = [
        CooperativeAgent::from_scenario(&scenario, "a")?,
        CooperativeAgent::with_agent(&scenario, "b", Box::new(mine))?,
    ];
    let error = |agents: &[CooperativeAgent; 2]| {
        let (za, zb) = (agents[0].signals().z, agents[1].signals().z);
        ((za[0] - zb[0]).powi(2) + (za[1] - zb[1]).powi(2)).sqrt()
    };
    for k in 0..=agents[0].last_step() {
        for agent in agents.iter_mut() {
            agent.step(&mut network)?;
        }
        if k % 1000 == 0 {
            println!(
                "t = {:4.1} s  |z_a - z_b| = {:.4} m",
                k as f64 * scenario.period_s,
                error(&agents)
            );
        }
    }
    let e = error(&agents);
    println!("final formation error {e:.2e} m");
    if e > 0.05 {
        return Err(format!("the formation did not converge: {e} m").into());
    }
    Ok(())
}
