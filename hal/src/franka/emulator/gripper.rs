//! The Franka Hand's server on its own port ([`crate::franka::wire::gripper`]): homing, move,
//! grasp with width / speed / force / epsilon, stop, and the state stream, with simulated
//! fingers. One controlling client at a time, like the arm's port ([`super::port`]).
//!
//! The fingers move the opening at the commanded speed; a grasp closes until the fingers meet
//! the simulated object (or each other) and succeeds when the final opening lies in `[width -
//! epsilon_inner, width + epsilon_outer]`, as libfranka documents `Gripper::grasp`; the object
//! is then held (`is_grasped`) until a move or stop releases it. Commands block the client until
//! the motion ends, as on the hand. Emulator choices (Franka Hand figures): an 80 mm stroke
//! ([`MAX_WIDTH`]), speed capped at [`MAX_SPEED`], force at most [`MAX_FORCE`], homing at
//! [`HOMING_SPEED`] (close, then open to measure the maximum width), states every
//! [`STATE_PERIOD_CYCLES`] ms at a constant [`TEMPERATURE`].

use std::net::SocketAddr;

use super::connection::{CloseReason, Connection};
use super::port::Handshake;
use crate::franka::wire::gripper::{
    encode_response, GripperRequest, GripperState, GripperStatus, GRIPPER_HEADER_SIZE,
    GRIPPER_SIZE_FIELD, GRIPPER_VERSION,
};

/// Full opening of the fingers (m).
pub const MAX_WIDTH: f64 = 0.08;
/// Fastest opening rate (m/s).
pub const MAX_SPEED: f64 = 0.1;
/// Largest grasp force accepted (N).
pub const MAX_FORCE: f64 = 140.0;
/// Opening rate while homing (m/s).
pub const HOMING_SPEED: f64 = 0.05;
/// A state every this many 1 ms cycles.
pub const STATE_PERIOD_CYCLES: u64 = 10;
/// Reported temperature (deg C).
pub const TEMPERATURE: u16 = 30;

/// The simulated hand's configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GripperConfig {
    /// TCP port (libfranka: 1338); 0 = any free port.
    pub port: u16,
    /// An object between the fingers, of this width (m); `None`: nothing to grasp.
    pub object_width: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Task {
    /// Close, then open to the full width.
    Homing { opening: bool },
    /// Move the opening to `stop_at` at `speed`; then answer per `grasp`.
    Travel {
        stop_at: f64,
        speed: f64,
        grasp: Option<(f64, f64, f64)>,
    },
}

/// A response the server owes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GripperReply {
    pub command: u16,
    pub command_id: u32,
    pub status: GripperStatus,
}

