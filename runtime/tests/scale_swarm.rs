//! The parallel point-mass path gives the same trajectories as the general simulator,
//! bit for bit (same operations in the same order), on a 20-agent ring for 1 s, both methods,
//! with leaders and a circle formation.

use coop_runtime::generate::{generate, Formation, GenerateSpec, Topology};
use coop_runtime::observe::{AgentSample, EdgeSample, RunMeta, RunObserver};
use coop_runtime::scenario::{self, Method};
use coop_runtime::sim::{self, SimOptions};
use coop_runtime::swarm;

/// Every agent's q, q_dot, tau and every edge's error, in call order.
#[derive(Default, PartialEq, Debug)]
struct Trace {
    values: Vec<u64>,
    calls: Vec<(char, usize)>,
}

impl RunObserver for Trace {
    fn start(&mut self, _meta: &RunMeta) -> anyhow::Result<()> {
        Ok(())
    }
    fn agent(&mut self, i: usize, s: &AgentSample) {
        self.calls.push(('a', i));
        for v in s.q.iter().chain(s.q_dot).chain(s.tau).chain(s.tau_c) {
            self.values.push(v.to_bits());
        }
        self.values.push(s.storage_j.to_bits());
    }
    fn edge(&mut self, e: usize, s: &EdgeSample) {
        self.calls.push(('e', e));
        self.values.push(s.error_m.to_bits());
        self.values.push(s.ledger_j.to_bits());
    }
    fn finish(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

fn ring(method: Method) -> scenario::Scenario {
    let text = generate(&GenerateSpec {
        topology: Topology::Ring,
        agents: 20,
        method,
        seed: 11,
        radius_m: None,
        leaders: 2,
        formation: Formation::Circle,
        duration_s: 1.0,
    })
    .unwrap();
    scenario::parse("ring-20.toml", &text, "ring-20").unwrap()
}

#[test]
fn parallel_path_is_bit_identical_to_the_general_path() {
    for method in [Method::IdaPbc, Method::RPbc] {
        let sc = ring(method);
        assert!(swarm::supports(&sc));
        let mut general = Trace::default();
        let g = sim::run(&sc, &SimOptions::default(), &mut [&mut general]).unwrap();
        for parallel in [false, true] {
            let mut batch = Trace::default();
            let b = swarm::run_parallel(&sc, &SimOptions::default(), &mut [&mut batch], parallel)
                .unwrap();
            assert_eq!(
                general.calls, batch.calls,
                "{method:?} parallel = {parallel}"
            );
            assert!(
                general.values == batch.values,
                "{method:?} parallel = {parallel}: trajectories differ"
            );
            assert_eq!(g.agents, b.agents);
            assert_eq!(g.edges, b.edges);
            assert_eq!(g.energy, b.energy);
        }
        // The run moved: the comparison is not between two resting networks.
        assert!(g.agents.iter().map(|a| a.path_length_m).sum::<f64>() > 1e-2);
    }
}

#[test]
fn supports_point_masses_only() {
    let arms = scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios/paper-s1-ida-two-arms.toml"),
    )
    .unwrap();
    assert!(!swarm::supports(&arms));
}
