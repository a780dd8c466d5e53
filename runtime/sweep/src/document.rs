//! [`ScenarioDocument`]: a scenario as a TOML document that can be edited (a sweep's values, a
//! Python dict) and then checked by the normal loader, `coop_scenario::parse`, exactly as
//! `coop sim` checks a file. Numbers survive the round trip to the bit: TOML floats are written
//! in Rust's shortest round-trip form and parsed back exactly.
//!
//! An edited document has no file of its own, so the loader's line numbers would point into
//! generated text; errors from an edited document carry the field path instead (for the
//! loader's own type errors, e.g. an unknown field, the path is recovered from the line).

use std::path::{Path, PathBuf};

use coop_scenario::{Scenario, ScenarioError};
use toml::Value;

/// A scenario document and where it came from.
#[derive(Clone, Debug)]
pub struct ScenarioDocument {
    /// Names the document in errors: the file's path, or e.g. `<dict>`.
    pub source: String,
    /// The scenario's name when the document has no `name` (a file's stem).
    pub default_name: String,
    /// Folder of the file (relative paths inside it start there); empty for a dict.
    pub base_dir: PathBuf,
    /// The document (a table).
    pub value: Value,
}

impl ScenarioDocument {
    /// Reads `path` and checks it as `coop sim` would (errors name file, line and field);
    /// returns the document and its checked scenario.
    pub fn open(path: &Path) -> Result<(Self, Scenario), ScenarioError> {
        let scenario = coop_scenario::load(path)?;
        let source = path.display().to_string();
        // The loader read and parsed this text a moment ago; a failure now is the file changing.
        let text = std::fs::read_to_string(path).map_err(|e| whole(&source, e.to_string()))?;
        let table: toml::Table =
            toml::from_str(&text).map_err(|e| whole(&source, e.to_string()))?;
        let doc = Self {
            source,
            default_name: scenario.name.clone(),
            base_dir: scenario.base_dir.clone(),
            value: Value::Table(table),
        };
        Ok((doc, scenario))
    }

    /// A document built elsewhere (e.g. from a Python dict); `source` names it in errors.
    pub fn from_table(table: toml::Table, source: &str, default_name: &str) -> Self {
        Self {
            source: source.to_string(),
            default_name: default_name.to_string(),
            base_dir: PathBuf::new(),
            value: Value::Table(table),
        }
    }

    /// The document as TOML text.
    pub fn text(&self) -> String {
        match self.value.as_table() {
            Some(t) => toml::to_string(t).unwrap_or_default(),
            None => String::new(),
        }
    }

    /// Checks the document with the scenario loader. Errors name this document's source and the
    /// field path, not a line of generated text.
    pub fn load(&self) -> Result<Scenario, ScenarioError> {
        let Some(table) = self.value.as_table() else {
            return Err(whole(&self.source, "a scenario must be a table".into()));
        };
        let text = toml::to_string(table).map_err(|e| whole(&self.source, e.to_string()))?;
        let mut scenario =
            coop_scenario::parse(&self.source, &text, &self.default_name).map_err(|mut e| {
                if e.field.is_empty() {
                    if let Some(line) = e.line {
                        e.field = path_at_line(&text, line).unwrap_or_default();
                    }
                }
                e.file = self.source.clone();
                e.line = None;
                e.column = None;
                e
            })?;
        if scenario.base_dir.as_os_str().is_empty() {
            scenario.base_dir = self.base_dir.clone();
        }
        Ok(scenario)
    }
}

fn whole(source: &str, message: String) -> ScenarioError {
    ScenarioError {
        file: source.to_string(),
        line: None,
        column: None,
        field: String::new(),
        value: String::new(),
        message,
    }
}

/// The field path of line `line` (1-based) of TOML text written by `toml::to_string`: a
/// `key = value` line gives its table's path and the key, a `[table]` or `[[array]]` header the
/// table's path (`agents[1].r_pbc`). Arrays of tables are counted as the headers repeat.
pub fn path_at_line(text: &str, line: usize) -> Option<String> {
    // Header paths seen as arrays of tables, with their current entry.
    let mut arrays: Vec<(Vec<String>, usize)> = Vec::new();
    let mut table: Vec<String> = Vec::new();
    for (i, raw) in text.lines().enumerate().take(line) {
        let l = raw.trim();
        let here = i + 1 == line;
        if let Some(h) = l.strip_prefix("[[").and_then(|h| h.strip_suffix("]]")) {
            let keys = header_keys(h);
            match arrays.iter_mut().find(|(k, _)| *k == keys) {
                Some((_, n)) => *n += 1,
                None => arrays.push((keys.clone(), 0)),
            }
            // Entries of arrays nested under this one start again at its new entry.
            arrays.retain(|(k, _)| !(k.len() > keys.len() && k.starts_with(&keys)));
            table = keys;
        } else if let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
            table = header_keys(h);
        } else if here {
            let key = l.split('=').next()?.trim().trim_matches('"');
            if key.is_empty() || l.starts_with('#') {
                return Some(render(&table, &arrays));
            }
            let mut path = table.clone();
            path.push(key.to_string());
            return Some(render(&path, &arrays));
        }
        if here {
            return Some(render(&table, &arrays));
        }
    }
    None
}

fn header_keys(h: &str) -> Vec<String> {
    h.split('.')
        .map(|k| k.trim().trim_matches('"').to_string())
        .collect()
}

/// `["agents", "r_pbc"]` as `agents[1].r_pbc` when `agents` is an array of tables at entry 1.
fn render(keys: &[String], arrays: &[(Vec<String>, usize)]) -> String {
    let mut s = String::new();
    for depth in 0..keys.len() {
        if depth > 0 {
            s.push('.');
        }
        s.push_str(&keys[depth]);
        if let Some((_, n)) = arrays.iter().find(|(k, _)| k.as_slice() == &keys[..=depth]) {
            s.push_str(&format!("[{n}]"));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_map_to_field_paths() {
        let text = "method = \"r-pbc\"\n\n[[agents]]\nname = \"a\"\n\n[agents.r_pbc]\nlamda = 1.0\n\n[[agents]]\nname = \"b\"\n\n[[agents.links]]\nlength = 1.0\n\n[[agents.links]]\nlength = 2.0\n";
        assert_eq!(path_at_line(text, 1).as_deref(), Some("method"));
        assert_eq!(
            path_at_line(text, 7).as_deref(),
            Some("agents[0].r_pbc.lamda")
        );
        assert_eq!(path_at_line(text, 10).as_deref(), Some("agents[1].name"));
        assert_eq!(
            path_at_line(text, 16).as_deref(),
            Some("agents[1].links[1].length")
        );
        assert_eq!(
            path_at_line(text, 12).as_deref(),
            Some("agents[1].links[0]")
        );
    }
}
