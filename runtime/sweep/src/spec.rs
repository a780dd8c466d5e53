//! The sweep file, `SWEEP.toml`: the base scenario(s), the parameters to vary, how to draw their
//! values, what to report and what to plot. Unknown fields are errors; every error names the
//! sweep file, its line and the field.
//!
//! ```toml
//! name = "delay-bound"
//! base = ["../scenarios/paper-s1-ida-two-arms.toml", "../scenarios/paper-s2-rpbc-two-arms.toml"]
//! draws = "grid"            # or "random": `runs` seeded draws (`seed`) per base
//! report = ["t_below_1cm_s", "error_final_m"]   # default: every report
//!
//! [[parameter]]
//! path = "network.link.delay.delay_s"   # a field path as the loader names it
//! from = 0.0                            # grid: `count` values from..=to, or `values = [...]`
//! to = 0.05
//! count = 6
//!
//! [[parameter]]
//! path = "network.link.delay.kind"
//! values = ["constant"]
//!
//! [[plot]]
//! x = "network.link.delay.delay_s"
//! y = "t_below_1cm_s"
//! ```
//!
//! Random draws: `range = [lo, hi]` (uniform real), `integers = [lo, hi]` (uniform integer,
//! both ends included) or `values = [...]` (uniform choice).

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::{Spanned, Value};

use crate::path::FieldPath;
use crate::report::REPORTS;
use crate::SweepError;

/// How parameter values are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Draws {
    /// Every combination of every parameter's values (the last parameter varies fastest).
    Grid,
    /// `runs` independent draws of every parameter from the seeded generator.
    Random { runs: usize, seed: u64 },
}

/// Where one parameter's values come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// Grid: these values in order; random: a uniform choice among them.
    List(Vec<Value>),
    /// Grid only: `count` evenly spaced values from `from` to `to`, both included.
    Linspace { from: f64, to: f64, count: usize },
    /// Random only: uniform in `[lo, hi)`.
    Range { lo: f64, hi: f64 },
    /// Uniform integer in `lo..=hi` (grid: every integer in it).
    Integers { lo: i64, hi: i64 },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub path: FieldPath,
    pub values: Values,
}

/// One figure: report `y` against parameter `x`, one series per base scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSpec {
    pub x: String,
    pub y: String,
    /// Output file name (PNG) in the output folder; default `<y>-vs-<x>.png`.
    pub file: String,
    pub log_y: bool,
}

