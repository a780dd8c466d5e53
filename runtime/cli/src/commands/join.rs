//! `coop join HOST.json...`: the summaries (and recordings) of one run's hosts as one
//! (see [`coop_deploy::join`] and [`coop_record::join`]).

use super::Failure;
use anyhow::{anyhow, Context};
use coop_deploy::join::{join, HostSummary};
use coop_deploy::launch::RunSummary;
use std::path::PathBuf;

/// Largest host summary read (bytes).
const MAX_SUMMARY_BYTES: u64 = 64 << 20;

#[derive(clap::Args, Debug)]
pub struct JoinArgs {
    /// Each host's `--summary` of the run (`coop run SCENARIO --host NAME --summary ...`).
    #[arg(required = true)]
    pub summaries: Vec<PathBuf>,
    /// Where to write the joined summary (JSON).
    #[arg(long)]
    pub summary: PathBuf,
    /// Each host's `--record` of the run, to join into `--record-out`.
    #[arg(long, num_args = 1.., value_name = "MCAP")]
    pub recordings: Vec<PathBuf>,
    /// Where to write the joined recording (MCAP).
    #[arg(long, value_name = "MCAP", requires = "recordings")]
    pub record_out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

fn read_summary(path: &PathBuf) -> Result<HostSummary, Failure> {
    let bad = |m: String| Failure::BadInput(anyhow!("{}: {m}", path.display()));
    let meta = std::fs::metadata(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    if !meta.is_file() || meta.len() > MAX_SUMMARY_BYTES {
        return Err(bad(format!(
            "not a regular file of at most {MAX_SUMMARY_BYTES} bytes"
        )));
    }
    let text = std::fs::read(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let summary: RunSummary =
        serde_json::from_slice(&text).map_err(|e| bad(format!("not a coop run summary: {e}")))?;
    Ok(HostSummary {
        file: path.display().to_string(),
        summary,
    })
}

/// Joins and writes; returns the joined summary (for `coop run` with every host here).
pub fn join_files(args: &JoinArgs) -> Result<RunSummary, Failure> {
    let parts = args
        .summaries
        .iter()
        .map(read_summary)
        .collect::<Result<Vec<_>, _>>()?;
    let (joined, notes) = join(parts).map_err(|e| Failure::BadInput(e.into()))?;
    let json = serde_json::to_string_pretty(&joined).context("serialising the summary")?;
    std::fs::write(&args.summary, json + "\n")
        .with_context(|| format!("writing {}", args.summary.display()))?;
    if !args.quiet {
        println!(
            "joined the summaries of hosts {} into {}",
            joined.run.joined_hosts.join(", "),
            args.summary.display()
        );
        for (link, sent, counted) in &notes.link_ends {
            println!(
                "link {link}: sender sent {sent}, receiving emulator counted {counted} ({} not arrived)",
                sent.saturating_sub(*counted)
            );
        }
    }
    for (host, what) in &notes.disagreements {
        eprintln!("coop: warning: host {host}'s {what} differ from the first host's");
    }
    if let Some(out) = &args.record_out {
        let report = coop_record::join::join_recordings(&args.recordings, out)
            .map_err(|e| Failure::Runtime(e.into()))?;
        if !args.quiet {
            println!(
                "joined {} recordings into {}: {} messages on {} channels ({} duplicates of another host's left out)",
                args.recordings.len(),
                out.display(),
                report.messages,
                report.channels,
                report.duplicates
            );
        }
    }
    if !notes.links_missing.is_empty() {
        return Err(Failure::Runtime(anyhow!(
            "no host's summary has the link(s) {}: is a host's summary missing?",
            notes.links_missing.join(", ")
        )));
    }
    Ok(joined)
}

pub fn run(args: &JoinArgs) -> Result<(), Failure> {
    join_files(args).map(|_| ())
}
