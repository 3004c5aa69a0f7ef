//! The stream stage: a trained SNN run on vehicle states as they arrive ([`crate::stream`]),
//! from replayed recordings (scored against their lane changes) or JSON lines
//! ([`crate::stream::source`]). It returns the update lines
//! (`{"t": s, "frame": f, "vehicle": "id", "p": [keep, left, right], "label": "left"}`), the
//! summary and, when asked, one vehicle's probabilities over time ([`VehiclePlot`]).
//!
//! Recordings are read, and their lane changes found and scored, with the parameters of the
//! extraction the model was trained on: the same lanes, differentiator, lane-change rule and
//! horizon `H` as its windows.

use crate::plot::{LineChart, Series, render_line_chart, write_svg};
use crate::stream::source::{self, LineReader, StateInput};
use crate::stream::summary::{GroundTruthSummary, ScoreParams, Scores};
use crate::stream::{
    Latency, Mode, Scorer, StreamConfig, StreamCounts, StreamSummary, Streamer, Update,
};
use anyhow::{Context, bail};
use spikelane_datasets::lanechange::{self, LaneChange};
use spikelane_datasets::replay::{self, FrameOrder};
use spikelane_datasets::track::Trajectory;
use spikelane_datasets::{ExtractConfig, Label};
use spikelane_models::{ModelFile, Normalisation, Snn};
use std::collections::{HashMap, HashSet};
use std::io::BufRead;
use std::path::Path;
use std::time::{Duration, Instant};

use super::{Format, Recordings};

/// How to stream.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamJob {
    pub mode: Mode,
    /// Vehicles unseen for this many seconds are evicted.
    pub evict_after_s: f64,
    /// Consecutive agreeing updates that make a prediction stable (at least 1).
    pub stable_updates: u32,
    /// Grace after a crossing during which a stable prediction of it is no false alarm (s).
    pub grace_s: f64,
    /// Pace a replay in real time (frame by frame at its frame rate).
    pub realtime: bool,
    /// Collect this vehicle's probabilities for [`VehiclePlot`].
    pub plot: Option<String>,
}

impl Default for StreamJob {
    /// Windowed, eviction after 2 s, stable after 3 updates, 1 s grace, at full speed, no plot.
    fn default() -> Self {
        StreamJob {
            mode: Mode::Windowed,
            evict_after_s: crate::stream::DEFAULT_EVICT_AFTER_S,
            stable_updates: 3,
            grace_s: 1.0,
            realtime: false,
            plot: None,
        }
    }
}

/// The model as the stream runs it.
#[derive(Debug, Clone, Copy)]
pub struct StreamModel<'a> {
    pub snn: &'a Snn,
    pub norm: &'a Normalisation,
    /// The model's step (s): the step of its windows.
    pub step_s: f64,
}

/// Where the states come from.
pub enum StreamSource<'a> {
    /// Recordings replayed frame by frame, read and scored with the parameters of `extract`;
    /// `scored`: only these `(source, vehicle)` pairs are scored (every vehicle is streamed).
    Recordings {
        recordings: &'a Recordings,
        extract: &'a ExtractConfig,
        scored: Option<&'a HashSet<(String, String)>>,
    },
    /// JSON lines at `frame_rate` frames per second; a malformed line is skipped and counted,
    /// or with `strict` stops the stream.
    Lines {
        input: &'a mut dyn BufRead,
        frame_rate: f64,
        strict: bool,
    },
}

/// A vehicle's probabilities over time, with its lane-change moments `t_s` and `t_c`.
#[derive(Debug, Clone, PartialEq)]
pub struct VehiclePlot {
    pub vehicle: String,
    /// `(t, [p_keep, p_left, p_right])` per update.
    pub points: Vec<(f64, [f32; 3])>,
    /// `(t, label)` of each marked moment.
    pub markers: Vec<(f64, String)>,
}

/// What a stream gave.
#[derive(Debug, Clone)]
pub struct Streamed {
    pub summary: StreamSummary,
    /// One JSON line per update.
    pub updates: Vec<u8>,
    /// With [`StreamJob::plot`].
    pub plot: Option<VehiclePlot>,
}

/// Collects the output lines and the plotted vehicle's points.
struct Sink {
    out: Vec<u8>,
    plot: Option<VehiclePlot>,
}

