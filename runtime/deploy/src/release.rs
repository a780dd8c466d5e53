//! When the real-time emulator lets a packet go: its release instant on `CLOCK_MONOTONIC`.
//!
//! A link computes a packet's due time `d = t_send + T(t_send)` on the sender's nominal clock
//! (step k is at `k Ts` after the run's shared start). Two schedules turn it into an instant:
//!
//! - [`ReleaseSchedule::exact`]: at `start + d`, nothing else. What `coop bench netem` measures
//!   (release error = actual release minus this instant), and what a consumer that wakes on
//!   the packet itself wants.
//! - [`ReleaseSchedule::for_agents`]: what `coop run` uses. Agents do not wake on packets, they
//!   read their rx services once per step, at `start + k Ts` (plus their wake-up latency).
//!   `coop sim` (and the lock-step run) hand a packet to the receiver at the first step `k` with
//!   `d <= k Ts` (to 1 ns), and never in the step it was sent in (the receive precedes the
//!   send in a step), so `k = max(ceil(d / Ts), k_send + 1)`. A real-time release makes the
//!   same step read it when it lands strictly between the reads of steps `k - 1` and `k`.
//!   Releasing at exactly `start + d` would not: for every "no delay" link (one period) and
//!   every delay that is a whole number of periods, `d` is the very instant step `k` reads, so
//!   the emulator's wake-up would race the agent's and lose about half the time: one extra
//!   period of delay on those packets. Hence the release instant is `d` clamped into
//!   `[(k - 1) Ts + Ts/4, k Ts - Ts/2]`: a packet due in the second quarter of the period
//!   before its reading step leaves at its due time; one due within a quarter period
//!   after a step waits until `(k - 1) Ts + Ts/4` (the step before was not meant to see it,
//!   and an agent waking up to `Ts/4` late must not); one due in the second half of the period
//!   or on the step itself leaves half a period before the step: the margin against a late
//!   emulator wake-up the grid emulator had (it woke half a period before each step and
//!   released what was due by it), so no packet gets an extra period more often than before.
//!   A zero-delay packet sent at step k leaves at `k Ts + Ts/4`, read at k + 1 as in the
//!   simulator. What changed against the grid: the emulator wakes only when a packet arrives
//!   or one is due (not every period), packets due early in a period leave before the grid
//!   point, and each packet's scheduled instant and release error are measured.
//!
//! An emulator wake-up more than `Ts/2` late costs that packet one period (the agent counts
//! such reads as late); an agent wake-up more than `Ts/4` late may read a packet released at
//! `(k - 1) Ts + Ts/4` one step early (counted as early).

use super::wire::NO_STEP;
use coop_network::link::DELIVERY_TOLERANCE_S;

/// Maps due times (s, on the run's nominal clock) to release instants (ns).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReleaseSchedule {
    /// `CLOCK_MONOTONIC` of `t = 0` (ns).
    start_ns: u64,
    /// Agents' period (s; 0: exact release).
    period_s: f64,
    period_ns: u64,
    /// Release at the latest this long before the reading step (ns).
    lead_ns: u64,
    /// Release at the earliest this long after the step before it (ns).
    hold_ns: u64,
}

/// One packet's release: when, and which agent step is meant to read it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Release {
    /// `CLOCK_MONOTONIC` (ns).
    pub at_ns: u64,
    /// The reading step, or [`NO_STEP`] for the exact schedule.
    pub k: u64,
}

fn seconds_to_ns(s: f64) -> u64 {
    // `as` saturates: negative and NaN become 0, huge values u64::MAX.
    (s * 1e9).round() as u64
}

impl ReleaseSchedule {
    /// The run's time (s since the shared start) at `CLOCK_MONOTONIC` reading `now_ns`.
    pub fn run_time_s(&self, now_ns: u64) -> f64 {
        now_ns.saturating_sub(self.start_ns) as f64 * 1e-9
    }

    /// Release at the due time itself.
    pub fn exact(start_ns: u64) -> Self {
        Self {
            start_ns,
            period_s: 0.0,
            period_ns: 0,
            lead_ns: 0,
            hold_ns: 0,
        }
    }

    /// Release so that the agent step the simulator would deliver at reads it (see the module
    /// doc), for agents with period `period_s` (s) started at `start_ns`.
    pub fn for_agents(start_ns: u64, period_s: f64) -> Self {
        let period_ns = seconds_to_ns(period_s).max(1);
        Self {
            start_ns,
            period_s,
            period_ns,
            lead_ns: period_ns / 2,
            hold_ns: period_ns / 4,
        }
    }

    /// How early before its reading step a packet due at that step leaves (ns).
    pub fn lead_ns(&self) -> u64 {
        self.lead_ns
    }

