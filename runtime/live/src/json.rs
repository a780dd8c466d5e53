//! The JSON messages of the live view's JSON channels (schemas in [`super::topics`]), written
//! the same into the MCAP recording (`/link/<from>-<to>`, `/timing/<agent>`). Each function
//! serialises into a buffer it clears first.

use super::frame::{AgentFrame, EdgeFrame, LinkFrame, TimingFrame};
use serde::Serialize;

#[derive(Serialize)]
struct Agent<'a> {
    t: f64,
    z: &'a [f64],
    z_dot: &'a [f64],
    tau: &'a [f64],
    storage_j: f64,
    energy_j: f64,
    singular: bool,
}

#[derive(Serialize)]
struct Edge {
    t: f64,
    error_m: f64,
    ledger_j: f64,
    power_a_w: f64,
    power_b_w: f64,
}

#[derive(Serialize)]
struct Link {
    t: f64,
    packets_sent: u64,
    packets_received: u64,
    packets_used: u64,
    packets_late: u64,
    packets_rejected: u64,
    packets_lost: Option<u64>,
    packets_in_flight: Option<u64>,
    energy_sent_j: f64,
    energy_drawn_j: f64,
}

#[derive(Serialize)]
struct Timing {
    t: f64,
    k: u64,
    cycles: u64,
    deadline_misses: u64,
    skipped: u64,
    wake_latency_ns: u64,
    compute_ns: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    wake_q_ns: Option<[u64; 6]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    compute_q_ns: Option<[u64; 3]>,
}

/// Serialises into `out` (cleared first); non-finite numbers become `null`.
fn write(out: &mut Vec<u8>, value: &impl Serialize) {
    out.clear();
    serde_json::to_writer(&mut *out, value).expect("plain structs serialise");
}

pub fn agent(out: &mut Vec<u8>, t: f64, a: &AgentFrame) {
    write(
        out,
        &Agent {
            t,
            z: &a.z,
            z_dot: &a.z_dot,
            tau: &a.tau,
            storage_j: a.storage_j,
            energy_j: a.energy_j,
            singular: a.singular,
        },
    );
}

pub fn edge(out: &mut Vec<u8>, t: f64, e: &EdgeFrame) {
    write(
        out,
        &Edge {
            t,
            error_m: e.error_m,
            ledger_j: e.ledger_j,
            power_a_w: e.power_a_w,
            power_b_w: e.power_b_w,
        },
    );
}

pub fn link(out: &mut Vec<u8>, t: f64, l: &LinkFrame) {
    write(
        out,
        &Link {
            t,
            packets_sent: l.packets_sent,
            packets_received: l.packets_received,
            packets_used: l.packets_used,
            packets_late: l.packets_late,
            packets_rejected: l.packets_rejected,
            packets_lost: l.packets_lost,
            packets_in_flight: l.packets_in_flight,
            energy_sent_j: l.energy_sent_j,
            energy_drawn_j: l.energy_drawn_j,
        },
    );
}

pub fn timing(out: &mut Vec<u8>, t: f64, x: &TimingFrame) {
    write(
        out,
        &Timing {
            t,
            k: x.k,
            cycles: x.cycles,
            deadline_misses: x.deadline_misses,
            skipped: x.skipped,
            wake_latency_ns: x.wake_latency_ns,
            compute_ns: x.compute_ns,
            wake_q_ns: x.wake_q_ns,
            compute_q_ns: x.compute_q_ns,
        },
    );
}
