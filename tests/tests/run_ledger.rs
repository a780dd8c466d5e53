//! The per-link ledger of lock-step `coop run` (issue 12): the Panda and the Elisa-3 of E2 with
//! the Elisa-3 at 1, 2, 3 and 10 times the Panda's period, over a clean and over a delayed, lossy
//! network. The ledger the launcher builds from the emulator's link counters and the agents'
//! end counters equals `coop sim`'s to the bit, `E_out <= E_in` on every link, every packet is
//! accounted for (`sent + duplicated = delivered + lost + late + rejected + in flight`), and
//! each edge's two links hold its channel energy `E_ch` to rounding.

#[path = "support/run.rs"]
mod support;

use std::process::Command;
use std::time::Duration;
use support::*;

fn check_ledger(s: &serde_json::Value, what: &str) {
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"));
    let u = |v: &serde_json::Value, k: &str| v[k].as_u64().unwrap_or_else(|| panic!("{k}: {v}"));
    let links = s["links"].as_array().unwrap();
    assert_eq!(links.len(), 2, "{what}");
    for l in links {
        let (e_in, e_out) = (f(l, "energy_in_j"), f(l, "energy_out_j"));
        assert!(
            e_out <= e_in + 1e-12,
            "{what}: E_out {e_out} > E_in {e_in}: {l}"
        );
        assert_eq!(l["packets_unaccounted"], 0, "{what}: {l}");
        assert_eq!(
            u(l, "packets_sent") + u(l, "packets_duplicated"),
            u(l, "packets_delivered")
                + u(l, "packets_lost")
                + u(l, "packets_late")
                + u(l, "packets_rejected")
                + u(l, "packets_in_flight"),
            "{what}: {l}"
        );
        assert!(
            f(l, "energy_unaccounted_j").abs() <= 1e-12 * (1.0 + e_in),
            "{what}: {l}"
        );
    }
    let stored: f64 = links
        .iter()
        .map(|l| f(l, "energy_in_j") - f(l, "energy_out_j"))
        .sum();
    let ech = f(&s["edges"][0], "channel_energy_j");
    assert!(
        (stored - ech).abs() <= 1e-12 * (1.0 + stored.abs()),
        "{what}: links {stored} J, E_ch {ech} J"
    );
}

#[test]
fn lockstep_ledger_equals_sim_for_rate_ratios_1_2_3_10_with_and_without_delay_and_loss() {
    let dir = Scratch::new("ledger");
    let text = std::fs::read_to_string(scenario("paper-e2-leaderless.toml")).unwrap();
    let networks = [
        ("clean", ""),
        (
            "lossy",
            "[network.link]\ndelay = { kind = \"random-walk\", t_min_s = 0.02, t_max_s = 0.1, max_rate = 0.5 }\nloss = { kind = \"bernoulli\", p = 0.1 }\n",
        ),
    ];
    for ratio in [1u32, 2, 3, 10] {
        for (name, link) in networks {
            let what = format!("ratio {ratio}, {name}");
            let period = format!("period_s = {}", 0.001 * ratio as f64);
            let t = text.replace("period_s = 0.01", &period).replacen(
                "[[agents]]",
                &format!("{link}\n[[agents]]"),
                1,
            );
            let sc = dir.join(format!("e2-{ratio}-{name}.toml"));
            std::fs::write(&sc, t).unwrap();
            let (sim_json, run_json) = (
                dir.join(format!("sim-{ratio}-{name}.json")),
                dir.join(format!("run-{ratio}-{name}.json")),
            );
            // 0.5 s + 1 ms: for ratios 2, 3 and 10 the run ends inside a block.
            let st = Command::new(coop())
                .args(["sim", "-q", "--duration", "0.501"])
                .arg(&sc)
                .arg("--summary")
                .arg(&sim_json)
                .status()
                .unwrap();
            assert!(st.success(), "{what}");
            let run = Launch::start(&[
                sc.to_str().unwrap(),
                "--lockstep",
                "-q",
                "--duration",
                "0.501",
                "--summary",
                run_json.to_str().unwrap(),
            ]);
            let (status, err) = run.finish(Duration::from_secs(60));
            assert!(status.success(), "{what}: coop run failed: {err}");
            let (a, b) = (json(&sim_json), json(&run_json));
            check_ledger(&a, &format!("sim, {what}"));
            check_ledger(&b, &format!("run, {what}"));
            assert_eq!(a["links"], b["links"], "{what}: ledgers differ");
            assert_eq!(a["edges"], b["edges"], "{what}: edges differ");
        }
    }
}

/// Real time over the paper's 0.3-1 s delays: the first packet of a link comes only after its
/// delay, which is waiting, not silence (`silent_since_s` used to read 0.05 in every run), and the
/// ledger balances with packets between the processes at the end.
#[test]
fn realtime_run_over_long_delays_is_not_silent_and_balances() {
    let dir = Scratch::new("ledger-rt");
    let summary = dir.join("s3.json");
    let run = Launch::start(&[
        scenario("paper-s3-delay-rpbc.toml").to_str().unwrap(),
        "-q",
        "--duration",
        "1.5",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    let (status, err) = run.finish(Duration::from_secs(60));
    assert!(status.success(), "coop run failed: {err}");
    let s = json(&summary);
    for a in s["run"]["agents"].as_array().unwrap() {
        assert!(a["silent_since_s"].is_null(), "{a}");
        assert_eq!(a["ends_silent_at_end"], 0, "{a}");
    }
    for l in s["links"].as_array().unwrap() {
        assert_eq!(l["packets_unaccounted"], 0, "{l}");
        assert!(l["packets_delivered"].as_u64().unwrap() > 0, "{l}");
        assert!(
            l["energy_out_j"].as_f64().unwrap() <= l["energy_in_j"].as_f64().unwrap() + 1e-12,
            "{l}"
        );
    }
}
