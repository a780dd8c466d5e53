//! From a [`SweepSpec`] to the list of runs: each run's base and parameter values, drawn in a
//! fixed order from the sweep's seed (so a run's values do not depend on the number of threads),
//! and each run's scenario, checked by the normal loader before anything runs.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use toml::Value;

use crate::document::ScenarioDocument;
use crate::spec::{grid_len, Draws, SweepSpec, Values};
use crate::SweepError;
use coop_scenario::Scenario;

/// One run of a sweep. Runs are numbered from 0; the base varies fastest, so a random draw's
/// runs on every base sit next to each other.
#[derive(Clone, Debug)]
pub struct RunPlan {
    pub index: usize,
    /// Index into the sweep's bases.
    pub base: usize,
    /// One value per parameter, in the sweep's order.
    pub values: Vec<Value>,
}

/// A run ready to go: its plan, its base's scenario name and its checked scenario.
#[derive(Clone, Debug)]
pub struct PreparedRun {
    pub plan: RunPlan,
    pub base_name: String,
    pub scenario: Scenario,
}

/// The values of every run (without loading anything).
pub fn plan(spec: &SweepSpec) -> Vec<RunPlan> {
    let combos: Vec<Vec<Value>> = match spec.draws {
        Draws::Grid => grid(spec),
        Draws::Random { runs, seed } => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..runs)
                .map(|_| {
                    spec.parameters
                        .iter()
                        .map(|p| draw(&p.values, &mut rng))
                        .collect()
                })
                .collect()
        }
    };
    let bases = spec.bases.len();
    let mut out = Vec::with_capacity(combos.len() * bases);
    for values in combos {
        for base in 0..bases {
            out.push(RunPlan {
                index: out.len(),
                base,
                values: values.clone(),
            });
        }
    }
    out
}

/// Every combination, the last parameter varying fastest.
fn grid(spec: &SweepSpec) -> Vec<Vec<Value>> {
    let axes: Vec<Vec<Value>> = spec
        .parameters
        .iter()
        .map(|p| grid_values(&p.values))
        .collect();
    let mut combos: Vec<Vec<Value>> = vec![Vec::new()];
    for axis in &axes {
        let mut next = Vec::with_capacity(combos.len() * axis.len());
        for c in &combos {
            for v in axis {
                let mut c = c.clone();
                c.push(v.clone());
                next.push(c);
            }
        }
        combos = next;
    }
    combos
}

fn grid_values(v: &Values) -> Vec<Value> {
    match v {
        Values::List(l) => l.clone(),
        Values::Linspace { from, to, count } => (0..*count)
            .map(|k| {
                // The ends exactly as written.
                let x = if k + 1 == *count {
                    *to
                } else {
                    from + (to - from) * (k as f64 / (*count - 1) as f64)
                };
                Value::Float(x)
            })
            .collect(),
        Values::Integers { lo, hi } => (*lo..=*hi).map(Value::Integer).collect(),
        Values::Range { lo, .. } => {
            debug_assert_eq!(grid_len(v), 1);
            vec![Value::Float(*lo)]
        }
    }
}

fn draw(v: &Values, rng: &mut ChaCha8Rng) -> Value {
    match v {
        Values::List(l) => l[rng.random_range(0..l.len())].clone(),
        Values::Range { lo, hi } => Value::Float(rng.random_range(*lo..*hi)),
        Values::Integers { lo, hi } => Value::Integer(rng.random_range(*lo..=*hi)),
        Values::Linspace { from, .. } => Value::Float(*from),
    }
}

/// `path = value, ...` of a run, for messages.
pub fn describe(spec: &SweepSpec, values: &[Value]) -> String {
    spec.parameters
        .iter()
        .zip(values)
        .map(|(p, v)| format!("{} = {}", p.path, show_value(v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A TOML value as written in a file (`0.01`, `"constant"`, `[1.0, 2.0]`).
pub fn show_value(v: &Value) -> String {
    match v {
        Value::String(s) => format!("{s:?}"),
        other => other.to_string(),
    }
}

/// Opens every base and checks every run's scenario with the loader. The first bad value stops
/// the sweep before it starts, naming the sweep file, the run, its values and the parameter.
pub fn prepare(spec: &SweepSpec) -> Result<Vec<PreparedRun>, SweepError> {
    let mut docs = Vec::with_capacity(spec.bases.len());
    for path in &spec.bases {
        let (doc, scenario) = ScenarioDocument::open(path).map_err(|error| SweepError::Base {
            sweep: spec.source.clone(),
            error,
        })?;
        docs.push((doc, scenario.name));
    }
    let plans = plan(spec);
    let mut out = Vec::with_capacity(plans.len());
    for plan in plans {
        let (base, base_name) = &docs[plan.base];
        let mut doc = base.clone();
        let run_error = |parameter: Option<String>, message: String| SweepError::Run {
            sweep: spec.source.clone(),
            run: plan.index,
            base: base.source.clone(),
            values: describe(spec, &plan.values),
            parameter,
            message,
        };
        for (p, v) in spec.parameters.iter().zip(&plan.values) {
            p.path
                .set(&mut doc.value, v)
                .map_err(|e| run_error(Some(p.path.to_string()), e.reason))?;
        }
        let scenario = doc.load().map_err(|e| {
            let parameter = spec
                .parameters
                .iter()
                .find(|p| !e.field.is_empty() && p.path.touches(&e.field))
                .map(|p| p.path.to_string());
            let mut shown = e.clone();
            shown.file.clear();
            run_error(
                parameter,
                shown.to_string().trim_start_matches(": ").to_string(),
            )
        })?;
        out.push(PreparedRun {
            plan,
            base_name: base_name.clone(),
            scenario,
        });
    }
    Ok(out)
}
