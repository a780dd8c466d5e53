//! Scenario-file configuration of the network (`serde`-deserialisable), with validation errors
//! that name the field and the bad value. Everything is built once at scenario load.
//!
//! TOML example of one directed link:
//!
//! ```toml
//! seed = 11
//! delay = { kind = "random-walk", t_min_s = 0.3, t_max_s = 1.0, max_rate = 0.5 }
//! loss = { kind = "bernoulli", p = 0.05 }
//! reorder = { probability = 0.01, max_extra_s = 0.05 }
//! duplicate = { probability = 0.01, max_extra_s = 0.02 }
//! ```
//!
//! and of a receiving edge side: `{ reconstruction = "energy-budget", delay_gain = true }`.

use std::path::{Path, PathBuf};

use crate::delay::{DelayModel, DelayTrace, RandomWalkDelay, TraceError};
use crate::delay_gain::DelayGain;
use crate::fixed_playout::FixedPlayout;
use crate::link::{Duplicate, Link, Reorder};
use crate::loss::LossModel;
use crate::reconstruction::ReconstructionKind;

/// Longest delay any setting may state (s): a constant delay, the random walk's bounds, the
/// extra delay of reordering or duplication, a trace sample, the fixed playout delay. Sixty
/// times the paper's largest (1 s, Sections 6-7); a packet due later than a minute is a lost one.
pub const MAX_DELAY_S: f64 = 60.0;

/// Most packets one directed link holds in flight (its buffer, allocated once when the link is
/// built, `capacity` or what its delays need at the sender's period): 2^20, 120 MiB at
/// [`Link::SLOT_BYTES`] = 120 bytes a slot. A 1 kHz link with a 60 s delay needs 60 020.
pub const MAX_LINK_PACKETS: usize = 1 << 20;

/// Most slots of one edge end's fixed-playout ring ([`FixedPlayout::slots`]: twice the samples
/// over `playout_delay_s`, a power of two): 2^20, 80 MiB at 80 bytes a slot.
pub const MAX_PLAYOUT_SLOTS: usize = 1 << 20;

/// A configuration value that fails validation.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("network config: {field} = {value}: {reason}")]
    Invalid {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    /// A setting whose buffer would exceed its bound.
    #[error("network config: {field}: {reason}")]
    TooLarge { field: &'static str, reason: String },
    #[error("network config: {0}")]
    Trace(#[from] TraceError),
}

impl ConfigError {
    /// The setting at fault, relative to the link or receiver table (`delay.delay_s`).
    pub fn field(&self) -> &'static str {
        match self {
            ConfigError::Invalid { field, .. } | ConfigError::TooLarge { field, .. } => field,
            ConfigError::Trace(_) => "delay.path",
        }
    }

    /// The bad value, when it is one number or word (empty otherwise).
    pub fn value(&self) -> String {
        match self {
            ConfigError::Invalid { value, .. } => value.clone(),
            _ => String::new(),
        }
    }

    /// What is wrong, without the field and value.
    pub fn reason(&self) -> String {
        match self {
            ConfigError::Invalid { reason, .. } => reason.to_string(),
            ConfigError::TooLarge { reason, .. } => reason.clone(),
            ConfigError::Trace(e) => e.to_string(),
        }
    }
}

fn invalid(
    field: &'static str,
    value: impl std::fmt::Display,
    reason: &'static str,
) -> ConfigError {
    ConfigError::Invalid {
        field,
        value: value.to_string(),
        reason,
    }
}

fn probability(field: &'static str, p: f64) -> Result<(), ConfigError> {
    if p.is_finite() && (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(invalid(field, p, "must be a probability in [0, 1]"))
    }
}

fn non_negative(field: &'static str, x: f64) -> Result<(), ConfigError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, x, "must be finite and >= 0"))
    }
}

/// A delay setting: finite, >= 0 and at most [`MAX_DELAY_S`].
fn delay(field: &'static str, x: f64) -> Result<(), ConfigError> {
    non_negative(field, x)?;
    if x > MAX_DELAY_S {
        return Err(invalid(field, x, "must be at most 60 s (MAX_DELAY_S)"));
    }
    Ok(())
}

