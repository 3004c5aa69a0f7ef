//! The hub: where the demo publishes events and every client of the feed reads them.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::{broadcast, watch};

/// One Server-Sent Event: its type (`None`: the default type, `message`) and its data (one
/// line of text).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    pub kind: Option<&'static str>,
    pub data: Arc<str>,
}

impl Event {
    /// An event of the default type.
    pub fn message(data: impl Into<Arc<str>>) -> Event {
        Event {
            kind: None,
            data: data.into(),
        }
    }

    /// An event of type `kind`.
    pub fn named(kind: &'static str, data: impl Into<Arc<str>>) -> Event {
        Event {
            kind: Some(kind),
            data: data.into(),
        }
    }
}

/// What the hub has seen, for the panel and the tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HubStats {
    /// Clients connected now.
    pub clients: u64,
    /// Connections to the feed so far.
    pub connections: u64,
    /// Events lost by clients that fell behind, summed over clients.
    pub dropped: u64,
}

/// Publishes events to every client of the feed (see the crate docs).
#[derive(Debug)]
pub struct Hub {
    tx: broadcast::Sender<Event>,
    /// The latest event of each sticky type, in order of first publication.
    sticky: Mutex<Vec<Event>>,
    closed: watch::Sender<bool>,
    pub(crate) clients: AtomicU64,
    pub(crate) connections: AtomicU64,
    pub(crate) dropped: AtomicU64,
}

impl Hub {
    /// A hub whose clients may fall up to `capacity` events behind before they lose any.
    pub fn new(capacity: usize) -> Hub {
        Hub {
            tx: broadcast::Sender::new(capacity.max(1)),
            sticky: Mutex::new(Vec::new()),
            closed: watch::Sender::new(false),
            clients: AtomicU64::new(0),
            connections: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
        }
    }

    /// Sends `event` to every client connected now; never waits.
    pub fn publish(&self, event: Event) {
        // An error only means that no client is connected.
        let _ = self.tx.send(event);
    }

    /// Publishes `event` and keeps it, replacing the kept event of its type, for every client
    /// that connects later.
    pub fn publish_sticky(&self, event: Event) {
        {
            let mut sticky = self.sticky.lock().expect("sticky events lock");
            match sticky.iter_mut().find(|e| e.kind == event.kind) {
                Some(kept) => *kept = event.clone(),
                None => sticky.push(event.clone()),
            }
        }
        self.publish(event);
    }

    /// The counters so far.
    pub fn stats(&self) -> HubStats {
        HubStats {
            clients: self.clients.load(Ordering::Relaxed),
            connections: self.connections.load(Ordering::Relaxed),
            dropped: self.dropped.load(Ordering::Relaxed),
        }
    }

    /// Ends every client's feed, now and for clients that connect later.
    pub fn close(&self) {
        self.closed.send_replace(true);
    }

    /// A new client's receiver, the sticky events it gets first, and the close signal.
    pub(crate) fn subscribe(
        &self,
    ) -> (
        broadcast::Receiver<Event>,
        Vec<Event>,
        watch::Receiver<bool>,
    ) {
        // Subscribed before the sticky events are copied: none is missed between the two
        // (one published in between arrives twice, which is harmless for the latest state).
        let rx = self.tx.subscribe();
        let sticky = self.sticky.lock().expect("sticky events lock").clone();
        (rx, sticky, self.closed.subscribe())
    }
}
