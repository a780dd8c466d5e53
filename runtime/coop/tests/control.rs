//! The library path equals the simulator: agents of a scenario built with
//! `CooperativeAgent::from_scenario` and stepped in a loop of one's own, over the scenario's
//! simulated network, end where `coop sim` ends, to the bit (one rate, two rates, delay and
//! loss, both methods). `control` paces a simulated agent on the clock it is given.

use std::cell::RefCell;
use std::ops::ControlFlow;
use std::path::Path;

use coop::rt::{Clock, MonoNanos, VirtualClock};
use coop::{AgentLinks, ControlError, CooperativeAgent, SimulatedNetwork};

fn scenario(file: &str) -> coop::scenario::Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(file);
    coop::scenario::load(&path).unwrap()
}

fn own_loop_equals_sim(file: &str, duration_s: f64) {
    let mut sc = scenario(file);
    sc.duration_s = duration_s;
    let mut network = SimulatedNetwork::of(&sc).unwrap();
    let mut agents: Vec<_> = sc
        .agents
        .iter()
        .map(|a| CooperativeAgent::from_scenario(&sc, &a.name).unwrap())
        .collect();
    for _ in 0..=agents[0].last_step() {
        for a in agents.iter_mut() {
            a.step(&mut network).unwrap();
        }
    }
    let sim = coop::engine::run(&sc, &Default::default(), &mut []).unwrap();
    for (a, s) in agents.iter().zip(&sim.agents) {
        assert_eq!(a.signals().z, s.z_final, "{file}: agent {}", a.name());
        let n = a.signals().n;
        assert_eq!(
            &a.signals().q[..n],
            &s.q_final[..],
            "{file}: agent {}",
            a.name()
        );
    }
}

#[test]
fn two_arms_r_pbc_in_ones_own_loop_equal_coop_sim() {
    own_loop_equals_sim("paper-s2-rpbc-two-arms.toml", 2.0);
}

#[test]
fn two_arms_ida_pbc_in_ones_own_loop_equal_coop_sim() {
    own_loop_equals_sim("paper-s1-ida-two-arms.toml", 2.0);
}

#[test]
fn delay_and_loss_in_ones_own_loop_equal_coop_sim() {
    own_loop_equals_sim("paper-s3-delay-loss-rpbc.toml", 2.0);
}

#[test]
fn two_rates_in_ones_own_loop_equal_coop_sim() {
    own_loop_equals_sim("paper-e2-leaderless.toml", 1.0);
}

#[test]
fn an_unknown_agent_is_named_with_the_known_ones() {
    let sc = scenario("paper-s2-rpbc-two-arms.toml");
    let e = CooperativeAgent::from_scenario(&sc, "arm_c").err().unwrap();
    assert!(matches!(e, ControlError::UnknownAgent { .. }));
    let text = e.to_string();
    assert!(
        text.contains("arm_c") && text.contains("arm_a, arm_b"),
        "{text}"
    );
}

/// A free-running virtual clock that keeps every deadline it was asked to sleep until.
struct Recording {
    clock: VirtualClock,
    sleeps: RefCell<Vec<MonoNanos>>,
}

impl Clock for Recording {
    fn now(&self) -> MonoNanos {
        self.clock.now()
    }
    fn sleep_until(&self, deadline: MonoNanos) {
        self.sleeps.borrow_mut().push(deadline);
        self.clock.sleep_until(deadline);
    }
}

/// Packets of agent `arm_a` go nowhere; none arrive (its partner is silent).
struct Silent;

impl AgentLinks for Silent {
    fn deliver_due(
        &mut self,
        _: usize,
        _: usize,
        _: f64,
        _: &mut dyn FnMut(&coop::network::WavePacket),
    ) {
    }
    fn send(&mut self, _: usize, _: usize, _: &coop::network::WavePacket, _: f64) {}
}

#[test]
fn control_paces_on_the_clocks_grid_and_stops_when_the_callback_says() {
    let sc = scenario("paper-s2-rpbc-two-arms.toml");
    let mut arm = CooperativeAgent::from_scenario(&sc, "arm_a").unwrap();
    let start = 5_000_000_000;
    let clock = Recording {
        clock: VirtualClock::free_running(start),
        sleeps: RefCell::new(Vec::new()),
    };
    let mut seen = Vec::new();
    let steps = arm
        .control(&mut Silent, &clock, |step| {
            seen.push((step.k, step.t_s));
            if step.k == 99 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert_eq!(steps, 100);
    assert_eq!(seen.len(), 100);
    assert_eq!(seen[42], (42, 42.0 * sc.period_s));
    let period_ns = (sc.period_s * 1e9).round() as u64;
    let sleeps = clock.sleeps.borrow();
    assert_eq!(sleeps.len(), 100);
    for (k, &d) in sleeps.iter().enumerate() {
        assert_eq!(d, start + k as u64 * period_ns, "step {k}");
    }
    drop(sleeps);
    // It goes on where it stopped, to the scenario's last step.
    let rest = arm
        .control(&mut Silent, &clock, |_| ControlFlow::Continue(()))
        .unwrap();
    assert_eq!(100 + rest, arm.last_step() + 1);
}
