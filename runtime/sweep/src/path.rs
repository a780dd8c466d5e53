//! A parameter's address in a scenario document: the field path the scenario loader prints in its
//! errors, e.g. `seed`, `network.link.delay.t_max_s`, `agents[0].r_pbc.lambda`, plus `[*]` for
//! every entry of an array (`agents[*].r_pbc.gamma`). Setting a value creates the tables on the
//! way (`network.link.loss.p` on a file without a `[network.link]`), never array entries.

use std::fmt;
use toml::Value;

/// One step of a [`FieldPath`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Segment {
    /// A table key.
    Key(String),
    /// One entry of an array, 0-based.
    Index(usize),
    /// Every entry of an array.
    All,
}

/// A parsed field path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldPath {
    text: String,
    segments: Vec<Segment>,
}

/// Why a path cannot be parsed or applied; the message names the path.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct PathError {
    pub path: String,
    pub reason: String,
}

impl FieldPath {
    /// Parses `a.b[2].c`, `a[*].b`.
    pub fn parse(text: &str) -> Result<Self, PathError> {
        let fail = |reason: &str| PathError {
            path: text.to_string(),
            reason: reason.to_string(),
        };
        let mut segments = Vec::new();
        for part in text.split('.') {
            let (key, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            let key_ok = !key.is_empty()
                && key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !key_ok {
                return Err(fail(
                    "expected keys of letters, digits, `_` or `-` separated by `.`, each \
                     optionally followed by `[index]` or `[*]`",
                ));
            }
            segments.push(Segment::Key(key.to_string()));
            while !rest.is_empty() {
                let close = rest
                    .find(']')
                    .filter(|_| rest.starts_with('['))
                    .ok_or_else(|| fail("an index must be written `[0]` or `[*]`"))?;
                let inner = &rest[1..close];
                segments.push(if inner == "*" {
                    Segment::All
                } else {
                    Segment::Index(
                        inner
                            .parse()
                            .map_err(|_| fail("an index must be a non-negative integer or `*`"))?,
                    )
                });
                rest = &rest[close + 1..];
            }
        }
        Ok(Self {
            text: text.to_string(),
            segments,
        })
    }

    pub fn as_str(&self) -> &str {
        &self.text
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// True when the loader's error `field` (e.g. `agents[1].r_pbc.lambda`, or `network.link`
    /// for any error inside the link table) lies on this path: one is a prefix of the other,
    /// with `[*]` matching any index.
    pub fn touches(&self, field: &str) -> bool {
        let Ok(other) = FieldPath::parse(field) else {
            return false;
        };
        self.segments
            .iter()
            .zip(&other.segments)
            .all(|(a, b)| match (a, b) {
                (Segment::All, Segment::Index(_)) | (Segment::Index(_), Segment::All) => true,
                _ => a == b,
            })
    }

    /// Sets the field in `doc` to `value` (a copy per `[*]` entry). A float field given an
    /// integer keeps being a float (`duration_s = 5` where the file says `10.0`).
    pub fn set(&self, doc: &mut Value, value: &Value) -> Result<(), PathError> {
        set_at(doc, &self.segments, value, &self.text, 0)
    }

    /// The value at this path in `doc`, if there is one (`[*]` gives the first entry's).
    pub fn get<'a>(&self, doc: &'a Value) -> Option<&'a Value> {
        let mut at = doc;
        for s in &self.segments {
            at = match s {
                Segment::Key(k) => at.as_table()?.get(k)?,
                Segment::Index(i) => at.as_array()?.get(*i)?,
                Segment::All => at.as_array()?.first()?,
            };
        }
        Some(at)
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// The path text up to segment `depth` (for error messages).
fn prefix(segments: &[Segment], depth: usize) -> String {
    let mut s = String::new();
    for seg in &segments[..depth] {
        match seg {
            Segment::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Segment::Index(i) => s.push_str(&format!("[{i}]")),
            Segment::All => s.push_str("[*]"),
        }
    }
    s
}

fn set_at(
    at: &mut Value,
    segments: &[Segment],
    value: &Value,
    path: &str,
    depth: usize,
) -> Result<(), PathError> {
    let fail = |reason: String| PathError {
        path: path.to_string(),
        reason,
    };
    let here = || {
        let p = prefix(segments, depth);
        if p.is_empty() {
            "the scenario".to_string()
        } else {
            format!("`{p}`")
        }
    };
    let Some((first, rest)) = segments[depth..].split_first() else {
        *at = coerce(at, value);
        return Ok(());
    };
    match first {
        Segment::Key(key) => {
            let table = at
                .as_table_mut()
                .ok_or_else(|| fail(format!("{} is a value, not a table", here())))?;
            if !table.contains_key(key) {
                if rest.is_empty() {
                    table.insert(key.clone(), value.clone());
                    return Ok(());
                }
                if !matches!(rest[0], Segment::Key(_)) {
                    return Err(fail(format!(
                        "`{}` is not in the scenario; a sweep sets entries of arrays the file has, it does not add them",
                        prefix(segments, depth + 1)
                    )));
                }
                table.insert(key.clone(), Value::Table(toml::Table::new()));
            }
            let next = table.get_mut(key).expect("inserted above");
            set_at(next, segments, value, path, depth + 1)
        }
        Segment::Index(i) => {
            let array = at
                .as_array_mut()
                .ok_or_else(|| fail(format!("{} is not an array", here())))?;
            let len = array.len();
            let entry = array.get_mut(*i).ok_or_else(|| {
                fail(format!(
                    "{} has {len} entries, there is no index {i}",
                    here()
                ))
            })?;
            set_at(entry, segments, value, path, depth + 1)
        }
        Segment::All => {
            let array = at
                .as_array_mut()
                .ok_or_else(|| fail(format!("{} is not an array", here())))?;
            if array.is_empty() {
                return Err(fail(format!("{} is empty", here())));
            }
            for entry in array.iter_mut() {
                set_at(entry, segments, value, path, depth + 1)?;
            }
            Ok(())
        }
    }
}

/// `value` as it should replace `old`: an integer replacing a float becomes a float.
fn coerce(old: &Value, value: &Value) -> Value {
    match (old, value) {
        (Value::Float(_), Value::Integer(i)) => Value::Float(*i as f64),
        _ => value.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(text: &str) -> Value {
        Value::Table(toml::from_str(text).unwrap())
    }

    #[test]
    fn parses_keys_indices_and_wildcards() {
        let p = FieldPath::parse("agents[0].r_pbc.lambda").unwrap();
        assert_eq!(
            p.segments(),
            &[
                Segment::Key("agents".into()),
                Segment::Index(0),
                Segment::Key("r_pbc".into()),
                Segment::Key("lambda".into())
            ]
        );
        assert_eq!(
            FieldPath::parse("a[*]").unwrap().segments()[1],
            Segment::All
        );
        for bad in ["", "a..b", "a[x]", "a[0", "a b", "a.[0]"] {
            assert!(FieldPath::parse(bad).is_err(), "{bad:?} parsed");
        }
    }

    #[test]
    fn sets_creates_tables_and_keeps_floats_floats() {
        let mut d = doc("duration_s = 10.0\n[[agents]]\nname = \"a\"\n[[agents]]\nname = \"b\"\n");
        FieldPath::parse("network.link.loss.p")
            .unwrap()
            .set(&mut d, &Value::Float(0.1))
            .unwrap();
        FieldPath::parse("duration_s")
            .unwrap()
            .set(&mut d, &Value::Integer(5))
            .unwrap();
        FieldPath::parse("agents[*].r_pbc.lambda")
            .unwrap()
            .set(&mut d, &Value::Float(2.0))
            .unwrap();
        assert_eq!(d["network"]["link"]["loss"]["p"].as_float(), Some(0.1));
        assert_eq!(d["duration_s"], Value::Float(5.0));
        assert_eq!(d["agents"][1]["r_pbc"]["lambda"].as_float(), Some(2.0));
    }

    #[test]
    fn refuses_missing_entries_and_non_tables() {
        let mut d = doc("seed = 1\n[[agents]]\nname = \"a\"\n");
        let err = FieldPath::parse("agents[3].q0")
            .unwrap()
            .set(&mut d, &Value::Float(0.0))
            .unwrap_err();
        assert!(
            err.reason.contains("1 entries, there is no index 3"),
            "{err}"
        );
        let err = FieldPath::parse("seed.x")
            .unwrap()
            .set(&mut d, &Value::Float(0.0))
            .unwrap_err();
        assert!(
            err.reason.contains("`seed` is a value, not a table"),
            "{err}"
        );
        let err = FieldPath::parse("edges[0].gain")
            .unwrap()
            .set(&mut d, &Value::Float(0.0))
            .unwrap_err();
        assert!(err.reason.contains("does not add them"), "{err}");
    }

    #[test]
    fn touches_loader_fields() {
        let p = FieldPath::parse("agents[*].r_pbc.lambda").unwrap();
        assert!(p.touches("agents[1].r_pbc.lambda"));
        assert!(!p.touches("agents[1].r_pbc.gamma"));
        assert!(FieldPath::parse("network.link.delay.t_max_s")
            .unwrap()
            .touches("network.link"));
    }
}