/// Transport delay of a directed link.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum DelayConfig {
    /// One control period of the sender (the canonical "no delay", docs/scenarios.md).
    #[default]
    OnePeriod,
    /// A constant delay (s).
    Constant { delay_s: f64 },
    /// Bounded random walk (Sections 6-7); `initial_s` defaults to a seeded draw in the bounds.
    RandomWalk {
        t_min_s: f64,
        t_max_s: f64,
        max_rate: f64,
        #[serde(default)]
        initial_s: Option<f64>,
    },
    /// Replay of a CSV trace `time_s,delay_s`; a relative path is taken from the scenario's folder.
    Trace {
        path: PathBuf,
        /// The trace as read once by [`LinkConfig::load_trace`] (at scenario load), so that
        /// every link built from this configuration replays what was checked.
        #[serde(skip)]
        loaded: Option<DelayTrace>,
    },
}

/// Packet loss of a directed link.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LossConfig {
    #[default]
    None,
    Bernoulli {
        p: f64,
    },
    GilbertElliott {
        p_good_to_bad: f64,
        p_bad_to_good: f64,
        #[serde(default)]
        loss_good: f64,
        #[serde(default = "one")]
        loss_bad: f64,
    },
}

fn one() -> f64 {
    1.0
}

/// Reordering: a packet gets an extra delay `U(0, max_extra_s)` with `probability`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReorderConfig {
    pub probability: f64,
    pub max_extra_s: f64,
}

/// Duplication: a packet is sent twice with `probability`, the copy `U(0, max_extra_s)` later.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct DuplicateConfig {
    pub probability: f64,
    pub max_extra_s: f64,
}

/// One directed link (all fields optional: the default is the lossless one-period link).
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    #[serde(default)]
    pub delay: DelayConfig,
    #[serde(default)]
    pub loss: LossConfig,
    #[serde(default)]
    pub reorder: Option<ReorderConfig>,
    #[serde(default)]
    pub duplicate: Option<DuplicateConfig>,
    /// Seed of every random draw on this link (delay walk, loss, reordering, duplication).
    #[serde(default)]
    pub seed: u64,
    /// In-flight buffer size (packets, at most [`MAX_LINK_PACKETS`]); default: enough for the
    /// largest delay.
    #[serde(default)]
    pub capacity: Option<usize>,
}

