//! The feed: the [`Hub`]'s events made from a stream (the module docs of [`crate::live`] list
//! them). Two views of one stream share it: [`Feed::writer`], the stream's destination, gets
//! the update lines as they are written and publishes each unchanged; [`Feed::watch`] (replays)
//! gets every state and publishes the road, the lane changes and each frame's positions. Both
//! publish the panel's figures every [`super::panel::INTERVAL`].

use super::baselines::{Baseline, Baselines};
use super::decision;
use super::panel::Panel;
use super::road::Road;
use crate::pipeline::stream::{Progress, Watch};
use crate::stream::StreamSummary;
use crate::stream::sink::Dest;
use serde::{Deserialize, Serialize};
use spikelane_datasets::lanechange::LaneChange;
use spikelane_datasets::replay::ReplayFrame;
use spikelane_datasets::track::Trajectory;
use spikelane_datasets::{Label, N_CLASSES};
use spikelane_models::metrics::argmax;
use spikelane_serve::{Event, Hub};
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, MutexGuard};

/// The events of one stream (see the module docs).
#[derive(Debug)]
pub struct Feed {
    hub: Arc<Hub>,
    state: Mutex<State>,
}

#[derive(Debug)]
struct State {
    panel: Panel,
    /// Frames per second of the recording being replayed (`None`: no replay).
    rate: Option<f64>,
    /// The latest label and alarm of the vehicles of the last frame and those updated since
    /// (replays), by name.
    labels: HashMap<String, (Label, Option<Label>)>,
    /// The frame whose positions are being collected.
    frame: Option<FrameEvent>,
    /// Vehicles of the last frame published.
    vehicles: usize,
    /// The end of a line not yet complete.
    partial: Vec<u8>,
    /// The ESN's and LSTM's windows (replays).
    baselines: Option<Baselines>,
}

/// The `frame` event: `[name, lon, lat, label, alarm]` per vehicle (label and alarm `null`
/// before its first update).
#[derive(Debug, Serialize)]
struct FrameEvent {
    frame: i64,
    t: f64,
    vehicles: Vec<Placed>,
}

/// A vehicle at a frame: name, longitudinal and lateral position (m), label, alarm.
type Placed = (String, f64, f64, Option<&'static str>, Option<&'static str>);

/// The fields of an update record the feed reads.
#[derive(Deserialize)]
struct Record {
    vehicle: String,
    p: [f32; N_CLASSES],
    /// The stream's decision (the model's alarm policy, or the argmax).
    label: String,
    ops: Ops,
    energy_pj: HashMap<String, f64>,
}

#[derive(Deserialize)]
struct Ops {
    macs: u64,
    acs: u64,
}

/// The `truth` event: every lane change of the recording.
#[derive(Serialize)]
struct Truth<'a> {
    changes: Vec<TruthChange<'a>>,
}

#[derive(Serialize)]
struct TruthChange<'a> {
    vehicle: &'a str,
    direction: &'static str,
    t_s: f64,
    t_c: f64,
}

impl Feed {
    /// A feed publishing to `hub`, with `panel`'s figures and the curves of `baselines` (over
    /// steps of `step_s`).
    pub fn new(hub: Arc<Hub>, panel: Panel, baselines: Vec<Baseline>, step_s: f64) -> Arc<Feed> {
        let baselines = (!baselines.is_empty()).then(|| Baselines::new(baselines, step_s, 1.0));
        Arc::new(Feed {
            hub,
            state: Mutex::new(State {
                panel,
                rate: None,
                labels: HashMap::new(),
                frame: None,
                vehicles: 0,
                partial: Vec::new(),
                baselines,
            }),
        })
    }

    /// The stream's destination: each line written is published as an update event.
    pub fn writer(self: &Arc<Self>) -> Dest {
        Box::new(Writer(self.clone()))
    }

    /// The replay's watch.
    pub fn watch(self: &Arc<Self>) -> FeedWatch {
        FeedWatch(self.clone())
    }

    /// The stream ended with `summary`: the last frame and figures (latency and false alarms
    /// the summary's, over the whole stream), then the `end` event.
    pub fn finish(&self, summary: &StreamSummary) -> anyhow::Result<()> {
        let mut s = self.lock();
        self.publish_frame(&mut s);
        s.panel.latency_p99_ns = Some(summary.latency.p99_ns);
        s.panel.false_alarms = summary.ground_truth.as_ref().map(|g| g.false_alarms);
        self.publish_stats(&mut s)?;
        self.hub
            .publish_sticky(Event::named("end", serde_json::to_string(summary)?));
        Ok(())
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().expect("feed state lock")
    }

    /// Publishes the frame collected; only the labels of its vehicles are kept.
    fn publish_frame(&self, s: &mut State) {
        let Some(frame) = s.frame.take() else {
            return;
        };
        s.vehicles = frame.vehicles.len();
        let names: HashSet<&str> = frame.vehicles.iter().map(|v| v.0.as_str()).collect();
        s.labels.retain(|name, _| names.contains(name.as_str()));
        let json = serde_json::to_string(&frame).expect("plain data serialises");
        self.hub.publish(Event::named("frame", json));
    }

