//! Where a scenario comes from (a file, TOML text, or a Python dict as JSON) and its loading
//! through coop's own loader, with the checks `coop sim` makes of its `--method` and
//! `--duration`.

use std::path::{Path, PathBuf};

use coop_scenario::{Limits, Scenario, ScenarioError};

use crate::errors::{self, Refusal};

/// A scenario's text and the names its errors carry.
pub enum ScenarioSource {
    File(PathBuf),
    Toml(String),
    /// A dict, serialised to JSON by the Python side.
    Dict(String),
}

impl ScenarioSource {
    pub fn new(kind: &str, source: &str) -> Result<Self, Refusal> {
        match kind {
            "file" => Ok(Self::File(PathBuf::from(source))),
            "toml" => Ok(Self::Toml(source.to_string())),
            "dict" => Ok(Self::Dict(source.to_string())),
            other => Err(Refusal::Argument(format!(
                "scenario source kind {other:?}: expected \"file\", \"toml\" or \"dict\""
            ))),
        }
    }

    /// Loads and checks the scenario; `method` and `duration` as `coop sim --method/--duration`.
    pub fn load(
        &self,
        method: Option<&str>,
        duration: Option<f64>,
        max_steps: Option<u64>,
    ) -> Result<Scenario, Refusal> {
        let mut limits = Limits::default();
        if let Some(n) = max_steps {
            limits.max_steps = n;
        }
        let mut scenario = match self {
            Self::File(path) => {
                let text = coop_scenario::validate::read_text(path)?;
                let stem = path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or("scenario");
                let base = path.parent().unwrap_or(Path::new(""));
                coop_scenario::parse_with(&path.display().to_string(), &text, stem, base, &limits)?
            }
            Self::Toml(text) => {
                coop_scenario::parse_with("<toml>", text, "scenario", Path::new(""), &limits)?
            }
            Self::Dict(json) => {
                let text = dict_to_toml(json)?;
                coop_scenario::parse_with("<dict>", &text, "scenario", Path::new(""), &limits)
                    // Lines of the generated TOML mean nothing to the caller; the field path does.
                    .map_err(|e| ScenarioError {
                        line: None,
                        column: None,
                        ..e
                    })?
            }
        };
        if let Some(m) = method {
            scenario = coop_scenario::validate::with_method(scenario, m)
                .map_err(|e| Refusal::Argument(format!("method={m:?}: {e}")))?;
        }
        if let Some(d) = duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(Refusal::Argument(format!(
                    "duration={d}: must be a positive number of seconds"
                )));
            }
            if let Some(p) = coop_scenario::limits::steps_problem(d, scenario.period_s, &limits) {
                return Err(Refusal::Argument(format!("duration={d}: is {p}")));
            }
        }
        Ok(scenario)
    }
}

/// The dict (as JSON) as TOML text for the loader. TOML has no null: a `None` is refused naming
/// its field.
fn dict_to_toml(json: &str) -> Result<String, Refusal> {
    let value: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| errors::dict_refusal("", &format!("not a JSON-like dict: {e}")))?;
    if !value.is_object() {
        return Err(errors::dict_refusal("", "a scenario is a dict"));
    }
    if let Some(path) = first_null(&value, String::new()) {
        return Err(errors::dict_refusal(
            &path,
            "None has no TOML form: leave the key out for the default",
        ));
    }
    let table: toml::Value = toml::Value::try_from(&value)
        .map_err(|e| errors::dict_refusal("", &format!("no TOML form: {e}")))?;
    toml::to_string(&table).map_err(|e| errors::dict_refusal("", &format!("no TOML form: {e}")))
}

/// The field path (`agents[1].r_pbc`) of the first null in `v`.
fn first_null(v: &serde_json::Value, at: String) -> Option<String> {
    match v {
        serde_json::Value::Null => Some(at),
        serde_json::Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, x)| first_null(x, format!("{at}[{i}]"))),
        serde_json::Value::Object(map) => map.iter().find_map(|(k, x)| {
            let path = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            first_null(x, path)
        }),
        _ => None,
    }
}

/// What Python's `coop.load` reports of a checked scenario.
pub fn describe(sc: &Scenario, duration: Option<f64>) -> serde_json::Value {
    serde_json::json!({
        "name": sc.name,
        "description": sc.description,
        "method": sc.method.as_str(),
        "period_s": sc.period_s,
        "duration_s": duration.unwrap_or(sc.duration_s),
        "steps": sc.steps(duration),
        "agents": sc.agents.iter().map(|a| a.name.clone()).collect::<Vec<_>>(),
        "edges": sc.edges.iter().map(|e| [sc.agents[e.a].name.clone(), sc.agents[e.b].name.clone()]).collect::<Vec<_>>(),
    })
}
