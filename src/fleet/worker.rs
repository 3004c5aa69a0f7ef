//! `spikelane stream --nats URL --worker K/N`: a streamer on a share of the partitions.
//!
//! **In.** The worker subscribes to the subjects of its partitions
//! ([`super::partition::Share`]) and reads each message's payload as the stdin schema's JSON
//! lines ([`crate::stream::source`]): one state per message, or a batch of `\n`-separated
//! states. A malformed line is counted and skipped (the first 20 logged with the subject and the
//! line's number among the states this worker received), or stops the worker with `strict`. A
//! state whose vehicle does not hash to the message's partition is *misrouted*: counted and
//! skipped, because running it would split that vehicle's state between two workers (its
//! producer partitions differently; see [`super::partition`]).
//!
//! **Out.** The update records of one input message, the same JSON lines as stdout
//! ([`crate::stream::record`], each ending in `\n`), are published as one message to the output
//! subject as soon as they are computed; a message that gives no update publishes nothing.
//! One thread runs the streamers (scale out with more workers, each owning fewer partitions);
//! the NATS client's I/O runs on a thread of its own.
//!
//! **One streamer per partition.** Each partition the worker receives gets a streamer of its
//! own, with its own vehicle table and stream clock (the newest frame of that partition, which
//! eviction is measured against), because NATS keeps the order of a subject's messages but not
//! the order between subjects: a clock shared by all of a worker's partitions would run ahead of
//! a partition whose messages were merged in late and evict its vehicles. A partition is thus
//! the unit that moves between workers, state and clock together (like the sharded stdin path,
//! whose threads each keep their own clock).
//!
//! **Takeover.** Core NATS keeps nothing: a worker that stops loses its vehicles' engine state,
//! and states published to its partitions while no worker subscribes to them are dropped by the
//! server. A worker started on the same partitions (`--worker K/N` again, or `--partitions`)
//! takes them over from the next message on; it starts every vehicle afresh, so a vehicle's
//! first update there comes with its 12th model step (and, for raw observations, once the
//! differentiator is warm), exactly as in a stream that began there. See `README.md`,
//! "Streaming over NATS", for what is lost.
//!
//! A stop request ([`Stop`]) ends the loop within [`POLL`]: the message in hand is run and its
//! updates published and flushed (at most [`spikelane_fleet::bus::FLUSH_WITHIN`]; with the
//! server out of reach the worker says so and stops all the same); messages the client had
//! queued but not yet handed over are dropped with the connection, as they would be on any stop
//! (the takeover above).

use super::partition::{Share, partition_of, partition_of_subject};
use crate::stream::record::RecordWriter;
use crate::stream::signal::Stop;
use crate::stream::source::{LineError, StateInput, parse_bytes};
use crate::stream::{Latency, StreamCounts, Streamer, Update};
use anyhow::bail;
use serde::Serialize;
use spikelane_fleet::{Bus, Message};
use std::time::Duration;

/// Longest wait for a message before the stop request is looked at again.
pub const POLL: Duration = Duration::from_millis(50);
/// Bad lines logged one by one (the rest are counted).
const WARN_LINES: u64 = 20;

/// Where a worker reads and writes.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    pub url: String,
    pub subject_in: String,
    pub subject_out: String,
    pub share: Share,
    pub frame_rate: f64,
    pub strict: bool,
}

/// What a worker's transport counted (the `nats` part of the summary).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct NatsCounts {
    /// The input subjects' prefix (`<prefix>.<p>`), the output subject, and the partitions
    /// owned out of how many.
    pub subject_in: String,
    pub subject_out: String,
    pub partitions: Vec<u32>,
    pub partition_count: u32,
    pub messages_in: u64,
    pub messages_out: u64,
    /// States whose vehicle hashes to another partition than their subject's (skipped).
    pub misrouted: u64,
    /// Times the client dropped incoming messages because the worker fell behind.
    pub slow_consumer_events: u64,
    pub disconnects: u64,
}

/// What a worker counted when it stopped.
pub struct Served {
    /// Of all its partitions' streamers (peaks added up).
    pub counts: StreamCounts,
    pub latency: Latency,
    pub malformed: u64,
    pub nats: NatsCounts,
}