    /// The release of a packet sent at `t_send_s` and due at `due_s` (both s since the start).
    /// A non-finite time releases at once (exact) or for the step after the send.
    pub fn release(&self, due_s: f64, t_send_s: f64) -> Release {
        if self.period_ns == 0 {
            let d = if due_s.is_finite() {
                seconds_to_ns(due_s)
            } else {
                0
            };
            return Release {
                at_ns: self.start_ns.saturating_add(d),
                k: NO_STEP,
            };
        }
        let ts = self.period_s;
        let k_send = if t_send_s.is_finite() {
            (t_send_s / ts).round().max(0.0)
        } else {
            0.0
        };
        let k_due = if due_s.is_finite() {
            ((due_s - DELIVERY_TOLERANCE_S) / ts).ceil()
        } else {
            0.0
        };
        let k = k_due.max(k_send + 1.0) as u64; // >= 1
        let step_ns = k.saturating_mul(self.period_ns);
        let lo = step_ns - self.period_ns + self.hold_ns;
        let hi = step_ns - self.lead_ns;
        let d = if due_s.is_finite() {
            seconds_to_ns(due_s)
        } else {
            lo
        };
        Release {
            at_ns: self.start_ns.saturating_add(d.clamp(lo, hi)),
            k,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: f64 = 1e-3;
    const START: u64 = 5_000_000_000;

    fn ns(s: f64) -> u64 {
        START + (s * 1e9).round() as u64
    }

    #[test]
    fn a_packet_due_at_a_step_leaves_half_a_period_before_it() {
        let s = ReleaseSchedule::for_agents(START, T);
        for k in [0u64, 1, 7, 99_999] {
            let t = k as f64 * T;
            // The canonical no-delay link: one period.
            let r = s.release(t + T, t);
            assert_eq!(r.k, k + 1);
            assert_eq!(r.at_ns, ns((k + 1) as f64 * T) - 500_000);
            // A delay of 20 whole periods.
            let r = s.release(t + 20.0 * T, t);
            assert_eq!(r.k, k + 20);
            assert_eq!(r.at_ns, ns((k + 20) as f64 * T) - 500_000);
        }
    }

    #[test]
    fn zero_delay_is_read_at_the_next_step_like_the_simulator() {
        let s = ReleaseSchedule::for_agents(START, T);
        let t = 42.0 * T;
        let r = s.release(t, t);
        assert_eq!(r.k, 43);
        assert_eq!(r.at_ns, ns(t) + 250_000);
    }

    #[test]
    fn a_packet_due_in_the_second_quarter_leaves_at_its_due_time() {
        let s = ReleaseSchedule::for_agents(START, T);
        let t = 10.0 * T;
        let due = t + 0.3 + 0.4 * T; // 300.4 periods after the send
        let r = s.release(due, t);
        assert_eq!(r.k, 311);
        assert_eq!(r.at_ns, ns(due));
        // Just after a step: held to a quarter period after it (that step must not read it).
        let due = t + 0.3 + 0.1 * T;
        let r = s.release(due, t);
        assert_eq!(r.k, 311);
        assert_eq!(r.at_ns, ns(310.0 * T) + 250_000);
        // In the second half: half a period before the step at the latest.
        let due = t + 0.3 + 0.9 * T;
        let r = s.release(due, t);
        assert_eq!(r.k, 311);
        assert_eq!(r.at_ns, ns(311.0 * T) - 500_000);
    }

    #[test]
    fn releases_stay_inside_the_reading_steps_window_and_keep_due_order() {
        let s = ReleaseSchedule::for_agents(START, T);
        let t_send = 3.0 * T;
        let mut last = 0;
        for i in 0..5000 {
            let due = t_send + i as f64 * 1.37e-6;
            let r = s.release(due, t_send);
            let step = START + r.k * 1_000_000;
            assert!(r.at_ns > step - 1_000_000 && r.at_ns < step, "{due}: {r:?}");
            assert!(r.k as f64 * T >= due - 1e-9 && r.k > 3);
            assert!(r.at_ns >= last, "monotone in the due time");
            last = r.at_ns;
        }
    }

    #[test]
    fn exact_schedule_is_the_due_time() {
        let s = ReleaseSchedule::exact(START);
        let r = s.release(1.234_567_891, 1.0);
        assert_eq!(
            r,
            Release {
                at_ns: START + 1_234_567_891,
                k: NO_STEP
            }
        );
        assert_eq!(s.release(f64::NAN, 0.0).at_ns, START);
        let a = ReleaseSchedule::for_agents(START, T).release(f64::INFINITY, f64::NAN);
        assert_eq!(a.k, 1);
        assert_eq!(a.at_ns, START + 250_000);
    }
}
