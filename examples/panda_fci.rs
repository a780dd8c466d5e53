//! A Panda over FCI with the r-PBC law (Thm 4, the paper's Section 7 experiment), beside a
//! simulated Elisa-3: `CooperativeAgent::control` runs the Panda's loop at the robot's 1 kHz
//! (its state stream paces it, as in libfranka's `Robot::control`), and the callback steps
//! the Elisa-3 and prints the formation error.
//!
//! `cargo run -p coop-examples --bin panda_fci -- ROBOT_ADDRESS [SECONDS]`, e.g. against the
//! emulator: `coop emulate panda --port 1337 &` then `... -- 127.0.0.1:1337 2`.
//! On a real robot this moves it: read docs/deploy.md (safety checklist) first.

use std::cell::RefCell;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::rc::Rc;

use coop::network::WavePacket;
use coop::rt::MonotonicClock;
use coop::{AgentLinks, CooperativeAgent, SimulatedNetwork};

/// The simulated network shared by the Panda's loop and the callback that steps the Elisa-3.
#[derive(Clone)]
struct Shared(Rc<RefCell<SimulatedNetwork>>);

impl AgentLinks for Shared {
    fn deliver_due(&mut self, e: usize, slot: usize, t: f64, f: &mut dyn FnMut(&WavePacket)) {
        self.0.borrow_mut().deliver_due(e, slot, t, f);
    }
    fn send(&mut self, e: usize, slot: usize, p: &WavePacket, t: f64) {
        self.0.borrow_mut().send(e, slot, p, t);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let robot = args
        .next()
        .ok_or("usage: panda_fci ROBOT_ADDRESS [SECONDS] (e.g. 127.0.0.1:1337)")?;
    let seconds: f64 = args.next().map_or(Ok(2.0), |s| s.parse())?;
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-e2-leaderless.toml");
    let text = std::fs::read_to_string(&path)?
        .replacen(
            "name = \"panda\"\n",
            &format!("name = \"panda\"\nbackend = {{ kind = \"panda-fci\", robot = \"{robot}\", protocol = \"v5\" }}\n"),
            1,
        )
        .replace("duration_s = 10.0", &format!("duration_s = {seconds}"));
    let scenario = coop::scenario::parse(&path.display().to_string(), &text, "e2")?;
    let network = Shared(Rc::new(RefCell::new(SimulatedNetwork::of(&scenario)?)));
    // Opens the robot (connects, reads its state); nothing moves until `control` starts it.
    let mut panda = CooperativeAgent::from_scenario(&scenario, "panda")?;
    let mut elisa = CooperativeAgent::from_scenario(&scenario, "elisa3")?;
    let mut elisa_error = None;
    let mut partner = network.clone();
    let steps = panda.control(&mut network.clone(), &MonotonicClock, |step| {
        if let Err(e) = elisa.step(&mut partner) {
            elisa_error = Some(e);
            return ControlFlow::Break(());
        }
        let (zp, ze) = (step.signals.z, elisa.signals().z);
        if step.k % 500 == 0 {
            let err = ((zp[0] - ze[0]).powi(2) + (zp[1] - ze[1]).powi(2)).sqrt();
            println!(
                "t = {:4.2} s  panda z = ({:+.3}, {:+.3}) m  |z_p - z_e| = {err:.4} m",
                step.t_s, zp[0], zp[1]
            );
        }
        ControlFlow::Continue(())
    })?;
    if let Some(e) = elisa_error {
        return Err(e.into());
    }
    println!("{steps} steps at the robot's rate; robot stopped");
    Ok(())
}
