//! `coop recover FILE.mcap [-o OUT]`: a complete, indexed MCAP file from one that was never
//! finished (a killed recorder or launcher, a full disk), and what was lost.
//!
//! A run records into `<name>.<tag>.partial.mcap` beside its target and renames it to
//! `<name>.mcap` only when finished, so after a crash the target is missing and the partial file
//! is there. FILE may be either: `coop recover r.mcap` finds the one partial recording of
//! `r.mcap` and writes the recovered file as `r.mcap`; `coop recover r.k3j9x2ab.partial.mcap`
//! (or any unfinished MCAP file) writes `r.recovered.mcap`. The input is never changed or
//! removed.

use super::Failure;
use anyhow::anyhow;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct RecoverArgs {
    /// The unfinished recording: a run's target `<name>.mcap` whose recording was never
    /// finished (its `<name>.<tag>.partial.mcap` is read), the partial file itself, or any MCAP
    /// file without its summary and footer.
    pub file: PathBuf,
    /// Write the recovered file here (replaced whole if it exists). Default: FILE itself when
    /// FILE names a missing target, else `<name>.recovered.mcap` beside FILE, which must not
    /// exist yet.
    #[arg(long, short)]
    pub output: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(args: &RecoverArgs) -> Result<(), Failure> {
    let (input, default) = if args.file.is_file() {
        (args.file.clone(), default_output(&args.file))
    } else {
        match partials_of(&args.file)?.as_slice() {
            [] => {
                return Err(Failure::BadInput(anyhow!(
                    "{}: no such file, and no unfinished recording of it ({}) beside it",
                    args.file.display(),
                    partial_pattern(&args.file)
                )))
            }
            [one] => {
                if !args.quiet {
                    println!(
                        "{} was never finished; reading its partial recording {}",
                        args.file.display(),
                        one.display()
                    );
                }
                (one.clone(), args.file.clone())
            }
            many => {
                return Err(Failure::BadInput(anyhow!(
                    "{}: no such file, and {} unfinished recordings of it; name one:\n  {}",
                    args.file.display(),
                    many.len(),
                    many.iter()
                        .map(|p| p.display().to_string())
                        .collect::<Vec<_>>()
                        .join("\n  ")
                )))
            }
        }
    };
    let output = match &args.output {
        Some(o) => o.clone(),
        None => {
            if default.exists() {
                return Err(Failure::BadInput(anyhow!(
                    "{} exists; choose where to write with -o OUT",
                    default.display()
                )));
            }
            default
        }
    };
    let recovery = coop_record::recover(&input, &output).map_err(|e| match e {
        coop_record::RecordError::BadOptions(_) | coop_record::RecordError::Read { .. } => {
            Failure::BadInput(anyhow::Error::new(e))
        }
        e => Failure::Runtime(anyhow::Error::new(e)),
    })?;
    if !args.quiet {
        print!("{recovery}");
    }
    Ok(())
}

/// `<stem>.*.partial.<ext>` of target `file`, for messages.
fn partial_pattern(file: &Path) -> String {
    let (stem, ext) = stem_ext(file);
    format!("{stem}.*.partial{ext}")
}

fn stem_ext(file: &Path) -> (String, String) {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = file
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    (stem, ext)
}

/// The partial recordings of target `file` in its directory: `<stem>.<tag>.partial.<ext>`, the
/// names `coop_output::AtomicFile` gives, regular files only (sorted).
fn partials_of(file: &Path) -> Result<Vec<PathBuf>, Failure> {
    let dir = match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (stem, ext) = stem_ext(file);
    let head = format!("{stem}.");
    let tail = format!(".partial{ext}");
    let entries = match std::fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) => {
            return Err(Failure::BadInput(anyhow!(
                "{}: no such file, and its directory cannot be read: {e}",
                file.display()
            )))
        }
    };
    let mut found: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let tag = name
                .strip_prefix(&head)
                .and_then(|rest| rest.strip_suffix(&tail));
            tag.is_some_and(|t| !t.is_empty() && t.bytes().all(|b| b.is_ascii_alphanumeric()))
                && e.file_type().is_ok_and(|t| t.is_file())
        })
        .map(|e| e.path())
        .collect();
    found.sort();
    Ok(found)
}

/// `r.<tag>.partial.mcap` and `r.mcap` both become `r.recovered.mcap`, in FILE's directory.
fn default_output(file: &Path) -> PathBuf {
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(".mcap").unwrap_or(&name);
    let stem = match stem.strip_suffix(".partial") {
        // Drop the partial file's random tag too.
        Some(s) => s.rsplit_once('.').map_or(s, |(base, _tag)| base),
        None => stem,
    };
    file.with_file_name(format!("{stem}.recovered.mcap"))
}

#[cfg(test)]
mod tests {
    use super::{default_output, partials_of};
    use std::path::Path;

    #[test]
    fn the_default_output_drops_the_partial_tag() {
        let o = |p: &str| default_output(Path::new(p)).display().to_string();
        assert_eq!(o("/d/r.k3j9x2ab.partial.mcap"), "/d/r.recovered.mcap");
        assert_eq!(o("/d/run.2.mcap"), "/d/run.2.recovered.mcap");
        assert_eq!(o("x"), "x.recovered.mcap");
    }

    #[test]
    fn a_target_finds_only_its_own_partial_files() {
        let d = tempfile::tempdir().unwrap();
        for name in [
            "r.k3j9x2ab.partial.mcap",
            "r.2.mcap",
            "r.x.y.partial.mcap",
            "rr.k3j9x2ab.partial.mcap",
            "r.k3j9x2ab.partial.json",
        ] {
            std::fs::write(d.path().join(name), b"").unwrap();
        }
        std::fs::create_dir(d.path().join("r.dir0000.partial.mcap")).unwrap();
        let found = partials_of(&d.path().join("r.mcap")).unwrap();
        assert_eq!(found, [d.path().join("r.k3j9x2ab.partial.mcap")]);
    }
}