/// SplitMix64: independent sub-seeds from one scenario seed.
fn sub_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl LinkConfig {
    /// Check every field (trace files are read by [`build`](Self::build)).
    pub fn validate(&self) -> Result<(), ConfigError> {
        match &self.delay {
            DelayConfig::OnePeriod | DelayConfig::Trace { .. } => {}
            DelayConfig::Constant { delay_s } => delay("delay.delay_s", *delay_s)?,
            DelayConfig::RandomWalk {
                t_min_s,
                t_max_s,
                max_rate,
                initial_s,
            } => {
                delay("delay.t_min_s", *t_min_s)?;
                delay("delay.t_max_s", *t_max_s)?;
                if t_max_s < t_min_s {
                    return Err(invalid(
                        "delay.t_max_s",
                        t_max_s,
                        "must be >= delay.t_min_s",
                    ));
                }
                non_negative("delay.max_rate", *max_rate)?;
                if let Some(x) = initial_s {
                    if !(x.is_finite() && (*t_min_s..=*t_max_s).contains(x)) {
                        return Err(invalid(
                            "delay.initial_s",
                            x,
                            "must lie in [t_min_s, t_max_s]",
                        ));
                    }
                }
            }
        }
        match &self.loss {
            LossConfig::None => {}
            LossConfig::Bernoulli { p } => probability("loss.p", *p)?,
            LossConfig::GilbertElliott {
                p_good_to_bad,
                p_bad_to_good,
                loss_good,
                loss_bad,
            } => {
                probability("loss.p_good_to_bad", *p_good_to_bad)?;
                probability("loss.p_bad_to_good", *p_bad_to_good)?;
                probability("loss.loss_good", *loss_good)?;
                probability("loss.loss_bad", *loss_bad)?;
            }
        }
        if let Some(r) = &self.reorder {
            probability("reorder.probability", r.probability)?;
            delay("reorder.max_extra_s", r.max_extra_s)?;
        }
        if let Some(d) = &self.duplicate {
            probability("duplicate.probability", d.probability)?;
            delay("duplicate.max_extra_s", d.max_extra_s)?;
        }
        match self.capacity {
            Some(0) => return Err(invalid("capacity", 0, "must be >= 1")),
            Some(c) if c > MAX_LINK_PACKETS => {
                return Err(invalid(
                    "capacity",
                    c,
                    "must be at most 1048576 packets (MAX_LINK_PACKETS)",
                ))
            }
            _ => {}
        }
        Ok(())
    }

    /// Reads a trace delay once (a relative path from `base_dir`, the scenario file's folder)
    /// and keeps it in the configuration; nothing to do for the other delay kinds or a trace
    /// already read.
    pub fn load_trace(&mut self, base_dir: &Path) -> Result<(), ConfigError> {
        if let DelayConfig::Trace { path, loaded } = &mut self.delay {
            if loaded.is_none() {
                *loaded = Some(DelayTrace::from_file(&resolve(path, base_dir))?);
            }
        }
        Ok(())
    }

    /// Packets the in-flight buffer holds for a sender with network period `sender_period_s`:
    /// `capacity`, or enough for the largest delay (with reordering and duplication), with a
    /// margin. Refused beyond [`MAX_LINK_PACKETS`], naming the setting that asks for most of
    /// it. A trace must have been read ([`Self::load_trace`]) for its largest delay to count.
    pub fn in_flight_packets(&self, sender_period_s: f64) -> Result<usize, ConfigError> {
        if let Some(c) = self.capacity {
            return Ok(c);
        }
        let (delay_field, delay_s) = match &self.delay {
            DelayConfig::OnePeriod => ("delay", sender_period_s),
            DelayConfig::Constant { delay_s } => ("delay.delay_s", *delay_s),
            DelayConfig::RandomWalk { t_max_s, .. } => ("delay.t_max_s", *t_max_s),
            DelayConfig::Trace { loaded, .. } => (
                "delay.path",
                loaded.as_ref().map_or(0.0, |t| t.max_delay_s()),
            ),
        };
        let reorder_s = self.reorder.map_or(0.0, |r| r.max_extra_s);
        let duplicate_s = self.duplicate.map_or(0.0, |d| d.max_extra_s);
        let max_delay_s = delay_s + reorder_s + duplicate_s;
        let copies = if self.duplicate.is_some() { 2.0 } else { 1.0 };
        let packets = ((max_delay_s / sender_period_s + 4.0) * copies).ceil() + 16.0;
        if !packets.is_finite() || packets > MAX_LINK_PACKETS as f64 {
            let field = if reorder_s > delay_s.max(duplicate_s) {
                "reorder.max_extra_s"
            } else if duplicate_s > delay_s {
                "duplicate.max_extra_s"
            } else {
                delay_field
            };
            return Err(ConfigError::TooLarge {
                field,
                reason: format!(
                    "{max_delay_s} s of delay{} at {sender_period_s} s per packet holds {packets:.3e} packets in flight: more than {MAX_LINK_PACKETS} on one link (MAX_LINK_PACKETS, {} MiB); shorten the delay or lengthen the period",
                    if copies > 1.0 { " with duplicates" } else { "" },
                    (MAX_LINK_PACKETS * Link::SLOT_BYTES) >> 20
                ),
            });
        }
        Ok(packets as usize)
    }

    /// Build the link for a sender with network period `sender_period_s` (s). A relative trace
    /// path is resolved against `base_dir` (the scenario file's folder).
    pub fn build(&self, sender_period_s: f64, base_dir: &Path) -> Result<Link, ConfigError> {
        self.validate()?;
        if !(sender_period_s.is_finite() && sender_period_s > 0.0) {
            return Err(invalid(
                "sender_period_s",
                sender_period_s,
                "must be finite and > 0",
            ));
        }
        let mut config = self.clone();
        config.load_trace(base_dir)?;
        let capacity = config.in_flight_packets(sender_period_s)?;
        let delay = match &config.delay {
            DelayConfig::OnePeriod => DelayModel::constant(sender_period_s),
            DelayConfig::Constant { delay_s } => DelayModel::constant(*delay_s),
            DelayConfig::RandomWalk {
                t_min_s,
                t_max_s,
                max_rate,
                initial_s,
            } => {
                let seed = sub_seed(self.seed, 1);
                let initial = initial_s.unwrap_or_else(|| {
                    let u = (sub_seed(seed, 9) >> 11) as f64 / (1u64 << 53) as f64;
                    t_min_s + u * (t_max_s - t_min_s)
                });
                DelayModel::RandomWalk(Box::new(RandomWalkDelay::new(
                    *t_min_s, *t_max_s, *max_rate, initial, seed,
                )))
            }
            DelayConfig::Trace { loaded, .. } => DelayModel::Trace(
                loaded
                    .clone()
                    .expect("load_trace read the trace just above"),
            ),
        };
        let loss = match self.loss {
            LossConfig::None => LossModel::None,
            LossConfig::Bernoulli { p } => LossModel::Bernoulli { p },
            LossConfig::GilbertElliott {
                p_good_to_bad,
                p_bad_to_good,
                loss_good,
                loss_bad,
            } => LossModel::gilbert_elliott(p_good_to_bad, p_bad_to_good, loss_good, loss_bad),
        };
        let mut link = Link::new(
            delay,
            loss,
            sub_seed(self.seed, 2),
            sender_period_s,
            capacity,
        );
        if let Some(r) = self.reorder {
            link = link.with_reorder(Reorder {
                probability: r.probability,
                max_extra_s: r.max_extra_s,
            });
        }
        if let Some(d) = self.duplicate {
            link = link.with_duplicate(Duplicate {
                probability: d.probability,
                max_extra_s: d.max_extra_s,
            });
        }
        Ok(link)
    }
}

