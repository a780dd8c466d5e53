//! [`LiveServer`]: the Foxglove WebSocket server, its channels and its publisher thread.

use super::capture::{Capture, Decimation};
use super::layout::Layout;
use super::observer::LiveObserver;
use super::publish::{Channels, Msg};
use super::LiveError;
use foxglove::{Context, WebSocketServer, WebSocketServerHandle};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// The default address: Foxglove's own default port, on this machine only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// How much the live view shows and buffers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveOptions {
    /// Shown steps per second of wall time (Hz): every channel and the scene.
    pub rate_hz: f64,
    /// Frames and events queued for the publisher thread; beyond it they are dropped.
    pub queue: usize,
    /// Messages the server buffers per client; beyond it its oldest are dropped.
    pub client_backlog: usize,
    /// How long the server stays up after the run so clients get its last messages.
    pub linger: Duration,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            rate_hz: 30.0,
            queue: 64,
            client_backlog: 512,
            linger: Duration::from_millis(300),
        }
    }
}

/// What the live view did (see [`LiveServer::stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LiveStats {
    /// Frames handed to the publisher, and those dropped because its queue was full.
    pub frames_queued: u64,
    pub frames_dropped: u64,
    /// Events dropped because the queue was full.
    pub events_dropped: u64,
    /// Clients connected now.
    pub clients: usize,
}

/// The queue's counters, shared by the observers and the server.
#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub frames_queued: AtomicU64,
    pub frames_dropped: AtomicU64,
    pub events_dropped: AtomicU64,
}

/// A running live view.
pub struct LiveServer {
    /// The channels' context: the server holds it weakly, so it lives here.
    _context: Arc<Context>,
    addr: SocketAddr,
    handle: Option<WebSocketServerHandle>,
    tx: SyncSender<Msg>,
    thread: Option<JoinHandle<()>>,
    counters: Arc<Counters>,
    layout: Layout,
    options: LiveOptions,
}

/// `PORT` or `IP:PORT`; a bare port is on 127.0.0.1.
pub fn parse_addr(text: &str) -> Result<SocketAddr, LiveError> {
    if let Ok(port) = text.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    text.parse().map_err(|_| {
        LiveError::BadOptions(format!(
            "{text:?} is not an address: give PORT or IP:PORT (e.g. {DEFAULT_ADDR})"
        ))
    })
}

impl LiveServer {
    /// Serves `layout`'s channels (and `/timing/<agent>` when `timing`) on `addr` (port 0: any
    /// free port, see [`LiveServer::local_addr`]).
    pub fn start(
        addr: SocketAddr,
        layout: Layout,
        timing: bool,
        options: LiveOptions,
    ) -> Result<Self, LiveError> {
        if !(options.rate_hz.is_finite() && options.rate_hz > 0.0 && options.rate_hz <= 1000.0) {
            return Err(LiveError::BadOptions(format!(
                "rate {} Hz: more than 0 and at most 1000",
                options.rate_hz
            )));
        }
        let ctx = Context::new();
        let epoch_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let mut channels = Channels::new(&ctx, &layout, timing, epoch_ns)?;
        let handle = WebSocketServer::new()
            .name(format!("coop {}", layout.scenario))
            .bind(addr.ip().to_string(), addr.port())
            .context(&ctx)
            .message_backlog_size(options.client_backlog.max(1))
            .start_blocking()
            .map_err(|source| LiveError::Bind { addr, source })?;
        let local = SocketAddr::new(addr.ip(), handle.port());
        let (tx, rx) = sync_channel::<Msg>(options.queue.max(1));
        let thread = std::thread::Builder::new()
            .name("coop-live".into())
            .spawn(move || {
                while let Ok(msg) = rx.recv() {
                    match msg {
                        Msg::Frame(f) => channels.frame(&f),
                        Msg::Event(e) => channels.event(&e),
                        Msg::Stop => break,
                    }
                }
            })
            .map_err(LiveError::Thread)?;
        Ok(Self {
            _context: ctx,
            addr: local,
            handle: Some(handle),
            tx,
            thread: Some(thread),
            counters: Arc::new(Counters::default()),
            layout,
            options,
        })
    }

    /// The address it serves on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The URL a Foxglove client opens.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// An observer feeding this server.
    pub fn observer(&self) -> LiveObserver {
        let n = self.layout.agents.len();
        LiveObserver::new(
            Capture::new(
                n,
                self.layout.edges.len(),
                Decimation::Wall(Duration::from_secs_f64(1.0 / self.options.rate_hz)),
            ),
            self.tx.clone(),
            self.counters.clone(),
            self.layout.agents.iter().map(|a| a.name.clone()).collect(),
        )
    }

    pub fn stats(&self) -> LiveStats {
        LiveStats {
            frames_queued: self.counters.frames_queued.load(Ordering::Relaxed),
            frames_dropped: self.counters.frames_dropped.load(Ordering::Relaxed),
            events_dropped: self.counters.events_dropped.load(Ordering::Relaxed),
            clients: self.handle.as_ref().map_or(0, |h| h.client_count()),
        }
    }

    /// Publishes what is queued, lets connected clients receive it (for
    /// [`LiveOptions::linger`]), and stops the server.
    pub fn finish(mut self) -> LiveStats {
        self.shut_down();
        self.stats()
    }

    fn shut_down(&mut self) {
        let Some(thread) = self.thread.take() else {
            return;
        };
        // A blocking send: the queue drains (the publisher never waits on a client).
        let _ = self.tx.send(Msg::Stop);
        let _ = thread.join();
        if let Some(h) = self.handle.take() {
            if h.client_count() > 0 {
                std::thread::sleep(self.options.linger);
            }
            // Dropping the shutdown handle closes every client at once.
            drop(h.stop());
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shut_down();
    }
}
