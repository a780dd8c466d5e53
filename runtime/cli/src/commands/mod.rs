//! The `coop` subcommands, one file each. `main.rs` only parses arguments and dispatches.

pub mod check;
pub mod doctor;
pub mod generate;
pub mod join;
pub mod outputs;
pub mod recover;
pub mod run;
pub mod run_hosts;
pub mod sim;
pub mod sweep;

/// A command's failure: bad input (exit code 2), a failure while running (exit code 1), or a
/// run stopped by a signal (exit code 128 + the signal, as a shell reports a process killed by
/// it), after everything was brought to a safe stop and every result was written.
#[derive(Debug)]
pub enum Failure {
    BadInput(anyhow::Error),
    Runtime(anyhow::Error),
    Stopped { signal: i32, message: String },
}

impl Failure {
    /// The process exit code for this failure.
    pub fn exit_code(&self) -> i32 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Runtime(_) => 1,
            Failure::Stopped { signal, .. } => 128 + signal,
        }
    }
}

impl From<coop_scenario::ScenarioError> for Failure {
    fn from(e: coop_scenario::ScenarioError) -> Self {
        Failure::BadInput(anyhow::Error::new(e))
    }
}

/// The scenario at `path`, with `--method` applied when given, and `--duration` checked: what
/// `coop sim`, `coop run` and every child process of a run start from. Within the default
/// bounds; see [`load_scenario_with`].
pub fn load_scenario(
    path: &std::path::Path,
    method: Option<&str>,
    duration: Option<f64>,
) -> Result<coop_scenario::Scenario, Failure> {
    load_scenario_with(path, method, duration, None)
}

/// [`load_scenario`] within `--max-steps` (default [`coop_scenario::limits::MAX_STEPS`]).
pub fn load_scenario_with(
    path: &std::path::Path,
    method: Option<&str>,
    duration: Option<f64>,
    max_steps: Option<u64>,
) -> Result<coop_scenario::Scenario, Failure> {
    let text = read_scenario_text(path)?;
    scenario_from_text(path, &text, method, duration, max_steps)
}

/// A scenario file's text, read once (a regular file, at most
/// [`coop_scenario::limits::MAX_SCENARIO_BYTES`]). `coop run` validates these bytes and hands the
/// same bytes to its children.
pub fn read_scenario_text(path: &std::path::Path) -> Result<String, Failure> {
    use std::io::Read;
    const MAX: u64 = coop_scenario::limits::MAX_SCENARIO_BYTES;
    let bad = |message: String| {
        Failure::BadInput(anyhow::Error::new(coop_scenario::ScenarioError {
            file: path.display().to_string(),
            line: None,
            column: None,
            field: String::new(),
            value: String::new(),
            message,
        }))
    };
    let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let meta = file
        .metadata()
        .map_err(|e| bad(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(bad("not a regular file".into()));
    }
    if meta.len() > MAX {
        return Err(bad(format!(
            "{} bytes: a scenario file may have at most {MAX}",
            meta.len()
        )));
    }
    let mut text = String::new();
    file.take(MAX + 1)
        .read_to_string(&mut text)
        .map_err(|e| bad(format!("cannot read: {e}")))?;
    Ok(text)
}

/// Parses `text` as the scenario file `path` (its name, and the folder its relative paths start
/// from) within `--max-steps`, then applies `--method` and checks `--duration`.
pub fn scenario_from_text(
    path: &std::path::Path,
    text: &str,
    method: Option<&str>,
    duration: Option<f64>,
    max_steps: Option<u64>,
) -> Result<coop_scenario::Scenario, Failure> {
    let mut limits = coop_scenario::Limits::default();
    if let Some(n) = max_steps {
        limits.max_steps = n;
    }
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scenario");
    // Relative paths in the file (delay traces) start at the file's folder.
    let base_dir = path.parent().unwrap_or(std::path::Path::new(""));
    let mut scenario =
        coop_scenario::parse_with(&path.display().to_string(), text, stem, base_dir, &limits)?;
    if let Some(m) = method {
        scenario = coop_scenario::validate::with_method(scenario, m)
            .map_err(|e| Failure::BadInput(anyhow::anyhow!("--method {m}: {e}")))?;
    }
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "--duration {d}: must be a positive number of seconds"
            )));
        }
        if let Some(p) = coop_scenario::limits::steps_problem(d, scenario.period_s, &limits) {
            return Err(Failure::BadInput(anyhow::anyhow!("--duration {d}: is {p}")));
        }
    }
    Ok(scenario)
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Runtime(e)
    }
}
