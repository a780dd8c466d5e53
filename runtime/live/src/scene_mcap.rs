//! [`SceneRecorder`]: the live view's well-known messages (`/scene`, `/tf`, `/log`, protobuf
//! with the schemas the `foxglove` crate ships) in an MCAP recording, beside its JSON channels,
//! so that a recording opened in Foxglove shows the robots move; and the live view's link
//! ledgers (`/link/<from>-<to>`, its JSON and schema) when the run hands it link samples. The
//! scene and the ledgers are kept at [`SceneRecorder::RATE_HZ`] of sample time (the same steps
//! on every run: a ledger's counters are cumulative, every step would double a recording for no
//! news); log and message times are the sample time, as for the JSON channels.

use super::capture::{Capture, Decimation};
use super::events::SampleEvents;
use super::frame::Event;
use super::json;
use super::layout::Layout;
use super::scene::{timestamp, SceneBuilder};
use super::topics;
use super::LiveError;
use coop_engine::observe::{
    AgentSample, EdgeSample, LinkSample, ObserverError, RunMeta, RunObserver,
};
use coop_record::{ExtraChannel, McapRecorder, RecordError};
use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use foxglove::Encode;

/// Writes the scene of a run into a recorder it is handed at each call.
#[derive(Debug)]
pub struct SceneRecorder {
    capture: Capture,
    builder: SceneBuilder,
    events: SampleEvents,
    /// `/scene`, `/tf`, `/log`, once started.
    channels: Option<[ExtraChannel; 3]>,
    /// `/link/<from>-<to>` per directed link (edge e's a -> b at 2 e), once started.
    links: Vec<ExtraChannel>,
    buf: Vec<u8>,
}

fn add<T: Encode>(rec: &mut McapRecorder, topic: &str) -> Result<ExtraChannel, RecordError> {
    let schema = T::get_schema().expect("foxglove's well-known messages have schemas");
    rec.add_channel(
        topic,
        &schema.name,
        &schema.encoding,
        &schema.data,
        &T::get_message_encoding(),
    )
}

impl SceneRecorder {
    /// Scene updates per second of sample time (Hz).
    pub const RATE_HZ: f64 = 30.0;

    pub fn new(layout: Layout) -> Self {
        let names = layout.agents.iter().map(|a| a.name.clone()).collect();
        Self {
            capture: Capture::new(
                layout.agents.len(),
                layout.edges.len(),
                Decimation::SampleTime(1.0 / Self::RATE_HZ),
            ),
            builder: SceneBuilder::new(layout),
            events: SampleEvents::new(names),
            channels: None,
            links: Vec::new(),
            buf: Vec::with_capacity(4096),
        }
    }

    /// Adds the channels to `rec` (after its `start_run`) and logs the run's start.
    pub fn start(&mut self, rec: &mut McapRecorder, meta: &RunMeta) -> Result<(), LiveError> {
        self.channels = Some([
            add::<SceneUpdate>(rec, topics::SCENE)?,
            add::<FrameTransforms>(rec, topics::TF)?,
            add::<Log>(rec, topics::LOG)?,
        ]);
        let layout = self.builder.layout();
        let name = |i: usize| layout.agents[i].name.as_str();
        self.links = (0..2 * layout.edges.len())
            .map(|l| {
                let (from, to) = layout.link(l);
                rec.add_json_channel(
                    &topics::link(name(from), name(to)),
                    topics::LINK_SCHEMA_NAME,
                    topics::LINK_SCHEMA,
                )
            })
            .collect::<Result<_, _>>()?;
        let e = self.events.start(meta);
        self.event(rec, &e);
        Ok(())
    }

    fn write<T: Encode>(
        buf: &mut Vec<u8>,
        rec: &mut McapRecorder,
        ch: ExtraChannel,
        t_s: f64,
        msg: &T,
    ) {
        buf.clear();
        if msg.encode(buf).is_ok() {
            rec.write_json(ch, t_s, buf);
        }
    }

    fn write_done(&mut self, rec: &mut McapRecorder) {
        let (Some([scene, tf, _]), Some(frame)) = (self.channels, self.capture.take()) else {
            return;
        };
        let ts = timestamp(frame.t_s, 0);
        let (update, transforms) = (
            self.builder.scene(frame, ts),
            self.builder.transforms(frame, ts),
        );
        let t_s = frame.t_s;
        Self::write(&mut self.buf, rec, scene, t_s, &update);
        Self::write(&mut self.buf, rec, tf, t_s, &transforms);
        for (ch, l) in self.links.iter().zip(&frame.links) {
            if l.present {
                json::link(&mut self.buf, t_s, l);
                rec.write_json(*ch, t_s, &self.buf);
            }
        }
    }

    pub fn agent(&mut self, rec: &mut McapRecorder, index: usize, s: &AgentSample<'_>) {
        self.capture.agent(index, s);
        self.write_done(rec);
        if let Some(e) = self.events.agent(index, s) {
            self.event(rec, &e);
        }
    }

    pub fn edge(&mut self, rec: &mut McapRecorder, index: usize, s: &EdgeSample<'_>) {
        self.capture.edge(index, s);
        self.write_done(rec);
    }

    /// Directed link `index`'s ledger (edge e's a -> b at 2 e, b -> a at 2 e + 1).
    pub fn link(&mut self, rec: &mut McapRecorder, index: usize, s: &LinkSample<'_>) {
        self.capture.link(index, s);
        self.write_done(rec);
    }

    /// Logs an event on `/log`.
    pub fn event(&mut self, rec: &mut McapRecorder, e: &Event) {
        if let Some([_, _, log]) = self.channels {
            let msg = SceneBuilder::log(e, timestamp(e.t_s, 0));
            Self::write(&mut self.buf, rec, log, e.t_s, &msg);
        }
    }

    /// Writes the last step and logs the run's end; before the recorder is finished.
    pub fn finish(&mut self, rec: &mut McapRecorder) {
        self.capture.complete();
        self.write_done(rec);
        let e = self.events.finish("");
        self.event(rec, &e);
    }
}

/// A recorder and its scene as one observer (`coop sim --record`). Its `finish` finishes both;
/// [`RecordingWithScene::finish_file`] does the same for a caller that orders its outputs.
pub struct RecordingWithScene {
    pub recorder: McapRecorder,
    pub scene: SceneRecorder,
}

impl RecordingWithScene {
    pub fn finish_file(&mut self) -> Result<(), RecordError> {
        self.scene.finish(&mut self.recorder);
        self.recorder.finish_file()
    }
}

impl RunObserver for RecordingWithScene {
    fn start(&mut self, meta: &RunMeta) -> Result<(), ObserverError> {
        self.recorder.start_run(meta)?;
        self.scene.start(&mut self.recorder, meta)?;
        Ok(())
    }
    fn agent(&mut self, index: usize, s: &AgentSample<'_>) {
        self.recorder.agent(index, s);
        self.scene.agent(&mut self.recorder, index, s);
    }
    fn edge(&mut self, index: usize, s: &EdgeSample<'_>) {
        self.recorder.edge(index, s);
        self.scene.edge(&mut self.recorder, index, s);
    }
    fn wants_links(&self) -> bool {
        true
    }
    fn link(&mut self, index: usize, s: &LinkSample<'_>) {
        self.scene.link(&mut self.recorder, index, s);
    }
    fn finish(&mut self) -> Result<(), ObserverError> {
        Ok(self.finish_file()?)
    }
}
