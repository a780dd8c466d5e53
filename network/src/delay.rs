//! Delay models of a directed link: the delay `T(t_send)` a packet gets (s). Each is fully
//! determined by its parameters and seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
#[derive(Clone, Debug, PartialEq)]
pub struct DelayTrace {
    points: Vec<(f64, f64)>,
    cursor: usize,
    last_delay_s: f64,
}

/// Why a delay trace cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("delay trace {source_name}: {message}")]
    Io {
        source_name: String,
        message: String,
    },
    #[error("delay trace {source_name} line {line}: {message}")]
    Line {
        source_name: String,
        line: usize,
        message: String,
    },
    #[error("delay trace {source_name} has no samples")]
    Empty { source_name: String },
}

impl DelayTrace {
    /// Parse CSV text with rows `time_s,delay_s` (an optional non-numeric header row, blank
    /// lines and `#` comments allowed). Times must increase strictly; delays must be finite and
    /// `>= 0`. `source_name` (e.g. the file path) goes into error messages.
    pub fn parse(text: &str, source_name: &str) -> Result<Self, TraceError> {
        let mut points: Vec<(f64, f64)> = Vec::new();
        let err = |line: usize, message: String| TraceError::Line {
            source_name: source_name.to_owned(),
            line,
            message,
        };
        for (idx, raw) in text.lines().enumerate() {
            let line = idx + 1;
            let row = raw.trim();
            if row.is_empty() || row.starts_with('#') {
                continue;
            }
            let mut cols = row.split(',').map(str::trim);
            let (a, b) = match (cols.next(), cols.next(), cols.next()) {
                (Some(a), Some(b), None) => (a, b),
                _ => {
                    return Err(err(
                        line,
                        format!("expected 2 columns time,delay, got {row:?}"),
                    ))
                }
            };
            let (t, d) = match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(t), Ok(d)) => (t, d),
                _ if points.is_empty() && idx == first_data_line(text) => continue, // header
                _ => return Err(err(line, format!("not a number pair: {row:?}"))),
            };
            if !t.is_finite() {
                return Err(err(line, format!("time {t} is not finite")));
            }
            if !(d.is_finite() && d >= 0.0) {
                return Err(err(line, format!("delay {d} must be finite and >= 0")));
            }
            if let Some(&(t_prev, _)) = points.last() {
                if t <= t_prev {
                    return Err(err(
                        line,
                        format!("time {t} does not increase (previous {t_prev})"),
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
        Ok(Self {
            points,
            cursor: 0,
            last_delay_s,
        })
    }

    /// Read and parse a CSV file (at scenario load, never on the control path).
    pub fn from_file(path: &std::path::Path) -> Result<Self, TraceError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| TraceError::Io {
            source_name: name.clone(),
            message: e.to_string(),
        })?;
        Self::parse(&text, &name)
    }

    /// The samples.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// Interpolated delay at `t_s`; amortised O(1) for non-decreasing times.
    pub fn delay_at(&mut self, t_s: f64) -> f64 {
        let pts = &self.points;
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
    /// Bounded random walk.
    RandomWalk(RandomWalkDelay),
    /// Replay of a recorded trace.
    Trace(DelayTrace),
}

impl DelayModel {
    /// A constant delay (s).
    pub fn constant(delay_s: f64) -> Self {
        DelayModel::Constant { delay_s }
    }

    /// `T(t_send_s)`; called once per sent packet, with non-decreasing send times.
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
        let mut w = DelayModel::RandomWalk(RandomWalkDelay::new(0.3, 1.0, 0.5, 0.65, 42));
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
            "delay trace t.csv line 2: time 0 does not increase (previous 0)"
        );
        let e = DelayTrace::parse("0,0.5\n1,-2\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "delay trace t.csv line 2: delay -2 must be finite and >= 0"
        );
        let e = DelayTrace::parse("0,0.5\n1,x\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
        assert!(DelayTrace::parse("t,d\n", "t.csv").is_err());
        assert!(DelayTrace::parse("0,1,2\n", "t.csv").is_err());
    }
}