    fn publish_stats(&self, s: &mut State) -> anyhow::Result<()> {
        let figures = s.panel.figures(s.vehicles, self.hub.stats());
        self.hub
            .publish_sticky(Event::named("stats", serde_json::to_string(&figures)?));
        Ok(())
    }

    /// Publishes a complete update line and reads what the page shows of it.
    fn line(&self, s: &mut State, line: &[u8]) -> anyhow::Result<()> {
        let text = std::str::from_utf8(line)?;
        self.hub.publish(Event::message(text));
        let r: Record = serde_json::from_str(text)?;
        let energy = r
            .energy_pj
            .get(s.panel.preset())
            .copied()
            .unwrap_or(f64::NAN);
        s.panel.record(r.ops.macs + r.ops.acs, energy);
        if s.rate.is_some() {
            let label = Label::ALL[argmax(&r.p)];
            s.labels
                .insert(r.vehicle, (label, decision::alarm(&r.label)));
        }
        Ok(())
    }
}

/// [`Feed::writer`].
struct Writer(Arc<Feed>);

impl std::io::Write for Writer {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let feed = &self.0;
        let mut s = feed.lock();
        s.partial.extend_from_slice(buf);
        let pending = std::mem::take(&mut s.partial);
        let mut rest = &pending[..];
        while let Some(i) = memchr::memchr(b'\n', rest) {
            feed.line(&mut s, &rest[..i])
                .map_err(std::io::Error::other)?;
            rest = &rest[i + 1..];
        }
        s.partial = rest.to_vec();
        if s.panel.due() {
            feed.publish_stats(&mut s).map_err(std::io::Error::other)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// [`Feed::watch`]: what a replay tells the feed.
pub struct FeedWatch(Arc<Feed>);

impl Watch for FeedWatch {
    fn recording(&mut self, trajectories: &[Trajectory], changes: &[Vec<LaneChange>], rate: f64) {
        let feed = &self.0;
        let mut s = feed.lock();
        s.rate = Some(rate);
        s.labels.clear();
        s.frame = None;
        if let Some(b) = s.baselines.as_mut() {
            b.restart(rate);
        }
        let truth = Truth {
            changes: changes
                .iter()
                .flatten()
                .map(|c| TruthChange {
                    vehicle: &c.vehicle,
                    direction: c.direction.name(),
                    t_s: c.start_frame as f64 / rate,
                    t_c: c.cross_frame as f64 / rate,
                })
                .collect(),
        };
        let events = [
            ("road", serde_json::to_string(&Road::of(trajectories))),
            ("truth", serde_json::to_string(&truth)),
        ];
        for (kind, json) in events {
            feed.hub
                .publish_sticky(Event::named(kind, json.expect("plain data serialises")));
        }
    }

    fn state(&mut self, f: &ReplayFrame<'_>, progress: &Progress<'_>) {
        let feed = &self.0;
        let mut s = feed.lock();
        let rate = s.rate.unwrap_or(1.0);
        if s.frame.as_ref().is_some_and(|e| e.frame != f.frame) {
            feed.publish_frame(&mut s);
        }
        let name = &f.trajectory.vehicle;
        let (label, alarm) = match s.labels.get(name) {
            Some(&(l, a)) => (Some(l.name()), a.map(Label::name)),
            None => (None, None),
        };
        let frame = s.frame.get_or_insert_with(|| FrameEvent {
            frame: f.frame,
            t: f.frame as f64 / rate,
            vehicles: Vec::new(),
        });
        if let Some(lon) = f.state.lon {
            frame
                .vehicles
                .push((name.clone(), lon, f.state.lat, label, alarm));
        }
        if let Some(b) = s.baselines.as_mut() {
            let last = f.index + 1 == f.trajectory.frames.len();
            let kinds = b.kinds();
            for w in b.state(name, &f.state, last) {
                let mut event = serde_json::Map::new();
                event.insert("vehicle".into(), name.as_str().into());
                event.insert("frame".into(), w.frame.into());
                event.insert("t".into(), w.t.into());
                for (kind, p) in kinds.iter().zip(&w.probs) {
                    event.insert((*kind).into(), serde_json::json!(p));
                }
                let json = serde_json::Value::Object(event).to_string();
                feed.hub.publish(Event::named("baselines", json));
            }
        }
        if s.panel.due() {
            // No latency before the first update.
            s.panel.latency_p99_ns = Some(progress.latency.summary().p99_ns).filter(|&ns| ns > 0);
            s.panel.false_alarms = Some(progress.false_alarms());
            // The figures are plain numbers: serialising them cannot fail.
            let _ = feed.publish_stats(&mut s);
        }
    }
}