/// Runs the worker until `stop` (see the module docs); `make` gives each partition its
/// streamer; `ready` is called once the server knows of the subscriptions.
pub fn serve(
    cfg: &WorkerConfig,
    make: &dyn Fn() -> Streamer<String>,
    rec: &mut RecordWriter,
    stop: &Stop,
    ready: impl FnOnce(&[String]),
) -> anyhow::Result<Served> {
    let bus = Bus::connect(&cfg.url)?;
    let subjects = cfg.share.subjects(&cfg.subject_in);
    let mut inbox = bus.subscribe(&subjects)?;
    ready(&subjects);
    let mut w = Worker {
        cfg,
        make,
        streamers: (0..cfg.share.count).map(|_| None).collect(),
        rec,
        line: 0,
        malformed: 0,
        warned: 0,
        nats: NatsCounts {
            subject_in: cfg.subject_in.clone(),
            subject_out: cfg.subject_out.clone(),
            partitions: cfg.share.owned.clone(),
            partition_count: cfg.share.count,
            ..NatsCounts::default()
        },
    };
    let mut out = Vec::new();
    while stop.signal().is_none() {
        let msg = match bus.try_recv(&mut inbox)? {
            Some(m) => m,
            None => match bus.recv(&mut inbox, POLL)? {
                Some(m) => m,
                None => continue,
            },
        };
        w.nats.messages_in += 1;
        let ran = w.run(&msg, &mut out);
        // With `strict`, the updates of the lines before the bad one are still published.
        if !out.is_empty() {
            bus.publish(&cfg.subject_out, std::mem::take(&mut out))?;
            w.nats.messages_out += 1;
        }
        if let Err(e) = ran {
            flush_at_stop(&bus);
            return Err(e);
        }
    }
    flush_at_stop(&bus);
    w.nats.slow_consumer_events = bus.slow_consumer_events();
    w.nats.disconnects = bus.disconnects();
    let mut counts = StreamCounts::default();
    let mut latency = Latency::new();
    for s in w.streamers.iter().flatten() {
        counts.add_shard(&s.counts());
        latency.add(s.latency());
    }
    Ok(Served {
        counts,
        latency,
        malformed: w.malformed,
        nats: w.nats,
    })
}

/// Flushes what was published before the worker stops; a server out of reach is logged, not
/// fatal (the summary still follows).
fn flush_at_stop(bus: &Bus) {
    if let Err(e) = bus.flush() {
        tracing::warn!("{e}: updates published since the server was last reached may be lost");
    }
}

/// The partitions' streamers and the counting of the states received.
struct Worker<'a> {
    cfg: &'a WorkerConfig,
    make: &'a dyn Fn() -> Streamer<String>,
    /// By partition, made on the partition's first message.
    streamers: Vec<Option<Streamer<String>>>,
    rec: &'a mut RecordWriter,
    /// Lines received so far (errors name a line by this number).
    line: u64,
    malformed: u64,
    warned: u64,
    nats: NatsCounts,
}

impl Worker<'_> {
    /// Runs the lines of `msg`, appending their update lines to `out`.
    fn run(&mut self, msg: &Message, out: &mut Vec<u8>) -> anyhow::Result<()> {
        let (cfg, subject) = (self.cfg, msg.subject());
        let Some(p) = partition_of_subject(&cfg.subject_in, subject) else {
            bail!("received a message on {subject}, not a partition subject");
        };
        let make = self.make;
        let s = self.streamers[p as usize].get_or_insert_with(make);
        for line in msg.payload().split(|&b| b == b'\n') {
            self.line += 1;
            let state = match parse_bytes(line, self.line, cfg.frame_rate) {
                Ok(Some(state)) => state,
                Ok(None) => continue,
                Err(e) if cfg.strict => bail!("{subject} {e}"),
                Err(e) => {
                    self.malformed += 1;
                    warn(&mut self.warned, subject, &e);
                    continue;
                }
            };
            let name = state.vehicle.as_str();
            let home = partition_of(name, cfg.share.count);
            if home != p {
                let e = LineError {
                    line: self.line,
                    message: format!(
                        "vehicle {name:?} belongs to partition {home} of {}, not {p}",
                        cfg.share.count
                    ),
                };
                if cfg.strict {
                    bail!("{subject} {e}");
                }
                self.nats.misrouted += 1;
                warn(&mut self.warned, subject, &e);
                continue;
            }
            let rec = &mut *self.rec;
            let emit = |u: Update<'_, str>| rec.write(out, name, &u);
            match &state.input {
                StateInput::Features(f) => s.push_state(name, f, emit),
                StateInput::Raw(o) => s.push_observation(name, o, emit),
            }
        }
        Ok(())
    }
}

/// Logs the first [`WARN_LINES`] bad states; `warned` counts them.
fn warn(warned: &mut u64, subject: &str, e: &LineError) {
    *warned += 1;
    if *warned <= WARN_LINES {
        tracing::warn!("{subject} {e} (skipped)");
    } else if *warned == WARN_LINES + 1 {
        tracing::warn!("more bad states: counted, not shown");
    }
}
