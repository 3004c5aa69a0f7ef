//! A blocking NATS connection (see the crate docs).
//!
//! - [`Bus::connect`] fails at once when no server answers (no retry before the first
//!   connection); afterwards `async-nats` reconnects by itself, and disconnections are logged.
//! - [`Bus::subscribe`] merges the subscriptions of several subjects into one [`Inbox`]; the
//!   messages of one subject arrive in the order the server delivered them (core NATS: the
//!   order of one publisher's publishes).
//! - Core NATS is at most once: a message published while nobody subscribes is dropped by the
//!   server, and a message the client cannot queue (its subscription holds
//!   [`SUBSCRIPTION_CAPACITY`] messages not yet received, or the capacity given to
//!   [`Bus::connect_with_capacity`]) is dropped by the client, which
//!   reports it as a *slow consumer* event: [`Bus::slow_consumer_events`] counts them.

use bytes::Bytes;
use futures_util::stream::{SelectAll, StreamExt};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Messages a subscription holds for its receiver before the client drops new ones.
pub const SUBSCRIPTION_CAPACITY: usize = 1 << 16;
/// Longest wait of [`Bus::flush`] for the server's answer.
pub const FLUSH_WITHIN: Duration = Duration::from_secs(5);

/// What can go wrong on the bus; each names what was being done.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("cannot start the NATS client's runtime: {0}")]
    Runtime(std::io::Error),
    #[error("cannot connect to NATS at {url}: {message} (is nats-server running there?)")]
    Connect { url: String, message: String },
    #[error("cannot subscribe to {subject}: {message}")]
    Subscribe { subject: String, message: String },
    #[error("cannot publish to {subject}: {message}")]
    Publish { subject: String, message: String },
    #[error("cannot flush to the NATS server: {0}")]
    Flush(String),
    #[error("the NATS connection closed")]
    Closed,
}

/// Connection events counted for the summary.
#[derive(Debug, Default)]
struct Events {
    slow_consumer: AtomicU64,
    disconnects: AtomicU64,
}

/// A blocking NATS connection (see the module docs).
pub struct Bus {
    rt: tokio::runtime::Runtime,
    client: async_nats::Client,
    events: Arc<Events>,
}

/// The merged subscriptions of [`Bus::subscribe`].
pub struct Inbox {
    subs: SelectAll<async_nats::Subscriber>,
}

/// A received message.
#[derive(Debug, Clone)]
pub struct Message(async_nats::Message);

impl Message {
    /// The subject it was published to.
    pub fn subject(&self) -> &str {
        &self.0.subject
    }

    /// Its payload.
    pub fn payload(&self) -> &[u8] {
        &self.0.payload
    }
}

impl Bus {
    /// Connects to the server at `url` (`nats://host:port`, or `host:port`).
    pub fn connect(url: &str) -> Result<Bus, BusError> {
        Bus::connect_with_capacity(url, SUBSCRIPTION_CAPACITY)
    }

    /// [`Bus::connect`] whose subscriptions each hold up to `capacity` messages not yet received.
    pub fn connect_with_capacity(url: &str, capacity: usize) -> Result<Bus, BusError> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("nats-io")
            .enable_all()
            .build()
            .map_err(BusError::Runtime)?;
        let events = Arc::new(Events::default());
        let seen = events.clone();
        let options = async_nats::ConnectOptions::new()
            .subscription_capacity(capacity)
            .event_callback(move |event| {
                let seen = seen.clone();
                async move {
                    match event {
                        async_nats::Event::SlowConsumer(_) => {
                            if seen.slow_consumer.fetch_add(1, Ordering::Relaxed) == 0 {
                                tracing::warn!("NATS: a subscription overflowed: messages dropped");
                            }
                        }
                        async_nats::Event::Disconnected => {
                            seen.disconnects.fetch_add(1, Ordering::Relaxed);
                            tracing::warn!("NATS: disconnected, reconnecting");
                        }
                        async_nats::Event::Connected => {}
                        other => tracing::warn!("NATS: {other}"),
                    }
                }
            });
        let client = rt
            .block_on(options.connect(url))
            .map_err(|e| BusError::Connect {
                url: url.to_string(),
                message: e.to_string(),
            })?;
        Ok(Bus { rt, client, events })
    }

    /// One inbox for all of `subjects`; the server knows of the subscriptions when this returns.
    pub fn subscribe(&self, subjects: &[String]) -> Result<Inbox, BusError> {
        let mut subs = SelectAll::new();
        for subject in subjects {
            let sub = self
                .rt
                .block_on(self.client.subscribe(subject.clone()))
                .map_err(|e| BusError::Subscribe {
                    subject: subject.clone(),
                    message: e.to_string(),
                })?;
            subs.push(sub);
        }
        self.flush()?;
        Ok(Inbox { subs })
    }

    /// The next message: at once if one is there, else waiting at most `wait`; `None` when none
    /// came in time.
    pub fn recv(&self, inbox: &mut Inbox, wait: Duration) -> Result<Option<Message>, BusError> {
        // The timer is made inside the runtime (its timer driver is the runtime's).
        let next = self
            .rt
            .block_on(async { tokio::time::timeout(wait, inbox.subs.next()).await });
        match next {
            Ok(Some(m)) => Ok(Some(Message(m))),
            Ok(None) => Err(BusError::Closed),
            Err(_) => Ok(None),
        }
    }

    /// The next message if one has arrived, without waiting.
    pub fn try_recv(&self, inbox: &mut Inbox) -> Result<Option<Message>, BusError> {
        match futures_util::FutureExt::now_or_never(inbox.subs.next()) {
            Some(Some(m)) => Ok(Some(Message(m))),
            Some(None) => Err(BusError::Closed),
            None => Ok(None),
        }
    }

    /// Queues `payload` for `subject` (sent by the connection as soon as it can).
    pub fn publish(&self, subject: &str, payload: Vec<u8>) -> Result<(), BusError> {
        self.rt
            .block_on(
                self.client
                    .publish(subject.to_string(), Bytes::from(payload)),
            )
            .map_err(|e| BusError::Publish {
                subject: subject.to_string(),
                message: e.to_string(),
            })
    }

    /// Waits until everything published so far has reached the server: an error at once when
    /// the client is not connected, or after [`FLUSH_WITHIN`] without the server's answer.
    pub fn flush(&self) -> Result<(), BusError> {
        if self.client.connection_state() != async_nats::connection::State::Connected {
            return Err(BusError::Flush("not connected".into()));
        }
        let flushed = self
            .rt
            .block_on(async { tokio::time::timeout(FLUSH_WITHIN, self.client.flush()).await });
        match flushed {
            Ok(r) => r.map_err(|e| BusError::Flush(e.to_string())),
            Err(_) => Err(BusError::Flush(format!(
                "no answer from the server within {FLUSH_WITHIN:?}"
            ))),
        }
    }

    /// Slow-consumer events so far: each is at least one message dropped by this client.
    pub fn slow_consumer_events(&self) -> u64 {
        self.events.slow_consumer.load(Ordering::Relaxed)
    }

    /// Disconnections from the server so far.
    pub fn disconnects(&self) -> u64 {
        self.events.disconnects.load(Ordering::Relaxed)
    }
}
