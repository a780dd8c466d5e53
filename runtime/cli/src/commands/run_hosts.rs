//! `coop run SCENARIO` for a scenario with `[[hosts]]` and no `--host`: every host's part on
//! this machine (a single lab PC, the tests). One `coop run SCENARIO --host NAME` per host, as
//! the hosts would run them, each with its own summary and recording in a private folder; then
//! `coop join` of their results into the outputs asked for.

use super::join::{join_files, JoinArgs};
use super::run::RunArgs;
use super::Failure;
use anyhow::{anyhow, Context};
use coop_deploy::signals;
use coop_scenario::Scenario;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Runs every host's part here and joins the results; returns the joined summary.
pub fn run_every_host_here(
    args: &RunArgs,
    scenario: &Scenario,
) -> Result<coop_deploy::launch::RunSummary, Failure> {
    signals::install_launcher();
    let exe = std::env::current_exe().context("finding the coop binary")?;
    let private = coop_deploy::private_folder::private_folder("coop-hosts-")
        .context("creating a private folder for the hosts' results")?;
    let mut children: Vec<(String, Child)> = Vec::new();
    let mut summaries = Vec::new();
    let mut recordings = Vec::new();
    for h in &scenario.hosts {
        let summary = private.path().join(format!("{}.json", h.name));
        let mut cmd = Command::new(&exe);
        cmd.arg("run")
            .arg(&args.scenario)
            .args(["--host", &h.name, "--quiet", "--summary"])
            .arg(&summary)
            .stdin(Stdio::null());
        if args.lockstep {
            cmd.arg("--lockstep");
        }
        if let Some(d) = args.duration {
            cmd.arg("--duration").arg(format!("{d}"));
        }
        if let Some(m) = &args.method {
            cmd.args(["--method", m]);
        }
        if let Some(r) = args.restart {
            cmd.args([
                "--restart",
                match r {
                    coop_deploy::launch::Restart::Never => "never",
                    coop_deploy::launch::Restart::OnFailure => "on-failure",
                },
            ]);
        }
        if let Some(t) = args.meet_timeout {
            cmd.arg("--meet-timeout")
                .arg(format!("{}", t.as_secs_f64()));
        }
        if let Some(f) = args.fifo {
            cmd.arg("--fifo").arg(f.to_string());
        }
        if args.record.is_some() {
            let r = private.path().join(format!("{}.mcap", h.name));
            cmd.arg("--record").arg(&r);
            recordings.push(r);
        }
        let child = cmd
            .spawn()
            .with_context(|| format!("starting host {}'s part", h.name))?;
        children.push((h.name.clone(), child));
        summaries.push(summary);
    }
    // Wait for every host; a stop signal is passed on (each host's launcher then stops its
    // part in order and writes its results).
    let mut failures = Vec::new();
    let mut forwarded = false;
    loop {
        let mut running = 0;
        for (name, child) in children.iter_mut() {
            match child.try_wait() {
                Ok(Some(status)) if !status.success() => {
                    let f = format!("host {name}: {status}");
                    if !failures.contains(&f) {
                        failures.push(f);
                    }
                }
                Ok(Some(_)) => {}
                Ok(None) => running += 1,
                Err(e) => failures.push(format!("host {name}: {e}")),
            }
        }
        if running == 0 {
            break;
        }
        if let Some(sig) = signals::stop_requested() {
            if !forwarded {
                for (_, c) in &children {
                    // SAFETY: kill(2) on a child we started and have not reaped.
                    unsafe { libc::kill(c.id() as i32, sig) };
                }
                forwarded = true;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let present: Vec<_> = summaries.iter().filter(|p| p.exists()).cloned().collect();
    let joined = if present.is_empty() {
        None
    } else {
        let out = args
            .summary
            .clone()
            .unwrap_or_else(|| private.path().join("joined.json"));
        let rec: Vec<_> = recordings.iter().filter(|p| p.exists()).cloned().collect();
        Some(join_files(&JoinArgs {
            summaries: present,
            summary: out,
            record_out: args.record.clone().filter(|_| !rec.is_empty()),
            recordings: rec,
            quiet: true,
        }))
    };
    if let Some(signal) = signals::stop_requested() {
        return Err(Failure::Stopped {
            signal,
            message: format!(
                "run stopped by {}; every host's part stopped{}",
                signals::name(signal),
                if matches!(joined, Some(Ok(_))) {
                    ", summaries joined"
                } else {
                    ""
                }
            ),
        });
    }
    match joined {
        Some(Ok(s)) if failures.is_empty() => Ok(s),
        Some(Ok(s)) => {
            if let Some(f) = &s.run.failure {
                failures.push(f.clone());
            }
            Err(Failure::Runtime(anyhow!(
                "run failed: {}",
                failures.join("; ")
            )))
        }
        Some(Err(e)) => Err(e),
        None => Err(Failure::Runtime(anyhow!(
            "no host wrote a summary: {}",
            failures.join("; ")
        ))),
    }
}