/// The simulated fingers.
#[derive(Clone, Debug)]
pub struct SimulatedHand {
    /// Opening (m).
    pub width: f64,
    pub max_width: f64,
    pub is_grasped: bool,
    pub object_width: Option<f64>,
    task: Option<(Task, u16, u32)>,
    message_id: u32,
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl SimulatedHand {
    pub fn new(config: &GripperConfig) -> Self {
        SimulatedHand {
            width: MAX_WIDTH,
            max_width: MAX_WIDTH,
            is_grasped: false,
            object_width: config.object_width,
            task: None,
            message_id: 0,
        }
    }

    /// Where closing from `from` towards `target` stops: at the object if it is in the way.
    fn closing_stop(&self, from: f64, target: f64) -> f64 {
        match self.object_width {
            Some(o) if o <= from && o >= target => o,
            _ => target,
        }
    }

    /// A new request: an immediate reply, or `None` while the motion runs. A running motion is
    /// superseded (its reply: Aborted, in `out`).
    pub fn request(
        &mut self,
        command_id: u32,
        request: &GripperRequest,
        out: &mut Vec<GripperReply>,
    ) {
        let command = request.command();
        let task = match *request {
            GripperRequest::Connect { .. } => return,
            GripperRequest::Stop => {
                if let Some((_, c, id)) = self.task.take() {
                    out.push(GripperReply {
                        command: c,
                        command_id: id,
                        status: GripperStatus::Aborted,
                    });
                }
                self.is_grasped = false;
                out.push(GripperReply {
                    command,
                    command_id,
                    status: GripperStatus::Success,
                });
                return;
            }
            GripperRequest::Homing => Some(Task::Homing { opening: false }),
            GripperRequest::Move { width, speed } => {
                (finite(&[width, speed]) && (0.0..=self.max_width).contains(&width) && speed > 0.0)
                    .then(|| Task::Travel {
                        stop_at: if width < self.width {
                            self.closing_stop(self.width, width)
                        } else {
                            width
                        },
                        speed: speed.min(MAX_SPEED),
                        grasp: None,
                    })
            }
            GripperRequest::Grasp {
                width,
                epsilon_inner,
                epsilon_outer,
                speed,
                force,
            } => (finite(&[width, epsilon_inner, epsilon_outer, speed, force])
                && (0.0..=self.max_width).contains(&width)
                && speed > 0.0
                && (0.0..=MAX_FORCE).contains(&force)
                && epsilon_inner >= 0.0
                && epsilon_outer >= 0.0)
                .then(|| Task::Travel {
                    // A grasp closes until the fingers meet resistance: the object, else each
                    // other; opening, it stops at the width.
                    stop_at: if width <= self.width {
                        self.closing_stop(self.width, 0.0)
                    } else {
                        width
                    },
                    speed: speed.min(MAX_SPEED),
                    grasp: Some((width, epsilon_inner, epsilon_outer)),
                }),
        };
        let Some(task) = task else {
            out.push(GripperReply {
                command,
                command_id,
                status: GripperStatus::Fail,
            });
            return;
        };
        if let Some((_, c, id)) = self.task.take() {
            out.push(GripperReply {
                command: c,
                command_id: id,
                status: GripperStatus::Aborted,
            });
        }
        self.is_grasped = false;
        self.task = Some((task, command, command_id));
    }

    /// Advance the fingers by `dt` seconds; a finished motion's reply goes into `out`.
    pub fn step(&mut self, dt: f64, out: &mut Vec<GripperReply>) {
        let Some((task, command, command_id)) = self.task else {
            return;
        };
        let reply = |status| GripperReply {
            command,
            command_id,
            status,
        };
        match task {
            Task::Homing { opening: false } => {
                self.width = (self.width - HOMING_SPEED * dt).max(0.0);
                if self.width == 0.0 {
                    self.task = Some((Task::Homing { opening: true }, command, command_id));
                }
            }
            Task::Homing { opening: true } => {
                self.width = (self.width + HOMING_SPEED * dt).min(MAX_WIDTH);
                if self.width == MAX_WIDTH {
                    self.max_width = MAX_WIDTH;
                    self.task = None;
                    out.push(reply(GripperStatus::Success));
                }
            }
            Task::Travel {
                stop_at,
                speed,
                grasp,
            } => {
                let step = speed * dt;
                let d = stop_at - self.width;
                if d.abs() > step {
                    self.width += step * d.signum();
                    return;
                }
                self.width = stop_at;
                self.task = None;
                let status = match grasp {
                    Some((w, inner, outer)) => {
                        let ok = self.width >= w - inner && self.width <= w + outer;
                        self.is_grasped = ok;
                        if ok {
                            GripperStatus::Success
                        } else {
                            GripperStatus::Unsuccessful
                        }
                    }
                    // A move blocked by the object short of its width did not get there.
                    None if self.object_width == Some(stop_at) => GripperStatus::Unsuccessful,
                    None => GripperStatus::Success,
                };
                out.push(reply(status));
            }
        }
    }

    /// The next state datagram.
    pub fn state(&mut self) -> GripperState {
        self.message_id = self.message_id.wrapping_add(1);
        GripperState {
            message_id: self.message_id,
            width: self.width,
            max_width: self.max_width,
            is_grasped: self.is_grasped,
            temperature: TEMPERATURE,
        }
    }
}

/// Total size of a gripper Connect request.
const CONNECT_SIZE: usize = GRIPPER_HEADER_SIZE + 4;

/// Answer a pending gripper connection's Connect: `Some(udp peer)` when accepted.
pub fn handshake(conn: &mut Connection, buf: &mut Vec<u8>) -> (Handshake, Option<SocketAddr>) {
    let size = match conn.frame(GRIPPER_SIZE_FIELD, GRIPPER_HEADER_SIZE) {
        Ok(Some(n)) => n,
        Ok(None) => return (Handshake::Waiting, None),
        Err(_) => return (Handshake::Refused(CloseReason::Framing), None),
    };
    let decoded = GripperRequest::decode(&conn.received()[..size]);
    conn.consume(size);
    let (id, version, udp_port) = match decoded {
        Ok((id, GripperRequest::Connect { version, udp_port })) if size == CONNECT_SIZE => {
            (id, version, udp_port)
        }
        _ => return (Handshake::Refused(CloseReason::Framing), None),
    };
    let ok = version == GRIPPER_VERSION;
    encode_response(0, id, if ok { 0 } else { 1 }, Some(GRIPPER_VERSION), buf);
    conn.queue(buf);
    if ok {
        (
            Handshake::Accepted,
            Some(SocketAddr::new(conn.peer.ip(), udp_port)),
        )
    } else {
        (Handshake::Refused(CloseReason::VersionRefused), None)
    }
}
