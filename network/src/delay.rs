//! Delay models of a directed link: the delay `T(t_send)` a packet gets (s). Each is fully
//! determined by its parameters and seed.

use std::io::Read;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::MAX_DELAY_S;

/// Largest delay trace read (bytes): 16 MiB, a million samples of `12.345678,0.123456`, e.g.
/// an hour of a 250 Hz ping log. The samples are shared by every link that replays the trace.
pub const MAX_TRACE_BYTES: u64 = 16 << 20;

/// Bounded random walk (paper Sections 6-7: `0.3 <= T <= 1.0 s`, `|dT/dt| <= 0.5`): at each sent
/// packet, `T += U(-1, 1) max_rate dt` with `dt` the time since the previous packet, reflected
/// into `[t_min_s, t_max_s]`. So `|T(t2) - T(t1)| <= max_rate |t2 - t1|` and `T' <= 1` holds when
/// `max_rate <= 1` (then packets are never reordered by the delay alone).
#[derive(Clone, Debug, PartialEq)]
pub struct RandomWalkDelay {
    pub t_min_s: f64,
    pub t_max_s: f64,
    pub max_rate: f64,
    delay_s: f64,
    last_t_s: Option<f64>,
    rng: ChaCha8Rng,
}

impl RandomWalkDelay {
    /// A walk starting at `initial_s` (clamped into the bounds), drawn from `seed`.
    pub fn new(t_min_s: f64, t_max_s: f64, max_rate: f64, initial_s: f64, seed: u64) -> Self {
        Self {
            t_min_s,
            t_max_s,
            max_rate,
            delay_s: initial_s.clamp(t_min_s, t_max_s),
            last_t_s: None,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    fn advance(&mut self, t_s: f64) -> f64 {
        if let Some(last) = self.last_t_s {
            let dt = (t_s - last).max(0.0);
            let step = (2.0 * self.rng.random::<f64>() - 1.0) * self.max_rate * dt;
            let mut d = self.delay_s + step;
            // Reflect at the bounds (a step is never longer than the interval in practice; clamp as
            // the last resort).
            if d > self.t_max_s {
                d = 2.0 * self.t_max_s - d;
            }
            if d < self.t_min_s {
                d = 2.0 * self.t_min_s - d;
            }
            self.delay_s = d.clamp(self.t_min_s, self.t_max_s);
        }
        self.last_t_s = Some(t_s);
        self.delay_s
    }
}

/// A recorded delay trace `(time_s, delay_s)`, linearly interpolated and held beyond its ends.
/// Cloning shares the samples.
#[derive(Clone, Debug, PartialEq)]
pub struct DelayTrace {
    points: Arc<[(f64, f64)]>,
    max_delay_s: f64,
    cursor: usize,
    last_delay_s: f64,
}

/// Why a delay trace cannot be read. No message quotes the file: a trace path may name any
/// file, so an error says where (line, column) and what was expected, never what was there.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("delay trace {source_name}: {message}")]
    Io {
        source_name: String,
        message: String,
    },
    #[error("delay trace {source_name} line {line}, column {column}: {message}")]
    Line {
        source_name: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("delay trace {source_name} has no samples")]
    Empty { source_name: String },
}

/// 1-based column (in characters) of `part`, a subslice of `line`.
fn column_of(line: &str, part: &str) -> usize {
    let offset = (part.as_ptr() as usize).saturating_sub(line.as_ptr() as usize);
    line.get(..offset).map_or(1, |s| s.chars().count() + 1)
}

impl DelayTrace {
    /// Parse CSV text with rows `time_s,delay_s` (an optional non-numeric header row, blank
    /// lines and `#` comments allowed). Times must increase strictly; delays must be finite,
    /// `>= 0` and at most [`MAX_DELAY_S`]. `source_name` (e.g. the file path) goes into error
    /// messages, which name the line and column but never quote the text.
    pub fn parse(text: &str, source_name: &str) -> Result<Self, TraceError> {
        let mut points: Vec<(f64, f64)> = Vec::new();
        let err = |line: usize, column: usize, message: &str| TraceError::Line {
            source_name: source_name.to_owned(),
            line,
            column,
            message: message.to_owned(),
        };
        let header = first_data_line(text);
        for (idx, raw) in text.lines().enumerate() {
            let line = idx + 1;
            let row = raw.trim();
            if row.is_empty() || row.starts_with('#') {
                continue;
            }
            let cols: Vec<&str> = row.split(',').map(str::trim).collect();
            let [a, b] = cols[..] else {
                return Err(err(
                    line,
                    1,
                    &format!(
                        "expected 2 comma-separated columns time_s,delay_s, found {}",
                        cols.len()
                    ),
                ));
            };
            let (t, d) = match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(t), Ok(d)) => (t, d),
                _ if points.is_empty() && idx == header => continue, // header
                (Err(_), _) => {
                    return Err(err(line, column_of(raw, a), "expected a number (time_s)"))
                }
                (_, Err(_)) => {
                    return Err(err(line, column_of(raw, b), "expected a number (delay_s)"))
                }
            };
            if !t.is_finite() {
                return Err(err(line, column_of(raw, a), "time_s must be finite"));
            }
            if !(d.is_finite() && (0.0..=MAX_DELAY_S).contains(&d)) {
                return Err(err(
                    line,
                    column_of(raw, b),
                    "delay_s must be a finite number of seconds in [0, 60] (MAX_DELAY_S)",
                ));
            }
            if let Some(&(t_prev, _)) = points.last() {
                if t <= t_prev {
                    return Err(err(
                        line,
                        column_of(raw, a),
                        "time_s must be larger than the previous row's",
                    ));
                }
            }
            points.push((t, d));
        }
        if points.is_empty() {
            return Err(TraceError::Empty {
                source_name: source_name.to_owned(),
            });
        }
        let last_delay_s = points[0].1;
        let max_delay_s = points.iter().map(|p| p.1).fold(0.0, f64::max);
        Ok(Self {
            points: points.into(),
            max_delay_s,
            cursor: 0,
            last_delay_s,
        })
    }

    /// Read and parse a CSV file (at scenario load, never on the control path): only a regular
    /// file, not through a symbolic link as its last component, of at most [`MAX_TRACE_BYTES`].
    /// A device, FIFO, socket or directory is refused before it is opened (opening a device can
    /// act on it), and again on the opened file (in case the path changed in between); the
    /// open does not block (a FIFO put there meanwhile) and the read stops at the bound (a file
    /// that grows).
    pub fn from_file(path: &std::path::Path) -> Result<Self, TraceError> {
        use std::os::unix::fs::OpenOptionsExt;
        let name = path.display().to_string();
        let io = |message: String| TraceError::Io {
            source_name: name.clone(),
            message,
        };
        let kind = |t: std::fs::FileType| -> Option<&'static str> {
            use std::os::unix::fs::FileTypeExt;
            if t.is_file() {
                None
            } else if t.is_symlink() {
                Some("a symbolic link (name the file itself)")
            } else if t.is_dir() {
                Some("a directory")
            } else if t.is_fifo() {
                Some("a FIFO")
            } else if t.is_socket() {
                Some("a socket")
            } else if t.is_char_device() || t.is_block_device() {
                Some("a device")
            } else {
                Some("not a regular file")
            }
        };
        let before = std::fs::symlink_metadata(path).map_err(|e| io(e.to_string()))?;
        if let Some(what) = kind(before.file_type()) {
            return Err(io(format!(
                "is {what}: a delay trace must be a regular file"
            )));
        }
        let file = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_NOCTTY)
            .open(path)
            .map_err(|e| io(e.to_string()))?;
        let meta = file.metadata().map_err(|e| io(e.to_string()))?;
        if let Some(what) = kind(meta.file_type()) {
            return Err(io(format!(
                "is {what}: a delay trace must be a regular file"
            )));
        }
        let too_big = || {
            io(format!(
                "is larger than {} MiB (MAX_TRACE_BYTES)",
                MAX_TRACE_BYTES >> 20
            ))
        };
        if meta.len() > MAX_TRACE_BYTES {
            return Err(too_big());
        }
        let mut bytes = Vec::with_capacity(meta.len() as usize);
        file.take(MAX_TRACE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| io(e.to_string()))?;
        if bytes.len() as u64 > MAX_TRACE_BYTES {
            return Err(too_big());
        }
        let text = std::str::from_utf8(&bytes).map_err(|e| {
            let before = &bytes[..e.valid_up_to()];
            let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
            let start = before
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |p| p + 1);
            let column = String::from_utf8_lossy(&before[start..]).chars().count() + 1;
            TraceError::Line {
                source_name: name.clone(),
                line,
                column,
                message: "expected UTF-8 text (a CSV of time_s,delay_s)".to_owned(),
            }
        })?;
        Self::parse(text, &name)
    }

    /// The largest delay of the trace (s).
    pub fn max_delay_s(&self) -> f64 {
        self.max_delay_s
    }

    /// The samples.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// Interpolated delay at `t_s`; amortised O(1) for non-decreasing times.
    pub fn delay_at(&mut self, t_s: f64) -> f64 {
        let pts = &*self.points;
        if self.cursor >= pts.len() || pts[self.cursor].0 > t_s {
            self.cursor = 0;
        }
        while self.cursor + 1 < pts.len() && pts[self.cursor + 1].0 <= t_s {
            self.cursor += 1;
        }
        let (t0, d0) = pts[self.cursor];
        let d = if t_s <= t0 || self.cursor + 1 == pts.len() {
            d0
        } else {
            let (t1, d1) = pts[self.cursor + 1];
            d0 + (d1 - d0) * (t_s - t0) / (t1 - t0)
        };
        self.last_delay_s = d;
        d
    }
}

