//! A run on several threads equals the same run on one, to the bit: every agent's trajectory,
//! every edge's waves and ledger at every step, and every link's end-of-run ledger.

use coop_engine::observe::{AgentSample, EdgeSample, ObserverError, RunMeta, RunObserver};
use coop_engine::{self as sim, summary::Summary, SimOptions, PARALLEL_MIN_AGENTS};
use coop_network::{LossConfig, ReorderConfig};
use coop_scenario::generate::{generate, Formation, GenerateSpec, Topology};
use coop_scenario::{Method, Scenario};

/// Every sample's bits, in the order they came.
#[derive(Default)]
struct Bits(Vec<u64>);
impl Bits {
    fn push(&mut self, xs: &[f64]) {
        self.0.extend(xs.iter().map(|x| x.to_bits()));
    }
}
impl RunObserver for Bits {
    fn start(&mut self, _meta: &RunMeta) -> Result<(), ObserverError> {
        Ok(())
    }
    fn agent(&mut self, i: usize, s: &AgentSample<'_>) {
        self.0.push(i as u64);
        self.push(&[s.t_s, s.energy_j, s.storage_j, s.singular as u8 as f64]);
        for xs in [s.q, s.q_dot, s.z, s.z_dot, s.r, s.tau, s.tau_c] {
            self.push(xs);
        }
    }
    fn edge(&mut self, e: usize, s: &EdgeSample<'_>) {
        self.0.push(e as u64);
        self.push(s.wave_a);
        self.push(s.wave_b);
        self.push(&[s.power_a_w, s.power_b_w, s.ledger_j, s.error_m]);
    }
    fn finish(&mut self) -> Result<(), ObserverError> {
        Ok(())
    }
}

fn scenario(topology: Topology, agents: usize, method: Method, delay_s: Option<f64>) -> Scenario {
    let text = generate(&GenerateSpec {
        topology,
        agents,
        method,
        seed: 7,
        radius_m: None,
        leaders: 1,
        formation: Formation::Circle,
        duration_s: 0.25,
        delay_s,
    })
    .expect("generates");
    coop_scenario::parse("generated.toml", &text, "generated").expect("loads")
}

fn run(s: &Scenario, threads: usize) -> (Summary, Vec<u64>) {
    let mut bits = Bits::default();
    let options = SimOptions {
        threads: Some(threads),
        ..SimOptions::default()
    };
    let mut summary = sim::run(s, &options, &mut [&mut bits]).expect("runs");
    summary.wall_time_s = 0.0;
    (summary, bits.0)
}

fn assert_parallel_equals_serial(s: &Scenario) {
    assert!(
        s.agents.len() >= PARALLEL_MIN_AGENTS,
        "large enough to run in parallel"
    );
    let (serial, serial_bits) = run(s, 1);
    for threads in [2, 3] {
        let (parallel, parallel_bits) = run(s, threads);
        assert_eq!(serial_bits.len(), parallel_bits.len());
        if let Some(at) = (0..serial_bits.len()).find(|&i| serial_bits[i] != parallel_bits[i]) {
            panic!("{threads} threads: sample word {at} differs from one thread");
        }
        // The summary holds every link's ledger (sent, lost, delivered, in flight, energies)
        // and every agent's end state.
        assert_eq!(serial, parallel, "{threads} threads");
    }
    assert!(
        serial.links.iter().all(|l| l.packets_sent > 0),
        "every link carried packets"
    );
}

#[test]
fn a_ring_on_several_threads_equals_one_thread_to_the_bit() {
    let s = scenario(Topology::Ring, 600, Method::RPbc, None);
    assert_parallel_equals_serial(&s);
}

#[test]
fn a_random_geometric_graph_with_delay_and_loss_on_several_threads_equals_one_thread() {
    let mut s = scenario(Topology::RandomGeometric, 400, Method::RPbc, Some(0.02));
    for pair in s.network.links.iter_mut() {
        for link in pair.iter_mut() {
            link.loss = LossConfig::Bernoulli { p: 0.1 };
            link.reorder = Some(ReorderConfig {
                probability: 0.2,
                max_extra_s: 0.005,
            });
        }
    }
    let (serial, _) = run(&s, 1);
    assert!(
        serial.links.iter().map(|l| l.packets_lost).sum::<u64>() > 0,
        "the links lose packets"
    );
    assert_parallel_equals_serial(&s);
}

#[test]
fn an_ida_pbc_ring_on_several_threads_equals_one_thread() {
    let s = scenario(Topology::Ring, 300, Method::IdaPbc, None);
    assert_parallel_equals_serial(&s);
}