/// `path`, or `base_dir/path` for a relative one.
fn resolve(path: &Path, base_dir: &Path) -> PathBuf {
    if path.is_relative() {
        base_dir.join(path)
    } else {
        path.to_path_buf()
    }
}

/// How an r-PBC edge side treats what it receives.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReceiverConfig {
    /// Reconstruction strategy (default: energy budget).
    #[serde(default)]
    pub reconstruction: ReconstructionKind,
    /// Apply the `sqrt(1 - dT/dt)` gain of Remark 1 to fresh waves.
    #[serde(default)]
    pub delay_gain: bool,
    /// Cap on that gain (default 1: attenuate only, see [`DelayGain`]).
    #[serde(default)]
    pub delay_gain_max: Option<f64>,
    /// Playout (jitter) buffer depth in network samples; 0 (default) is "newest wins" (2.1).
    #[serde(default)]
    pub playout_depth: u32,
    /// Fixed playout delay (s): use each sample at `t_send + playout_delay_s` (overrides
    /// `playout_depth`). Choose >= the largest transport delay to remove reconstruction.
    #[serde(default)]
    pub playout_delay_s: Option<f64>,
}

impl ReceiverConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Some(d) = self.playout_delay_s {
            if !(d.is_finite() && (0.0..=MAX_DELAY_S).contains(&d)) {
                return Err(invalid(
                    "playout_delay_s",
                    d,
                    "must be finite and in [0, 60] (MAX_DELAY_S)",
                ));
            }
        }
        if self.playout_depth > crate::playout::MAX_PLAYOUT_DEPTH {
            return Err(invalid(
                "playout_depth",
                self.playout_depth,
                "must be <= 15",
            ));
        }
        if let Some(g) = self.delay_gain_max {
            if !(g.is_finite() && g >= 1.0) {
                return Err(invalid("delay_gain_max", g, "must be finite and >= 1"));
            }
        }
        Ok(())
    }

    /// Slots of the fixed-playout ring of one edge end whose sender has network period
    /// `network_period_s` (0 without `playout_delay_s`); refused beyond [`MAX_PLAYOUT_SLOTS`].
    pub fn playout_slots(&self, network_period_s: f64) -> Result<usize, ConfigError> {
        let Some(d) = self.playout_delay_s else {
            return Ok(0);
        };
        let slots = FixedPlayout::slots(d, network_period_s);
        if !slots.is_finite() || slots > MAX_PLAYOUT_SLOTS as f64 {
            return Err(ConfigError::TooLarge {
                field: "playout_delay_s",
                reason: format!(
                    "a playout delay of {d} s at {network_period_s} s per packet needs a ring of {slots:.3e} samples: more than {MAX_PLAYOUT_SLOTS} (MAX_PLAYOUT_SLOTS, {} MiB per edge end); shorten it or lengthen the period",
                    (MAX_PLAYOUT_SLOTS * FixedPlayout::SLOT_BYTES) >> 20
                ),
            });
        }
        Ok(slots as usize)
    }

    /// The delay gain estimator, if enabled.
    pub fn delay_gain(&self) -> Option<DelayGain> {
        self.delay_gain
            .then(|| DelayGain::new(self.delay_gain_max.unwrap_or(1.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<LinkConfig, toml::de::Error> {
        toml::from_str(text)
    }

    #[test]
    fn parses_the_documented_example() {
        let c = parse(
            r#"
seed = 11
delay = { kind = "random-walk", t_min_s = 0.3, t_max_s = 1.0, max_rate = 0.5 }
loss = { kind = "bernoulli", p = 0.05 }
reorder = { probability = 0.01, max_extra_s = 0.05 }
duplicate = { probability = 0.01, max_extra_s = 0.02 }
"#,
        )
        .unwrap();
        assert_eq!(c.seed, 11);
        assert!(matches!(
            c.delay,
            DelayConfig::RandomWalk {
                initial_s: None,
                ..
            }
        ));
        c.validate().unwrap();
        let link = c.build(0.001, Path::new(".")).unwrap();
        assert!((0.3..=1.0).contains(&link.current_delay_s()));
        let r: ReceiverConfig = toml::from_str(
            r#"reconstruction = "wvm"
delay_gain = true"#,
        )
        .unwrap();
        assert_eq!(r.reconstruction, ReconstructionKind::Wvm);
        assert_eq!(parse("").unwrap(), LinkConfig::default());
        let ge = parse(
            r#"loss = { kind = "gilbert-elliott", p_good_to_bad = 0.01, p_bad_to_good = 0.3 }"#,
        )
        .unwrap();
        assert_eq!(
            ge.loss,
            LossConfig::GilbertElliott {
                p_good_to_bad: 0.01,
                p_bad_to_good: 0.3,
                loss_good: 0.0,
                loss_bad: 1.0
            }
        );
    }

    #[test]
    fn trace_config_reads_a_relative_csv() {
        let dir = std::env::temp_dir().join(format!("coop-network-trace-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("d.csv"), "time_s,delay_s\n0,0.2\n10,0.4\n").unwrap();
        let c = parse(r#"delay = { kind = "trace", path = "d.csv" }"#).unwrap();
        let mut link = c.build(0.01, &dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let p = crate::WavePacket::new(crate::PayloadKind::Wave, 0, 0, 0, 5.0, &[1.0], 0.0);
        link.send(&p, 5.0);
        assert!((link.current_delay_s() - 0.3).abs() < 1e-12);
        assert_eq!(link.deliver_due(5.29, |_| ()), 0);
        assert_eq!(link.deliver_due(5.3, |_| ()), 1);
    }

    #[test]
    fn buffers_are_bounded_and_the_error_names_the_setting() {
        // The slot sizes the documented byte figures assume.
        assert_eq!(
            (Link::SLOT_BYTES, FixedPlayout::SLOT_BYTES),
            (120, 80),
            "update the MiB figures of MAX_LINK_PACKETS and MAX_PLAYOUT_SLOTS"
        );
        let c = |t: &str| parse(t).unwrap();
        // The paper's 1 s random walk at 1 kHz: 1020 packets.
        let walk =
            c(r#"delay = { kind = "random-walk", t_min_s = 0.3, t_max_s = 1.0, max_rate = 0.5 }"#);
        assert_eq!(walk.in_flight_packets(1e-3).unwrap(), 1020);
        assert_eq!(LinkConfig::default().in_flight_packets(1e-3).unwrap(), 21);
        // A legal delay at a legal period that needs too many packets, by the field that asks.
        let e = c(r#"delay = { kind = "constant", delay_s = 30.0 }"#)
            .in_flight_packets(1e-6)
            .unwrap_err();
        assert_eq!(e.field(), "delay.delay_s");
        assert!(e.reason().contains("MAX_LINK_PACKETS"), "{e}");
        let e = c(r#"reorder = { probability = 0.5, max_extra_s = 50.0 }"#)
            .in_flight_packets(1e-5)
            .unwrap_err();
        assert_eq!(e.field(), "reorder.max_extra_s");
        // Each delay setting at most MAX_DELAY_S, the buffer at most MAX_LINK_PACKETS.
        for (text, field) in [
            (
                r#"delay = { kind = "constant", delay_s = 1e6 }"#,
                "delay.delay_s",
            ),
            (
                r#"duplicate = { probability = 0.1, max_extra_s = 1e9 }"#,
                "duplicate.max_extra_s",
            ),
            (r#"capacity = 1000000000000"#, "capacity"),
        ] {
            let e = c(text).validate().unwrap_err();
            assert_eq!(e.field(), field, "{e}");
            assert!(c(text).build(1e-3, Path::new(".")).is_err());
        }
        // The playout ring: 2 * 0.1 s / 1 ms + 16 = 216 -> 256 slots; 60 s at 1 MHz is refused.
        let r = ReceiverConfig {
            playout_delay_s: Some(0.1),
            ..Default::default()
        };
        assert_eq!(r.playout_slots(1e-3).unwrap(), 256);
        assert_eq!(FixedPlayout::new(0.1, 1e-3).slots_allocated(), 256);
        let r = ReceiverConfig {
            playout_delay_s: Some(60.0),
            ..Default::default()
        };
        let e = r.playout_slots(1e-6).unwrap_err();
        assert_eq!(e.field(), "playout_delay_s");
        assert_eq!(ReceiverConfig::default().playout_slots(1e-6).unwrap(), 0);
    }

    #[test]
    fn unknown_fields_and_kinds_are_errors() {
        assert!(parse(r#"delay = { kind = "constant", delay_s = 0.1, jitter = 2 }"#).is_err());
        assert!(parse(r#"delay = { kind = "warp" }"#).is_err());
        assert!(parse(r#"los = { kind = "none" }"#).is_err());
        assert!(toml::from_str::<ReceiverConfig>(r#"reconstruction = "magic""#).is_err());
    }

    #[test]
    fn validation_names_field_and_value() {
        let msg = |t: &str| parse(t).unwrap().validate().unwrap_err().to_string();
        assert_eq!(
            msg(r#"loss = { kind = "bernoulli", p = 1.5 }"#),
            "network config: loss.p = 1.5: must be a probability in [0, 1]"
        );
        assert_eq!(
            msg(
                r#"delay = { kind = "random-walk", t_min_s = 0.8, t_max_s = 0.3, max_rate = 0.5 }"#
            ),
            "network config: delay.t_max_s = 0.3: must be >= delay.t_min_s"
        );
        assert_eq!(
            msg(r#"delay = { kind = "constant", delay_s = -0.1 }"#),
            "network config: delay.delay_s = -0.1: must be finite and >= 0"
        );
        assert!(msg(r#"reorder = { probability = 0.1, max_extra_s = nan }"#)
            .contains("reorder.max_extra_s = NaN"));
        let e = LinkConfig {
            delay: DelayConfig::Trace {
                path: "no/such.csv".into(),
                loaded: None,
            },
            ..Default::default()
        }
        .build(0.001, Path::new("/nonexistent"))
        .unwrap_err()
        .to_string();
        assert!(e.contains("/nonexistent/no/such.csv"), "{e}");
        let r = ReceiverConfig {
            delay_gain_max: Some(0.5),
            ..Default::default()
        };
        assert!(r
            .validate()
            .unwrap_err()
            .to_string()
            .contains("delay_gain_max = 0.5"));
    }
}
