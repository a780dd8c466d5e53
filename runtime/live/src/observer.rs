//! [`LiveObserver`]: the run's side of the live view. It copies the decimated steps and queues
//! them with `try_send`: it never waits, a full queue drops and counts.

use super::capture::Capture;
use super::events::SampleEvents;
use super::frame::{Event, TimingFrame};
use super::publish::Msg;
use super::server::Counters;
use coop_engine::observe::{
    AgentSample, EdgeSample, LinkSample, ObserverError, RunMeta, RunObserver,
};
use std::sync::atomic::Ordering;
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::Arc;

/// Feeds a [`super::LiveServer`]; made by [`super::LiveServer::observer`].
pub struct LiveObserver {
    capture: Capture,
    tx: SyncSender<Msg>,
    counters: Arc<Counters>,
    events: SampleEvents,
}

impl LiveObserver {
    pub(crate) fn new(
        capture: Capture,
        tx: SyncSender<Msg>,
        counters: Arc<Counters>,
        names: Vec<String>,
    ) -> Self {
        Self {
            capture,
            tx,
            counters,
            events: SampleEvents::new(names),
        }
    }

    /// Queues an event for `/log` (dropped and counted when the queue is full).
    pub fn event(&mut self, event: Event) {
        match self.tx.try_send(Msg::Event(event)) {
            Ok(()) | Err(TrySendError::Disconnected(_)) => {}
            Err(TrySendError::Full(_)) => {
                self.counters.events_dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Agent `index`'s process timing at step time `t_s` (`coop run`).
    pub fn timing(&mut self, index: usize, t_s: f64, timing: &TimingFrame) {
        self.capture.timing(index, t_s, timing);
        self.send_done();
    }

    /// Queues the step completed last, if it was kept.
    fn send_done(&mut self) {
        let Some(frame) = self.capture.take() else {
            return;
        };
        match self.tx.try_send(Msg::Frame(Box::new(frame.clone()))) {
            Ok(()) => {
                self.counters.frames_queued.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Full(_)) => {
                self.counters.frames_dropped.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    }
}

impl RunObserver for LiveObserver {
    fn start(&mut self, meta: &RunMeta) -> Result<(), ObserverError> {
        let e = self.events.start(meta);
        self.event(e);
        Ok(())
    }

    fn agent(&mut self, index: usize, s: &AgentSample<'_>) {
        self.capture.agent(index, s);
        self.send_done();
        if let Some(e) = self.events.agent(index, s) {
            self.event(e);
        }
    }

    fn edge(&mut self, index: usize, s: &EdgeSample<'_>) {
        self.capture.edge(index, s);
        self.send_done();
    }

    fn wants_links(&self) -> bool {
        true
    }

    fn link(&mut self, index: usize, s: &LinkSample<'_>) {
        self.capture.link(index, s);
        self.send_done();
    }

    fn finish(&mut self) -> Result<(), ObserverError> {
        self.capture.complete();
        self.send_done();
        let dropped = self.counters.frames_dropped.load(Ordering::Relaxed);
        let e = self
            .events
            .finish(&format!("; the live view dropped {dropped} frame(s)"));
        self.event(e);
        Ok(())
    }
}
