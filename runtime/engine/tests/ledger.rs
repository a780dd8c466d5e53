//! The per-link ledger tells the truth (issue 12): on every link of every shipped scenario
//! `E_out <= E_in`, every packet is accounted for (`sent + duplicated = delivered + lost + late +
//! rejected + in flight`), the energy identity holds, and each edge's two links agree with its
//! channel energy `E_ch` to rounding; the same for an edge between two rates (ratio 1, 2, 3 and
//! 10), with and without delay and loss, and with the run ending inside a rate-transition block.

use coop_engine::summary::Summary;
use coop_engine::{self as sim, SimOptions};
use std::path::PathBuf;

fn scenarios_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

/// Every check of the ledger on one summary; `what` names the run in failures.
pub fn assert_ledger_tells_the_truth(s: &Summary, what: &str) {
    for l in &s.links {
        let name = format!("{what}: {} -> {}", l.from, l.to);
        assert!(
            l.energy_out_j <= l.energy_in_j + 1e-12,
            "{name}: E_out {} > E_in {}",
            l.energy_out_j,
            l.energy_in_j
        );
        assert!(
            l.balanced(),
            "{name}: {} packets unaccounted: {l:?}",
            l.packets_unaccounted
        );
        assert_eq!(
            l.packets_sent + l.packets_duplicated,
            l.packets_delivered
                + l.packets_lost
                + l.packets_late
                + l.packets_rejected
                + l.packets_in_flight,
            "{name}"
        );
        let scale = 1.0 + l.energy_in_j;
        assert!(
            l.energy_unaccounted_j.abs() <= 1e-12 * scale,
            "{name}: {} J unaccounted",
            l.energy_unaccounted_j
        );
        assert!(l.energy_in_transit_j >= -1e-12 * scale, "{name}: {l:?}");
    }
    if s.method != "r-pbc" {
        return;
    }
    for e in &s.edges {
        let ech = e.channel_energy_j.expect("r-pbc reports E_ch");
        let links: Vec<_> = s
            .links
            .iter()
            .filter(|l| (l.from == e.a && l.to == e.b) || (l.from == e.b && l.to == e.a))
            .collect();
        assert_eq!(links.len(), 2, "{what}: both links of {} - {}", e.a, e.b);
        let stored: f64 = links.iter().map(|l| l.energy_in_j - l.energy_out_j).sum();
        let scale = 1.0 + links.iter().map(|l| l.energy_in_j).sum::<f64>();
        assert!(
            (stored - ech).abs() <= 1e-12 * scale,
            "{what}: {} - {}: links hold {stored} J, E_ch = {ech} J",
            e.a,
            e.b
        );
        assert!(e.channel_min_j.unwrap() >= -1e-12, "{what}: {e:?}");
    }
}

#[test]
fn every_shipped_scenario_keeps_a_true_ledger() {
    let mut files: Vec<_> = std::fs::read_dir(scenarios_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 12, "{files:?}");
    for f in files {
        let sc = coop_scenario::load(&f).unwrap_or_else(|e| panic!("{e}"));
        let s = sim::run(&sc, &SimOptions::default(), &mut [])
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!(s.links.len(), 2 * sc.edges.len());
        assert_ledger_tells_the_truth(&s, &f.display().to_string());
    }
}

/// The Panda and the Elisa-3 of E2 with the Elisa-3 at 1, 2, 3 and 10 times the Panda's period,
/// over a clean network and over a delayed, lossy one.
#[test]
fn rate_ratios_1_2_3_10_with_and_without_delay_and_loss() {
    let text = std::fs::read_to_string(scenarios_dir().join("paper-e2-leaderless.toml")).unwrap();
    let networks = [
        ("no delay", ""),
        (
            "delay and loss",
            "[network.link]\ndelay = { kind = \"random-walk\", t_min_s = 0.02, t_max_s = 0.1, max_rate = 0.5 }\nloss = { kind = \"bernoulli\", p = 0.1 }\n",
        ),
    ];
    for ratio in [1u32, 2, 3, 10] {
        for (name, link) in networks {
            let period = format!("period_s = {}", 0.001 * ratio as f64);
            let mut t = text.replace("period_s = 0.01", &period);
            assert!(t.contains(&period));
            t = t.replacen("[[agents]]", &format!("{link}\n[[agents]]"), 1);
            let sc = coop_scenario::parse("variant.toml", &t, "variant").unwrap();
            // 2.0 s and 2.001 s: for every ratio at least one ends inside a block.
            for duration in [2.0, 2.001] {
                let result = sim::run(
                    &sc,
                    &SimOptions {
                        duration_s: Some(duration),
                        ..Default::default()
                    },
                    &mut [],
                );
                let what = format!("ratio {ratio}, {name}, {duration} s");
                // A variant whose Panda asks beyond its input bound stops there (the scenario
                // loader's bound); the ledger of the steps run must tell the truth all the same.
                let s = match result {
                    Ok(s) => s,
                    Err(sim::SimError::Agent {
                        summary: Some(s), ..
                    }) => {
                        assert_ledger_tells_the_truth(&s, &what);
                        continue;
                    }
                    Err(e) => panic!("{what}: {e}"),
                };
                assert_ledger_tells_the_truth(&s, &what);
                let sent = s.links[0].packets_sent;
                let steps = s.steps + 1;
                assert_eq!(sent, steps / ratio as u64, "{what}: one packet per block");
            }
        }
    }
}
