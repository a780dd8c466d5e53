//! The publisher thread: turns frames and events into messages on the server's channels. It is
//! the only thread that encodes or touches the foxglove server; the run's thread only queues.

use super::frame::{Event, Frame};
use super::json;
use super::layout::Layout;
use super::scene::{timestamp, SceneBuilder};
use super::topics;
use super::LiveError;
use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use foxglove::{Channel, ChannelBuilder, Context, PartialMetadata, RawChannel, Schema};
use std::sync::Arc;

/// What the run's thread queues for the publisher.
#[derive(Debug)]
pub enum Msg {
    Frame(Box<Frame>),
    Event(Event),
    Stop,
}

/// Every channel of the live view.
pub struct Channels {
    agents: Vec<Arc<RawChannel>>,
    edges: Vec<Arc<RawChannel>>,
    links: Vec<Arc<RawChannel>>,
    /// Empty unless the run has agent processes (`coop run`).
    timing: Vec<Arc<RawChannel>>,
    scene: Channel<SceneUpdate>,
    tf: Channel<FrameTransforms>,
    log: Channel<Log>,
    builder: SceneBuilder,
    /// Wall time of the run's t = 0 (ns since the Unix epoch): the live view's log times.
    epoch_ns: u64,
    buf: Vec<u8>,
}

fn json_channel(
    ctx: &Arc<Context>,
    topic: String,
    schema_name: &str,
    schema: &'static str,
) -> Result<Arc<RawChannel>, LiveError> {
    ChannelBuilder::new(topic.clone())
        .context(ctx)
        .message_encoding("json")
        .schema(Schema::new(schema_name, "jsonschema", schema.as_bytes()))
        .build_raw()
        .map_err(|source| LiveError::Channel { topic, source })
}

impl Channels {
    /// Creates the channels of `layout` in `ctx` (with `/timing/<agent>` when `timing`).
    pub fn new(
        ctx: &Arc<Context>,
        layout: &Layout,
        timing: bool,
        epoch_ns: u64,
    ) -> Result<Self, LiveError> {
        let name = |i: usize| layout.agents[i].name.as_str();
        let agents = (0..layout.agents.len())
            .map(|i| {
                json_channel(
                    ctx,
                    topics::agent(name(i)),
                    topics::AGENT_SCHEMA_NAME,
                    topics::AGENT_SCHEMA,
                )
            })
            .collect::<Result<_, _>>()?;
        let edges = layout
            .edges
            .iter()
            .map(|&(a, b)| {
                json_channel(
                    ctx,
                    topics::edge(name(a), name(b)),
                    topics::EDGE_SCHEMA_NAME,
                    topics::EDGE_SCHEMA,
                )
            })
            .collect::<Result<_, _>>()?;
        let links = (0..2 * layout.edges.len())
            .map(|l| {
                let (from, to) = layout.link(l);
                json_channel(
                    ctx,
                    topics::link(name(from), name(to)),
                    topics::LINK_SCHEMA_NAME,
                    topics::LINK_SCHEMA,
                )
            })
            .collect::<Result<_, _>>()?;
        let timing = match timing {
            true => (0..layout.agents.len())
                .map(|i| {
                    json_channel(
                        ctx,
                        topics::timing(name(i)),
                        topics::TIMING_SCHEMA_NAME,
                        topics::TIMING_SCHEMA,
                    )
                })
                .collect::<Result<_, _>>()?,
            false => Vec::new(),
        };
        Ok(Self {
            agents,
            edges,
            links,
            timing,
            scene: ChannelBuilder::new(topics::SCENE).context(ctx).build(),
            tf: ChannelBuilder::new(topics::TF).context(ctx).build(),
            log: ChannelBuilder::new(topics::LOG).context(ctx).build(),
            builder: SceneBuilder::new(layout.clone()),
            epoch_ns,
            buf: Vec::with_capacity(1024),
        })
    }

    /// Publishes one frame on every channel a client listens to.
    pub fn frame(&mut self, f: &Frame) {
        let ts = timestamp(f.t_s, self.epoch_ns);
        let meta = PartialMetadata {
            log_time: Some(ts.total_nanos()),
        };
        let buf = &mut self.buf;
        let t = f.t_s;
        publish_json(
            buf,
            meta,
            &self.agents,
            &f.agents,
            |a| a.present,
            |b, a| json::agent(b, t, a),
        );
        publish_json(
            buf,
            meta,
            &self.edges,
            &f.edges,
            |e| e.present,
            |b, e| json::edge(b, t, e),
        );
        publish_json(
            buf,
            meta,
            &self.links,
            &f.links,
            |l| l.present,
            |b, l| json::link(b, t, l),
        );
        publish_json(
            buf,
            meta,
            &self.timing,
            &f.timing,
            |x| x.present,
            |b, x| json::timing(b, t, x),
        );
        if self.scene.has_sinks() {
            self.scene
                .log_with_time(&self.builder.scene(f, ts), ts.total_nanos());
        }
        if self.tf.has_sinks() {
            self.tf
                .log_with_time(&self.builder.transforms(f, ts), ts.total_nanos());
        }
    }

    pub fn event(&mut self, e: &Event) {
        let ts = timestamp(e.t_s, self.epoch_ns);
        self.log
            .log_with_time(&SceneBuilder::log(e, ts), ts.total_nanos());
    }
}

/// Encodes each present item into `buf` and logs it on its channel, where a client listens.
fn publish_json<T>(
    buf: &mut Vec<u8>,
    meta: PartialMetadata,
    channels: &[Arc<RawChannel>],
    items: &[T],
    present: impl Fn(&T) -> bool,
    encode: impl Fn(&mut Vec<u8>, &T),
) {
    for (ch, item) in channels.iter().zip(items) {
        if present(item) && ch.has_sinks() {
            encode(buf, item);
            ch.log_with_meta(buf, meta);
        }
    }
}
