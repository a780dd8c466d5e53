//! From raw TOML to a checked [`Scenario`]: every value is finite, every gain positive (definite),
//! every vector of the right length, every name known, the graph connected and its formation
//! feasible (see [`crate::feasibility`]). Linear in the number of agents and edges.
//!
//! This file checks the file as a whole, in the order a reader meets it: the method and timing,
//! then the agents ([`agent`]: each model's settings, gains and leader; [`backend`]: the robot),
//! the edges and graph ([`graph`]), and the network ([`network`]: links and receivers).

mod agent;
mod backend;
mod graph;
mod network;

use crate::error::{ScenarioError, Source};
use crate::limits::{self, show_number, Limits};
use crate::runnable::{self, RunProblem};
use crate::schema::*;
use coop_agents::laws::SingularityGuard;
use std::io::Read;
use std::path::Path;

// The checked types and the method rule, also by the paths other crates name them with.
pub use crate::method::with_method;
pub use crate::spec::{
    link_seed, AgentSpec, BackendSpec, EdgeSpec, IdaSpec, LeaderSpec, Method, ModelSpec,
    NetworkSpec, PotentialSpec, RpbcSpec, Scenario,
};

/// Reads and checks a scenario file within the default [`Limits`].
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    load_with(path, &Limits::default())
}

/// Reads and checks a scenario file within `limits`. A relative delay-trace path inside it is
/// taken from the file's folder.
pub fn load_with(path: &Path, limits: &Limits) -> Result<Scenario, ScenarioError> {
    let file = path.display().to_string();
    let text = read_text(path)?;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scenario")
        .to_string();
    let base_dir = path.parent().unwrap_or(Path::new(""));
    parse_with(&file, &text, &stem, base_dir, limits)
}

/// The text of the scenario file at `path`: not a directory or device, at most
/// [`limits::MAX_SCENARIO_BYTES`] (a pipe, e.g. `<(coop generate ...)`, is read up to that).
/// A scenario file's text as the loader reads it (at most
/// [`MAX_SCENARIO_BYTES`](limits::MAX_SCENARIO_BYTES), UTF-8, no directory, device or socket);
/// a refusal names the file.
pub fn read_text(path: &Path) -> Result<String, ScenarioError> {
    read_scenario(path).map_err(|message| ScenarioError {
        file: path.display().to_string(),
        line: None,
        column: None,
        field: String::new(),
        value: String::new(),
        message,
    })
}

fn read_scenario(path: &Path) -> Result<String, String> {
    use std::os::unix::fs::FileTypeExt;
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
    let t = meta.file_type();
    if t.is_dir() {
        return Err("cannot read: is a directory".into());
    }
    if t.is_char_device() || t.is_block_device() || t.is_socket() {
        return Err("cannot read: is a device or socket, not a scenario file".into());
    }
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut bytes = Vec::new();
    file.take(limits::MAX_SCENARIO_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read: {e}"))?;
    if bytes.len() as u64 > limits::MAX_SCENARIO_BYTES {
        return Err(format!(
            "is larger than {} MiB (MAX_SCENARIO_BYTES)",
            limits::MAX_SCENARIO_BYTES >> 20
        ));
    }
    String::from_utf8(bytes).map_err(|_| "cannot read: not UTF-8 text".into())
}

/// Parses and checks scenario text within the default [`Limits`]; `file` names it in errors,
/// `default_name` is used when the file has no `name`. Relative trace paths are taken from the
/// working directory.
pub fn parse(file: &str, text: &str, default_name: &str) -> Result<Scenario, ScenarioError> {
    parse_with(file, text, default_name, Path::new(""), &Limits::default())
}

/// [`parse`] with relative trace paths taken from `base_dir`, within `limits`.
pub fn parse_with(
    file: &str,
    text: &str,
    default_name: &str,
    base_dir: &Path,
    limits: &Limits,
) -> Result<Scenario, ScenarioError> {
    let src = Source { file, text };
    let raw = raw(&src)?;
    Check {
        src,
        base_dir,
        limits: *limits,
    }
    .scenario(raw, default_name)
}

/// The raw schema of `src`; a value of the wrong type is named by its field path
/// (`agents[1].r_pbc.gamma`), as every later check names its field.
fn raw(src: &Source) -> Result<RawScenario, ScenarioError> {
    let toml_error = |e: &toml::de::Error, field: String| {
        src.error(e.span(), field, "", e.message().trim().to_string())
    };
    let de = toml::Deserializer::parse(src.text).map_err(|e| toml_error(&e, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| toml_error(e.inner(), field_path(e.path())))
}

/// `agents[1].r_pbc.gamma` for the path serde took to a value; toml's own wrappers of a
/// spanned value (keys starting `$__`) are not fields of the file.
fn field_path(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for segment in path.iter() {
        match segment {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } if !key.starts_with("$__") => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            _ => {}
        }
    }
    out
}

/// The checks of one file, with its text for the line and column of every error.
struct Check<'a> {
    src: Source<'a>,
    /// Where relative paths in the file (delay traces) start.
    base_dir: &'a Path,
    limits: Limits,
}