impl Sink {
    fn write(&mut self, name: &str, u: &Update<'_, impl Sized>) {
        let line = serde_json::json!({
            "t": (u.time_s * 1e6).round() / 1e6,
            "frame": u.frame,
            "vehicle": name,
            "p": u.probs,
            "label": u.label.name(),
        });
        serde_json::to_writer(&mut self.out, &line).expect("JSON to memory");
        self.out.push(b'\n');
        if let Some(plot) = self.plot.as_mut().filter(|p| p.vehicle == name) {
            plot.points.push((u.time_s, u.probs));
        }
    }
}

/// The SNN and normalisation of a model file.
pub fn load_snn(path: &Path) -> anyhow::Result<(Snn, ModelFile)> {
    let file = ModelFile::load(path)?;
    let snn = file.snn(path)?;
    Ok((snn, file))
}

/// Streams `source` through `model` as `job` says.
pub fn stream(
    job: &StreamJob,
    model: StreamModel<'_>,
    source: StreamSource<'_>,
) -> anyhow::Result<Streamed> {
    let mut sink = Sink {
        out: Vec::new(),
        plot: job.plot.clone().map(|vehicle| VehiclePlot {
            vehicle,
            points: Vec::new(),
            markers: Vec::new(),
        }),
    };
    let started = Instant::now();
    let (counts, latency, malformed, ground_truth) = match source {
        StreamSource::Lines {
            input,
            frame_rate,
            strict,
        } => {
            source::check_frame_rate(frame_rate, model.step_s).map_err(anyhow::Error::msg)?;
            let cfg = config(job, frame_rate, model.step_s);
            let mut s: Streamer<String> = Streamer::new(model.snn, model.norm.clone(), &cfg);
            let mut malformed = 0u64;
            let mut lines = LineReader::new(input, frame_rate);
            while let Some(line) = lines.next_state().context("reading stdin")? {
                let state = match line {
                    Ok(s) => s,
                    Err(e) if strict => bail!("stdin {}", crate::logging::cut(&e.to_string())),
                    Err(e) => {
                        malformed += 1;
                        if malformed <= 20 {
                            tracing::warn!(
                                "stdin {} (skipped)",
                                crate::logging::cut(&e.to_string())
                            );
                        } else if malformed == 21 {
                            tracing::warn!("more malformed stdin lines: counted, not shown");
                        }
                        continue;
                    }
                };
                let emit = |u: Update<'_, String>| sink.write(u.vehicle, &u);
                match &state.input {
                    StateInput::Features(f) => s.push_state(&state.vehicle, f, emit),
                    StateInput::Raw(o) => s.push_observation(&state.vehicle, o, emit),
                }
            }
            if malformed > 0 {
                tracing::warn!("stdin: {malformed} malformed line(s) skipped");
            }
            if s.counts().updates == 0 && s.counts().states > 0 {
                tracing::warn!("{}", source::no_update_hint(model.step_s));
            }
            (s.counts(), s.latency().clone(), malformed, None)
        }
        StreamSource::Recordings {
            recordings,
            extract,
            scored,
        } => {
            let (counts, latency, gt) =
                replay_recordings(job, model, recordings, extract, scored, &mut sink)?;
            (counts, latency, 0, Some(gt))
        }
    };
    let seconds = started.elapsed().as_secs_f64();
    Ok(Streamed {
        summary: StreamSummary {
            mode: format!("{:?}", job.mode).to_lowercase(),
            counts,
            malformed_lines: malformed,
            seconds,
            updates_per_second: counts.updates as f64 / seconds.max(1e-9),
            latency: latency.summary(),
            ground_truth,
        },
        updates: sink.out,
        plot: sink.plot,
    })
}

