//! Running a sweep's runs on every core (rayon): each run is one `coop_engine::run` of its
//! checked scenario, the call `coop sim` makes, so each is deterministic and independent of the
//! others and of the thread it lands on. A run that diverges, faults or panics is recorded as such
//! and the others go on.

use std::panic::{catch_unwind, AssertUnwindSafe};

use coop_engine::{SimError, SimOptions};
use rayon::prelude::*;

use crate::plan::PreparedRun;
use crate::report::{RunOutcome, Status};

/// Runs one prepared run to its outcome.
pub fn run_one(run: &PreparedRun) -> RunOutcome {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // One thread per run: the sweep runs its runs on every core already.
        let options = SimOptions {
            threads: Some(1),
            ..SimOptions::default()
        };
        coop_engine::run(&run.scenario, &options, &mut [])
    }));
    match result {
        Ok(Ok(summary)) => RunOutcome::finished(summary),
        Ok(Err(e)) => {
            // A run that diverges now stops at its input bound (every agent's command is
            // checked against it before it is applied), or at a non-finite input.
            let status = match &e {
                SimError::Agent { fault, .. }
                    if matches!(
                        **fault,
                        coop_engine::agent::AgentFault::NonFiniteInput { .. }
                            | coop_engine::agent::AgentFault::TorqueLimit { .. }
                    ) =>
                {
                    Status::Diverged
                }
                _ => Status::Failed,
            };
            RunOutcome::stopped(status, e.to_string())
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".into());
            RunOutcome::stopped(Status::Failed, format!("panicked: {what}"))
        }
    }
}

/// Runs every run, `threads` at a time (`None`: one per core), calling `done` as each run
/// finishes (from the worker threads, in no particular order). Outcomes come back in run order.
pub fn run_all(
    runs: &[PreparedRun],
    threads: Option<usize>,
    done: &(dyn Fn(&PreparedRun, &RunOutcome) + Sync),
) -> Result<Vec<RunOutcome>, rayon::ThreadPoolBuildError> {
    let work = || {
        // One run per task: runs differ in length (a diverging one stops early).
        runs.par_iter()
            .with_max_len(1)
            .map(|r| {
                let outcome = run_one(r);
                done(r, &outcome);
                outcome
            })
            .collect()
    };
    match threads {
        None => Ok(work()),
        Some(n) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()?
            .install(work)),
    }
}