fn show(v: &[f64]) -> String {
    format!("{v:?}")
}

impl Check<'_> {
    fn scenario(&self, raw: RawScenario, default_name: &str) -> Result<Scenario, ScenarioError> {
        let method = Method::parse(raw.method.get_ref()).map_or_else(
            || {
                self.err(
                    raw.method.span(),
                    "method",
                    raw.method.get_ref(),
                    "unknown method; use \"ida-pbc\" or \"r-pbc\"",
                )
            },
            Ok,
        )?;
        let duration_s = self.positive(&raw.duration_s, "duration_s")?;
        let period_s = match &raw.control.period_s {
            Some(p) => self.period(p, "control.period_s")?,
            None => 1e-3,
        };
        if period_s > duration_s {
            return self.err(
                raw.control
                    .period_s
                    .as_ref()
                    .map_or(raw.duration_s.span(), |p| p.span()),
                "control.period_s",
                show_number(period_s),
                format!(
                    "is longer than the run (duration_s = {})",
                    show_number(duration_s)
                ),
            );
        }
        if let Some(problem) = limits::steps_problem(duration_s, period_s, &self.limits) {
            return self.err(
                raw.duration_s.span(),
                "duration_s",
                show_number(duration_s),
                format!("is {problem}"),
            );
        }
        let substeps = match &raw.control.substeps {
            Some(s) if *s.get_ref() == 0 || *s.get_ref() > 1000 => {
                return self.err(
                    s.span(),
                    "control.substeps",
                    s.get_ref(),
                    "must be between 1 and 1000",
                )
            }
            Some(s) => *s.get_ref(),
            None => 2,
        };
        let mut guard = SingularityGuard::default();
        if let Some(t) = &raw.control.singular_threshold {
            guard.threshold = self.positive(t, "control.singular_threshold")?;
        }
        if let Some(d) = &raw.control.singular_damping {
            guard.damping = self.positive(d, "control.singular_damping")?;
        }
        let impedance = self.impedance(&raw.network)?;
        let (mut agents, names) = self.agents(&raw, method, period_s)?;
        let (edges, pairs) = self.edges(&raw, &agents, &names, period_s)?;
        self.graph(&raw, &agents, &edges)?;
        let receiver = self.receiver(&raw.network)?;
        let links = self.links(&raw, &names, &pairs, &agents, &edges, period_s, &receiver)?;
        let agent_hosts: Vec<_> = raw.agents.iter().map(|a| a.host.as_ref()).collect();
        let (hosts, placement) =
            crate::hosts::check(&self.src, &raw.hosts, &agent_hosts, self.base_dir)?;
        for (a, h) in agents.iter_mut().zip(placement) {
            a.host = h;
        }
        if agents.len() == 1 && agents[0].leader.is_none() {
            return Err(self.src.error(
                None,
                "agents[0].leader",
                "",
                "a single agent has no cooperative input without a leader reference",
            ));
        }
        let run_refusal =
            runnable::run_problem(&agents, &edges).map(|p| self.run_refusal(&raw, &agents, &p));
        Ok(Scenario {
            name: raw.name.unwrap_or_else(|| default_name.to_string()),
            description: raw.description,
            method,
            duration_s,
            seed: raw.seed,
            period_s,
            substeps,
            guard,
            network: NetworkSpec {
                impedance,
                links,
                receiver,
            },
            agents,
            edges,
            hosts,
            base_dir: self.base_dir.to_path_buf(),
            run_refusal,
        })
    }

    /// `coop run`'s refusal of a rule of [`runnable`], at the agent or edge that breaks it.
    fn run_refusal(
        &self,
        raw: &RawScenario,
        agents: &[AgentSpec],
        problem: &RunProblem,
    ) -> ScenarioError {
        let message = problem.describe(agents);
        match problem {
            RunProblem::TooManyAgents { agents } => {
                self.src.error(None, "agents", agents.to_string(), message)
            }
            RunProblem::Name { agent, .. } => self.src.error(
                Some(raw.agents[*agent].name.span()),
                format!("agents[{agent}].name"),
                raw.agents[*agent].name.get_ref(),
                message,
            ),
            RunProblem::Ends { edge, .. } => {
                let e = &raw.edges[*edge];
                self.src.error(
                    Some(e.a.span()),
                    format!("edges[{edge}]"),
                    format!("{} - {}", e.a.get_ref(), e.b.get_ref()),
                    message,
                )
            }
            RunProblem::SharedRobot { agent, setting, .. } => {
                let b = raw.agents[*agent].backend.as_ref();
                let (span, value) = match (*setting, b) {
                    ("robot", Some(b)) => (
                        b.robot.as_ref().map(|r| r.span()),
                        b.robot.as_ref().map(|r| r.get_ref().clone()),
                    ),
                    (_, Some(b)) => (
                        b.station.as_ref().map(|s| s.span()),
                        b.station.as_ref().map(|s| s.get_ref().clone()),
                    ),
                    _ => (None, None),
                };
                self.src.error(
                    Some(span.unwrap_or(raw.agents[*agent].name.span())),
                    format!("agents[{agent}].backend.{setting}"),
                    value.unwrap_or_else(|| "usb".to_string()),
                    message,
                )
            }
        }
    }

    fn err<T>(
        &self,
        span: std::ops::Range<usize>,
        field: &str,
        value: impl ToString,
        message: impl Into<String>,
    ) -> Result<T, ScenarioError> {
        Err(self
            .src
            .error(Some(span), field, value.to_string(), message))
    }

    fn finite(&self, v: &SF64, field: &str) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return self.err(v.span(), field, x, "must be a finite number");
        }
        Ok(x)
    }

    fn positive(&self, v: &SF64, field: &str) -> Result<f64, ScenarioError> {
        let x = self.finite(v, field)?;
        if x <= 0.0 {
            return self.err(v.span(), field, show_number(x), "must be positive");
        }
        Ok(x)
    }

    /// A control period (s), within [`limits::MIN_PERIOD_S`] and [`limits::MAX_PERIOD_S`].
    fn period(&self, v: &SF64, field: &str) -> Result<f64, ScenarioError> {
        let p = self.positive(v, field)?;
        if p < limits::MIN_PERIOD_S {
            return self.err(
                v.span(),
                field,
                show_number(p),
                "must be at least 1e-6 s (MIN_PERIOD_S, 1 MHz)",
            );
        }
        if p > limits::MAX_PERIOD_S {
            return self.err(
                v.span(),
                field,
                show_number(p),
                "must be at most 1 s (MAX_PERIOD_S)",
            );
        }
        Ok(p)
    }

    fn vector(&self, v: &SVec, len: usize, field: &str) -> Result<Vec<f64>, ScenarioError> {
        let xs = v.get_ref();
        if xs.len() != len {
            return self.err(
                v.span(),
                field,
                show(xs),
                format!("needs {len} entries, has {}", xs.len()),
            );
        }
        if let Some(bad) = xs.iter().find(|x| !x.is_finite()) {
            return self.err(
                v.span(),
                field,
                show(xs),
                format!("entry {bad} is not a finite number"),
            );
        }
        Ok(xs.clone())
    }

    /// Diagonal of a positive definite matrix.
    fn positive_diagonal(
        &self,
        v: &SVec,
        len: usize,
        field: &str,
    ) -> Result<Vec<f64>, ScenarioError> {
        let xs = self.vector(v, len, field)?;
        if xs.iter().any(|&x| x <= 0.0) {
            return self.err(v.span(), field, show(&xs), "is the diagonal of a gain matrix that must be positive definite: every entry must be > 0");
        }
        Ok(xs)
    }

    fn pair(xs: &[f64]) -> [f64; 2] {
        [xs[0], xs[1]]
    }
}