fn first_data_line(text: &str) -> usize {
    text.lines()
        .position(|l| {
            let l = l.trim();
            !l.is_empty() && !l.starts_with('#')
        })
        .unwrap_or(0)
}

/// The delay applied to a packet sent at `t_send` (s).
// One per link, built once: the size difference does not matter, a Box would only add a pointer chase.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum DelayModel {
    /// `T = delay_s` always.
    Constant { delay_s: f64 },
    /// Bounded random walk (boxed: its generator is most of a link's size, and most links have
    /// a constant delay).
    RandomWalk(Box<RandomWalkDelay>),
    /// Replay of a recorded trace.
    Trace(DelayTrace),
}

impl DelayModel {
    /// A constant delay (s).
    pub fn constant(delay_s: f64) -> Self {
        DelayModel::Constant { delay_s }
    }

    /// `T(t_send_s)`; called once per sent packet, with non-decreasing send times. Inlined: the
    /// constant delay of most links is one load.
    #[inline]
    pub fn delay_at(&mut self, t_send_s: f64) -> f64 {
        match self {
            DelayModel::Constant { delay_s } => *delay_s,
            DelayModel::RandomWalk(w) => w.advance(t_send_s),
            DelayModel::Trace(tr) => tr.delay_at(t_send_s),
        }
    }

