//! The delay-dependent gain `f = sqrt(1 - dT/dt)` on a received wave (paper Remark 1, ref. [30],
//! algorithms.md 1.4), with `1 - dT/dt` estimated from send stamps.

/// Estimator of `f = sqrt(1 - dT/dt)` from consecutive used packets:
/// `1 - dT/dt ~ (t_send - t_send_prev) / (t_recv - t_recv_prev)`, i.e. how much sender time
/// one receiver second covers.
///
/// `max_gain` caps `f`. With the default cap 1 the gain only ever attenuates, so every discrete
/// passivity guarantee of the reconstruction strategies is kept (`f^2 <= 1 - T'` still holds
/// when the delay shrinks). A cap above 1 gives the exact continuous-time form `f^2 = 1 - T'`,
/// under which in-transit energy equals energy in minus energy out; in discrete time that can
/// amplify a wave, so use it with the energy-budget strategy, which clamps it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DelayGain {
    max_gain: f64,
    last: Option<(f64, f64)>,
    gain: f64,
}

impl Default for DelayGain {
    fn default() -> Self {
        Self::new(1.0)
    }
}

impl DelayGain {
    /// A gain estimator capped at `max_gain` (>= 0; a non-finite or negative cap means 1).
    pub fn new(max_gain: f64) -> Self {
        let max_gain = if max_gain.is_finite() && max_gain >= 0.0 {
            max_gain
        } else {
            1.0
        };
        Self {
            max_gain,
            last: None,
            gain: 1.0,
        }
    }

    /// The gain for a packet sent at `t_send_s` and used at `t_recv_s` (s). The first packet gets 1.
    pub fn update(&mut self, t_send_s: f64, t_recv_s: f64) -> f64 {
        let gain = match self.last {
            Some((send_prev, recv_prev)) if t_recv_s > recv_prev => {
                let ratio = (t_send_s - send_prev) / (t_recv_s - recv_prev);
                if ratio.is_finite() {
                    ratio.clamp(0.0, self.max_gain * self.max_gain).sqrt()
                } else {
                    1.0
                }
            }
            _ => 1.0,
        };
        self.last = Some((t_send_s, t_recv_s));
        self.gain = gain;
        gain
    }

    /// The last gain handed out.
    pub fn last_gain(&self) -> f64 {
        self.gain
    }
}