/// A checked sweep file.
#[derive(Clone, Debug)]
pub struct SweepSpec {
    /// Names the sweep in errors: the file's path, or e.g. `<dict>`.
    pub source: String,
    pub name: String,
    /// Base scenario files, resolved against the sweep file's folder.
    pub bases: Vec<PathBuf>,
    pub draws: Draws,
    pub parameters: Vec<Parameter>,
    /// Reports to keep (names from [`REPORTS`]); empty = all.
    pub report: Vec<String>,
    pub plots: Vec<PlotSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    name: Option<String>,
    base: Spanned<RawBase>,
    draws: Option<Spanned<String>>,
    runs: Option<Spanned<i64>>,
    #[serde(default)]
    seed: Option<Spanned<i64>>,
    #[serde(default)]
    report: Option<Spanned<Vec<String>>>,
    #[serde(default)]
    parameter: Vec<Spanned<RawParameter>>,
    #[serde(default)]
    plot: Vec<Spanned<RawPlot>>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawBase {
    One(String),
    Many(Vec<String>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParameter {
    path: Spanned<String>,
    values: Option<Vec<Value>>,
    from: Option<f64>,
    to: Option<f64>,
    count: Option<i64>,
    range: Option<[f64; 2]>,
    integers: Option<[i64; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlot {
    x: String,
    y: String,
    file: Option<String>,
    #[serde(default)]
    log_y: bool,
}

/// Largest grid a sweep may expand to (runs per base): a typo in a `count` must not queue a
/// billion runs.
pub const MAX_RUNS: usize = 1_000_000;

impl SweepSpec {
    /// Reads and checks `path`; base paths are taken from the sweep file's folder.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::Spec {
            file: source.clone(),
            line: None,
            field: String::new(),
            message: format!("cannot read: {e}"),
        })?;
        let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("sweep")
            .to_string();
        Self::parse(&source, &text, &dir, &stem)
    }

    /// Checks sweep text; `source` names it in errors, base paths start at `dir`.
    pub fn parse(
        source: &str,
        text: &str,
        dir: &Path,
        default_name: &str,
    ) -> Result<Self, SweepError> {
        let line_of = |offset: usize| text[..offset.min(text.len())].matches('\n').count() + 1;
        let err =
            |span: Option<std::ops::Range<usize>>, field: &str, message: String| SweepError::Spec {
                file: source.to_string(),
                line: span.map(|s| line_of(s.start)),
                field: field.to_string(),
                message,
            };
        let raw: RawSweep =
            toml::from_str(text).map_err(|e| err(e.span(), "", e.message().trim().to_string()))?;
        let bases: Vec<String> = match raw.base.get_ref() {
            RawBase::One(b) => vec![b.clone()],
            RawBase::Many(b) => b.clone(),
        };
        if bases.is_empty() {
            return Err(err(
                Some(raw.base.span()),
                "base",
                "names no scenario".into(),
            ));
        }
        let bases = bases.iter().map(|b| dir.join(b)).collect();
        let draws = match raw.draws.as_ref().map(|d| d.get_ref().as_str()) {
            None | Some("grid") => {
                if let Some(r) = &raw.runs {
                    return Err(err(
                        Some(r.span()),
                        "runs",
                        "a grid's runs are its combinations; `runs` is for `draws = \"random\"`"
                            .into(),
                    ));
                }
                Draws::Grid
            }
            Some("random") => {
                let Some(runs) = &raw.runs else {
                    return Err(err(
                        raw.draws.as_ref().map(|d| d.span()),
                        "runs",
                        "random draws need `runs = N`".into(),
                    ));
                };
                let n = *runs.get_ref();
                if !(1..=MAX_RUNS as i64).contains(&n) {
                    return Err(err(
                        Some(runs.span()),
                        "runs",
                        format!("{n}: must be 1 to {MAX_RUNS}"),
                    ));
                }
                let seed = match &raw.seed {
                    None => 0,
                    Some(s) if *s.get_ref() >= 0 => *s.get_ref() as u64,
                    Some(s) => {
                        return Err(err(
                            Some(s.span()),
                            "seed",
                            format!("{}: must be >= 0", s.get_ref()),
                        ))
                    }
                };
                Draws::Random {
                    runs: n as usize,
                    seed,
                }
            }
            Some(other) => {
                return Err(err(
                    raw.draws.as_ref().map(|d| d.span()),
                    "draws",
                    format!("{other:?}: must be \"grid\" or \"random\""),
                ))
            }
        };
        if draws == Draws::Grid {
            if let Some(s) = &raw.seed {
                return Err(err(
                    Some(s.span()),
                    "seed",
                    "a grid draws nothing; `seed` is for `draws = \"random\"` (the scenario's own seed is the parameter `seed`)".into(),
                ));
            }
        }
        let mut parameters = Vec::with_capacity(raw.parameter.len());
        for (k, p) in raw.parameter.iter().enumerate() {
            let field = |f: &str| format!("parameter[{k}].{f}");
            let span = Some(p.span());
            let p = p.get_ref();
            let path = FieldPath::parse(p.path.get_ref())
                .map_err(|e| err(Some(p.path.span()), &field("path"), e.to_string()))?;
            if parameters.iter().any(|q: &Parameter| q.path == path) {
                return Err(err(
                    Some(p.path.span()),
                    &field("path"),
                    format!("{path} is varied twice"),
                ));
            }
            let given = [
                p.values.is_some(),
                p.from.is_some() || p.to.is_some() || p.count.is_some(),
                p.range.is_some(),
                p.integers.is_some(),
            ];
            if given.iter().filter(|g| **g).count() != 1 {
                return Err(err(
                    span,
                    &field("values"),
                    format!(
                        "{path}: give exactly one of `values = [...]`, `from`/`to`/`count`, `range = [lo, hi]`, `integers = [lo, hi]`"
                    ),
                ));
            }
            let values = if let Some(v) = &p.values {
                if v.is_empty() {
                    return Err(err(span, &field("values"), format!("{path}: no values")));
                }
                Values::List(v.clone())
            } else if let Some([lo, hi]) = p.range {
                if draws == Draws::Grid {
                    return Err(err(span, &field("range"), format!("{path}: `range` is drawn at random; a grid takes `from`/`to`/`count` or `values`")));
                }
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(err(
                        span,
                        &field("range"),
                        format!("{path}: [{lo}, {hi}] must be finite with lo < hi"),
                    ));
                }
                Values::Range { lo, hi }
            } else if let Some([lo, hi]) = p.integers {
                if lo > hi {
                    return Err(err(
                        span,
                        &field("integers"),
                        format!("{path}: [{lo}, {hi}] needs lo <= hi"),
                    ));
                }
                Values::Integers { lo, hi }
            } else {
                if !matches!(draws, Draws::Grid) {
                    return Err(err(span, &field("from"), format!("{path}: `from`/`to`/`count` is a grid; random draws take `range`, `integers` or `values`")));
                }
                let (Some(from), Some(to), Some(count)) = (p.from, p.to, p.count) else {
                    return Err(err(
                        span,
                        &field("count"),
                        format!("{path}: a linear grid needs `from`, `to` and `count`"),
                    ));
                };
                if !(from.is_finite() && to.is_finite() && (2..=MAX_RUNS as i64).contains(&count)) {
                    return Err(err(
                        span,
                        &field("count"),
                        format!("{path}: from = {from}, to = {to}, count = {count}: needs finite ends and 2 to {MAX_RUNS} values"),
                    ));
                }
                Values::Linspace {
                    from,
                    to,
                    count: count as usize,
                }
            };
            parameters.push(Parameter { path, values });
        }
        if draws == Draws::Grid {
            let mut n: usize = 1;
            for p in &parameters {
                n = n.saturating_mul(grid_len(&p.values));
            }
            if n > MAX_RUNS {
                return Err(err(
                    None,
                    "parameter",
                    format!("the grid has {n} combinations per base, more than {MAX_RUNS}"),
                ));
            }
        }
        let report = match &raw.report {
            None => Vec::new(),
            Some(r) => {
                for name in r.get_ref() {
                    if !REPORTS.iter().any(|(known, _)| known == name) {
                        let known: Vec<&str> = REPORTS.iter().map(|(k, _)| *k).collect();
                        return Err(err(
                            Some(r.span()),
                            "report",
                            format!("unknown report {name:?}; known: {}", known.join(", ")),
                        ));
                    }
                }
                r.get_ref().clone()
            }
        };
        let mut plots = Vec::with_capacity(raw.plot.len());
        for (k, p) in raw.plot.iter().enumerate() {
            let span = Some(p.span());
            let p = p.get_ref();
            if !parameters.iter().any(|q| q.path.as_str() == p.x) {
                return Err(err(
                    span,
                    &format!("plot[{k}].x"),
                    format!("{:?} is not a varied parameter", p.x),
                ));
            }
            let reports_ok = REPORTS.iter().any(|(name, _)| *name == p.y)
                && (report.is_empty() || report.contains(&p.y));
            if !reports_ok {
                return Err(err(
                    span,
                    &format!("plot[{k}].y"),
                    format!("{:?} is not a reported value of this sweep", p.y),
                ));
            }
            plots.push(PlotSpec {
                x: p.x.clone(),
                y: p.y.clone(),
                file: p
                    .file
                    .clone()
                    .unwrap_or_else(|| default_plot_file(&p.y, &p.x)),
                log_y: p.log_y,
            });
        }
        Ok(Self {
            source: source.to_string(),
            name: raw.name.unwrap_or_else(|| default_name.to_string()),
            bases,
            draws,
            parameters,
            report,
            plots,
        })
    }
}

/// `t_below_1cm_s-vs-network.link.delay.delay_s.png` with path punctuation made file-safe.
pub fn default_plot_file(y: &str, x: &str) -> String {
    let safe = |s: &str| {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
    };
    format!("{}-vs-{}.png", safe(y), safe(x))
}

/// Number of grid values of a parameter.
pub(crate) fn grid_len(v: &Values) -> usize {
    match v {
        Values::List(l) => l.len(),
        Values::Linspace { count, .. } => *count,
        Values::Range { .. } => 1,
        Values::Integers { lo, hi } => (hi.saturating_sub(*lo) as u64)
            .saturating_add(1)
            .min(usize::MAX as u64) as usize,
    }
}