    /// The last delay handed out (or the initial one).
    pub fn last_delay_s(&self) -> f64 {
        match self {
            DelayModel::Constant { delay_s } => *delay_s,
            DelayModel::RandomWalk(w) => w.delay_s,
            DelayModel::Trace(tr) => tr.last_delay_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_walk_stays_in_bounds_and_rate_limited() {
        let mut w = DelayModel::RandomWalk(Box::new(RandomWalkDelay::new(0.3, 1.0, 0.5, 0.65, 42)));
        let ts = 1e-3;
        let mut prev = w.delay_at(0.0);
        let (mut lo, mut hi) = (prev, prev);
        for k in 1..200_000 {
            let d = w.delay_at(k as f64 * ts);
            assert!((0.3..=1.0).contains(&d));
            assert!((d - prev).abs() <= 0.5 * ts * (1.0 + 1e-9), "rate at {k}");
            lo = lo.min(d);
            hi = hi.max(d);
            prev = d;
        }
        // It wanders (the walk is not stuck).
        assert!(hi - lo > 0.1, "{lo}..{hi}");
        // Same seed, same walk.
        let mut a = RandomWalkDelay::new(0.3, 1.0, 0.5, 0.65, 7);
        let mut b = RandomWalkDelay::new(0.3, 1.0, 0.5, 0.65, 7);
        for k in 0..1000 {
            assert_eq!(a.advance(k as f64 * ts), b.advance(k as f64 * ts));
        }
    }

    #[test]
    fn trace_interpolates_and_reports_bad_lines() {
        let mut tr =
            DelayTrace::parse("time_s,delay_s\n0,0.5\n1.0,0.7\n# c\n\n2,0.3\n", "t.csv").unwrap();
        assert_eq!(tr.delay_at(-1.0), 0.5);
        assert!((tr.delay_at(0.5) - 0.6).abs() < 1e-12);
        assert!((tr.delay_at(1.5) - 0.5).abs() < 1e-12);
        assert_eq!(tr.delay_at(9.0), 0.3);
        assert!((tr.delay_at(0.25) - 0.55).abs() < 1e-12); // going back in time works too
        let e = DelayTrace::parse("0,0.5\n0,0.6\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "delay trace t.csv line 2, column 1: time_s must be larger than the previous row's"
        );
        let e = DelayTrace::parse("0,0.5\n1, -2\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "delay trace t.csv line 2, column 4: delay_s must be a finite number of seconds in [0, 60] (MAX_DELAY_S)"
        );
        let e = DelayTrace::parse("0,0.5\n1,x\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "delay trace t.csv line 2, column 3: expected a number (delay_s)"
        );
        assert!(DelayTrace::parse("0,61\n", "t.csv").is_err());
        assert_eq!(
            DelayTrace::parse("0,0.5\n1,0.7\n", "t.csv")
                .unwrap()
                .max_delay_s(),
            0.7
        );
        assert!(DelayTrace::parse("t,d\n", "t.csv").is_err());
        assert!(DelayTrace::parse("0,1,2\n", "t.csv").is_err());
    }
}