/// Replays every recording (one stream each, on its own frame clock) and scores it.
fn replay_recordings(
    job: &StreamJob,
    model: StreamModel<'_>,
    recordings: &Recordings,
    extract: &ExtractConfig,
    scored: Option<&HashSet<(String, String)>>,
    sink: &mut Sink,
) -> anyhow::Result<(StreamCounts, Latency, GroundTruthSummary)> {
    let all: Vec<Vec<Trajectory>> = match recordings.format {
        Format::Ngsim => recordings
            .inputs
            .iter()
            .map(|path| replay::ngsim_trajectories(path, extract))
            .collect::<Result<_, _>>()?,
        Format::Highd => replay::highd_trajectories(&recordings.inputs)?,
    };
    let params = ScoreParams {
        stable_updates: job.stable_updates.max(1),
        horizon_s: extract.window.horizon_s,
        grace_s: job.grace_s,
    };
    let mut counts = StreamCounts::default();
    let mut latency = Latency::new();
    let mut scores = Scores::default();
    for trajectories in &all {
        let Some(rate) = trajectories.first().map(|t| t.frame_rate) else {
            continue;
        };
        let cfg = config(job, rate, model.step_s);
        let mut s: Streamer<usize> = Streamer::new(model.snn, model.norm.clone(), &cfg);
        let mut scorer = Scorer::new(params, rate);
        let index: HashMap<*const Trajectory, usize> = trajectories
            .iter()
            .enumerate()
            .map(|(i, t)| (std::ptr::from_ref(t), i))
            .collect();
        for (i, t) in trajectories.iter().enumerate() {
            let events = lanechange::detect(t, &extract.lane_change);
            if let Some(plot) = sink.plot.as_mut().filter(|p| p.vehicle == t.vehicle) {
                plot.markers
                    .extend(lane_change_markers(&events.changes, rate));
            }
            let name = (t.source.clone(), t.vehicle.clone());
            if scored.is_none_or(|set| set.contains(&name)) {
                scorer.add_vehicle(i, &events.changes);
            }
        }
        let first = trajectories
            .iter()
            .map(Trajectory::first_frame)
            .min()
            .unwrap_or(0);
        let wall = Instant::now();
        for f in FrameOrder::new(trajectories) {
            if job.realtime {
                let due = Duration::from_secs_f64((f.frame - first) as f64 / rate);
                if let Some(wait) = due.checked_sub(wall.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            let key = index[&std::ptr::from_ref(f.trajectory)];
            s.push_state(&key, &f.state, |u| {
                scorer.observe(u.vehicle, u.frame, u.label);
                sink.write(&f.trajectory.vehicle, &u);
            });
        }
        add_counts(&mut counts, &s.counts());
        latency.add(s.latency());
        scores.absorb(scorer.finish());
    }
    let gt = GroundTruthSummary::new(params, scores, model.step_s);
    Ok((counts, latency, gt))
}

fn config(job: &StreamJob, frame_rate: f64, step_s: f64) -> StreamConfig {
    StreamConfig {
        mode: job.mode,
        evict_after_s: job.evict_after_s,
        ..StreamConfig::new(frame_rate, step_s)
    }
}

/// The initiation `t_s` and the crossing `t_c` of every change.
fn lane_change_markers(changes: &[LaneChange], rate: f64) -> Vec<(f64, String)> {
    changes
        .iter()
        .flat_map(|c| {
            let d = c.direction.name();
            [
                (c.start_frame as f64 / rate, format!("t_s ({d})")),
                (c.cross_frame as f64 / rate, format!("t_c ({d})")),
            ]
        })
        .collect()
}

fn add_counts(a: &mut StreamCounts, b: &StreamCounts) {
    a.states += b.states;
    a.updates += b.updates;
    a.vehicles += b.vehicles;
    a.duplicates += b.duplicates;
    a.out_of_order += b.out_of_order;
    a.gaps += b.gaps;
    a.evicted += b.evicted;
    a.peak_vehicles = a.peak_vehicles.max(b.peak_vehicles);
}

impl VehiclePlot {
    /// Draws p(keep), p(left), p(right) over time with the markers into the SVG at `path`;
    /// an error when the vehicle had no update.
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        if self.points.is_empty() {
            bail!("--plot {}: the vehicle had no update", self.vehicle);
        }
        let series = Label::ALL
            .iter()
            .enumerate()
            .map(|(c, l)| Series {
                name: format!("p({})", l.name()),
                points: self
                    .points
                    .iter()
                    .map(|(t, p)| (*t, f64::from(p[c])))
                    .collect(),
            })
            .collect();
        let chart = LineChart {
            title: format!("vehicle {}: intention probabilities", self.vehicle),
            x_label: "time (s)".into(),
            y_label: "probability".into(),
            series,
            markers: self.markers.clone(),
            y_range: Some((0.0, 1.0)),
            ..Default::default()
        };
        write_svg(path, &render_line_chart(&chart)?)?;
        tracing::info!("wrote {}", path.display());
        Ok(())
    }
}
