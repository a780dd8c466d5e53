//! The sweep's table: one row per run, one column per parameter and report, written as CSV.

use std::io::Write;
use std::path::Path;

use toml::Value;

use crate::plan::{show_value, PreparedRun};
use crate::report::{RunOutcome, REPORTS};
use crate::spec::SweepSpec;
use crate::SweepError;

/// One column's values.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// Numbers; NaN where a run has none (a failed run, a "never").
    Float(Vec<f64>),
    Int(Vec<i64>),
    Text(Vec<String>),
}

impl Column {
    pub fn len(&self) -> usize {
        match self {
            Column::Float(v) => v.len(),
            Column::Int(v) => v.len(),
            Column::Text(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values as numbers, when the column is numeric.
    pub fn as_f64(&self) -> Option<Vec<f64>> {
        match self {
            Column::Float(v) => Some(v.clone()),
            Column::Int(v) => Some(v.iter().map(|&x| x as f64).collect()),
            Column::Text(_) => None,
        }
    }

    fn cell(&self, row: usize) -> String {
        match self {
            // Rust's shortest round-trip form: reading the CSV back gives the same bits.
            Column::Float(v) if v[row].is_nan() => String::new(),
            Column::Float(v) => format!("{:?}", v[row]),
            Column::Int(v) => v[row].to_string(),
            Column::Text(v) => csv_quote(&v[row]),
        }
    }
}

/// Named columns of equal length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, Column)>,
}

impl Table {
    /// The table of a finished sweep: `run`, `base` (the base scenario's name), one column per
    /// parameter (named by its path), `status`, `error`, then the reports.
    pub fn build(spec: &SweepSpec, runs: &[PreparedRun], outcomes: &[RunOutcome]) -> Self {
        let mut t = Table::default();
        t.push(
            "run",
            Column::Int(runs.iter().map(|r| r.plan.index as i64).collect()),
        );
        t.push(
            "base",
            Column::Text(runs.iter().map(|r| r.base_name.clone()).collect()),
        );
        for (k, p) in spec.parameters.iter().enumerate() {
            let values: Vec<&Value> = runs.iter().map(|r| &r.plan.values[k]).collect();
            t.push(p.path.as_str(), parameter_column(&values));
        }
        t.push(
            "status",
            Column::Text(
                outcomes
                    .iter()
                    .map(|o| o.status.as_str().to_string())
                    .collect(),
            ),
        );
        t.push(
            "error",
            Column::Text(
                outcomes
                    .iter()
                    .map(|o| o.error.clone().unwrap_or_default())
                    .collect(),
            ),
        );
        for (name, _) in REPORTS {
            if !spec.report.is_empty() && !spec.report.iter().any(|r| r == name) {
                continue;
            }
            // Columns in first-seen order (per-agent columns differ between bases).
            let mut cols: Vec<(String, Vec<f64>)> = Vec::new();
            for (row, o) in outcomes.iter().enumerate() {
                for (suffix, v) in o.values(name) {
                    let col = format!("{name}{suffix}");
                    let i = match cols.iter().position(|(c, _)| *c == col) {
                        Some(i) => i,
                        None => {
                            cols.push((col, vec![f64::NAN; outcomes.len()]));
                            cols.len() - 1
                        }
                    };
                    cols[i].1[row] = v;
                }
            }
            for (col, v) in cols {
                t.push(&col, Column::Float(v));
            }
        }
        t
    }

    pub fn push(&mut self, name: &str, column: Column) {
        self.columns.push((name.to_string(), column));
    }

    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |(_, c)| c.len())
    }

    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }

    /// The table as CSV (header line, then one line per run; NaN as an empty cell).
    pub fn write_csv(&self, out: &mut impl Write) -> std::io::Result<()> {
        let header: Vec<String> = self.columns.iter().map(|(n, _)| csv_quote(n)).collect();
        writeln!(out, "{}", header.join(","))?;
        for row in 0..self.rows() {
            let cells: Vec<String> = self.columns.iter().map(|(_, c)| c.cell(row)).collect();
            writeln!(out, "{}", cells.join(","))?;
        }
        Ok(())
    }

    pub fn save_csv(&self, path: &Path) -> Result<(), SweepError> {
        let io = |source| SweepError::Write {
            path: path.to_path_buf(),
            source,
        };
        let mut file = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        self.write_csv(&mut file).map_err(io)?;
        file.flush().map_err(io)
    }
}

/// Integers stay integers (seeds), numbers become floats, anything else is written as in TOML.
fn parameter_column(values: &[&Value]) -> Column {
    if values.iter().all(|v| matches!(v, Value::Integer(_))) {
        Column::Int(values.iter().filter_map(|v| v.as_integer()).collect())
    } else if values
        .iter()
        .all(|v| matches!(v, Value::Integer(_) | Value::Float(_)))
    {
        Column::Float(
            values
                .iter()
                .map(|v| {
                    v.as_float()
                        .or(v.as_integer().map(|i| i as f64))
                        .unwrap_or(f64::NAN)
                })
                .collect(),
        )
    } else {
        Column::Text(
            values
                .iter()
                .map(|v| match v {
                    Value::String(s) => s.clone(),
                    other => show_value(other),
                })
                .collect(),
        )
    }
}

fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
