//! The live view of a run in Foxglove, and the same 3D scene in its MCAP recording.
//!
//! A [`LiveServer`] serves the Foxglove WebSocket protocol (the `foxglove` crate's server; its
//! WebSocket subprotocol is `foxglove.sdk.v1`) on 127.0.0.1 unless told another address. Its [`LiveObserver`] is a
//! [`coop_engine::observe::RunObserver`] outside the real-time loops: `coop sim` adds it to its
//! observers, and the recorder process of `coop run` feeds it the rounds it rebuilds. The
//! observer copies one step in every `1 / rate_hz` of wall time into a [`Frame`] and hands it to
//! the server's publisher thread over a bounded queue; when the queue is full the frame is
//! dropped and counted, so a slow or hostile client never slows the run (the foxglove server
//! itself keeps a bounded backlog per client and drops its oldest messages).
//!
//! Channels (topics, schema names and encodings in [`topics`]): `/agent/<name>`, `/edge/<a>-<b>`,
//! `/link/<from>-<to>`, `/timing/<agent>` (`coop run` only) as JSON, and the well-known
//! `/scene` (`foxglove.SceneUpdate`), `/tf` (`foxglove.FrameTransforms`) and `/log`
//! (`foxglove.Log`) as protobuf. [`SceneRecorder`] writes the last three, and the `/link`
//! ledgers, into an [`coop_record::McapRecorder`] beside its JSON channels; [`json`] writes the
//! live view's JSON for the recorder of `coop run` too (`/timing/<agent>`).

mod capture;
mod events;
mod frame;
pub mod json;
mod layout;
mod observer;
mod panda;
mod publish;
mod scene;
mod scene_mcap;
mod server;
pub mod topics;

pub use capture::{Capture, Decimation};
pub use events::SampleEvents;
pub use frame::{AgentFrame, EdgeFrame, Event, Frame, Level, LinkFrame, TimingFrame};
pub use layout::{AgentShape, Layout};
pub use observer::LiveObserver;
pub use panda::PandaLinks;
pub use scene::SceneBuilder;
pub use scene_mcap::{RecordingWithScene, SceneRecorder};
pub use server::{parse_addr, LiveOptions, LiveServer, LiveStats, DEFAULT_ADDR};

use std::net::SocketAddr;

/// What can go wrong starting the live view or recording its scene.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("live view: cannot serve on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        source: foxglove::FoxgloveError,
    },
    #[error("live view: bad option: {0}")]
    BadOptions(String),
    #[error("live view: cannot start its publisher thread: {0}")]
    Thread(std::io::Error),
    #[error("live view: creating channel {topic}: {source}")]
    Channel {
        topic: String,
        source: foxglove::FoxgloveError,
    },
    #[error(transparent)]
    Record(#[from] coop_record::RecordError),
}
