//! The stream stage: a trained SNN run on vehicle states as they arrive ([`crate::stream`]),
//! from replayed recordings (scored against their lane changes), JSON lines
//! ([`crate::stream::source`], through [`crate::stream::lines`]) or the same JSON states from
//! NATS subjects ([`crate::fleet::worker`], whose updates are published instead). Update records
//! ([`crate::stream::record`]) are written to a [`LiveOut`] as they are computed; the stage
//! returns the summary and, when asked, one vehicle's probabilities over time ([`VehiclePlot`]).
//! A [`Stop`] (SIGINT, SIGTERM) ends it early with everything computed written.
//!
//! Recordings are read, and their lane changes found and scored, with the parameters of the
//! extraction the model was trained on: the same lanes, differentiator, lane-change rule and
//! horizon `H` as its windows. A replay runs on one thread, as fast as it computes or paced
//! ([`StreamJob::pace`]); a [`Watch`] (the live demo's) is told of every state it streams.
//!
//! A replay is scored twice: `ground_truth` (the most probable class, stable over `k` updates,
//! over every update: the figures of before the alarm policy, kept for comparison) and
//! `alarms` ([`super::alarms`]: the alarm curve, anticipation at ≤ 1, 5, 10 false alarms per
//! vehicle-hour and the model's policy, over the updates whose window the extraction labels,
//! exactly as `eval` scores the windows).

use super::alarms::{AlarmJob, AlarmReport};
use crate::fleet::worker::{self, WorkerConfig};
use crate::plot::{LineChart, Series, render_line_chart, write_svg};
use crate::stream::lines::{self, Input, LinesConfig};
use crate::stream::record::RecordWriter;
use crate::stream::signal::Stop;
use crate::stream::sink::LiveOut;
use crate::stream::summary::{GroundTruthSummary, ScoreParams, Scores};
use crate::stream::{
    Encoding, Latency, Mode, Scorer, StreamConfig, StreamCounts, StreamSummary, Streamer,
    UpdateStats,
};
use anyhow::bail;
use spikelane_datasets::lanechange::{self, LaneChange};
use spikelane_datasets::replay::{self, FrameOrder, ReplayFrame};
use spikelane_datasets::track::Trajectory;
use spikelane_datasets::windowing::{self, StepGrid};
use spikelane_datasets::{ExtractConfig, Label};
use spikelane_engine::{EnergyPreset, Network};
use spikelane_models::Normalisation;
use spikelane_models::alarm::sweep::max_gap_frames;
use spikelane_models::alarm::{AlarmTally, Calibrated, Sweep};
use spikelane_models::metrics::argmax;
use spikelane_models::quantise::IntegerMode;
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::time::{Duration, Instant};

use super::{Format, Recordings};

/// How to stream.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamJob {
    pub mode: Mode,
    /// How each step enters the engine.
    pub encoding: Encoding,
    /// Vehicles unseen for this many seconds are evicted.
    pub evict_after_s: f64,
    /// Consecutive agreeing updates that make a prediction stable (at least 1).
    pub stable_updates: u32,
    /// Grace after a crossing during which a stable prediction of it is no false alarm (s).
    pub grace_s: f64,
    /// Pace a replay at this many times its frame rate (`Some(1.0)`: real time); `None`: as
    /// fast as it computes.
    pub pace: Option<f64>,
    /// Collect this vehicle's probabilities for [`VehiclePlot`].
    pub plot: Option<String>,
    /// Worker threads for JSON lines (vehicles sharded by id); replays use one.
    pub threads: usize,
}

impl Default for StreamJob {
    /// Windowed, direct encoding, eviction after 2 s, stable after 3 updates, 1 s grace, unpaced,
    /// no plot, one thread.
    fn default() -> Self {
        StreamJob {
            mode: Mode::Windowed,
            encoding: Encoding::Direct,
            evict_after_s: crate::stream::DEFAULT_EVICT_AFTER_S,
            stable_updates: 3,
            grace_s: 1.0,
            pace: None,
            plot: None,
            threads: 1,
        }
    }
}

/// The model as the stream runs it.
#[derive(Debug, Clone, Copy)]
pub struct StreamModel<'a> {
    /// The network on the engine (an SNN's, or an imported one).
    pub network: &'a Network,
    /// Applied to each step before the network (the identity for raw-feature networks).
    pub norm: &'a Normalisation,
    /// The model's step (s): the step of its windows.
    pub step_s: f64,
    /// A quantised model's integer mode (`None`: f32).
    pub integer: Option<IntegerMode>,
    /// Its calibrated alarm policy: the updates' `label` and the scored `alarms.policy`.
    pub policy: Option<&'a Calibrated>,
}

/// Where the states come from.
pub enum StreamSource<'a> {
    /// Recordings replayed frame by frame, read and scored with the parameters of `extract`;
    /// `scored`: only these `(source, vehicle)` pairs are scored (every vehicle is streamed).
    Recordings {
        recordings: &'a Recordings,
        extract: &'a ExtractConfig,
        scored: Option<&'a HashSet<(String, String)>>,
        /// Told of every state as it is streamed (the live demo's view).
        watch: Option<&'a mut dyn Watch>,
    },
    /// JSON lines at `frame_rate` frames per second; a malformed line is skipped and counted,
    /// or with `strict` stops the stream.
    Lines {
        input: Input<'a>,
        frame_rate: f64,
        strict: bool,
    },
    /// The same JSON states on a share of the partitioned NATS subjects, the updates published
    /// ([`crate::fleet::worker`]); runs until stopped. `ready` is called once subscribed.
    Nats {
        cfg: &'a WorkerConfig,
        ready: &'a mut dyn FnMut(&[String]),
    },
}

/// A live view of a replay (the demo server's feed, [`crate::live`]), told of each recording
/// and of every state once it is streamed (its update lines are then in the [`LiveOut`]'s batch
/// or written).
pub trait Watch {
    /// A recording starts: its trajectories, their lane changes (in the same order) and its
    /// frame rate.
    fn recording(&mut self, trajectories: &[Trajectory], changes: &[Vec<LaneChange>], rate: f64);
    /// `frame` was streamed; `progress` is the stream so far.
    fn state(&mut self, frame: &ReplayFrame<'_>, progress: &Progress<'_>);
}

/// A replay so far, as a [`Watch`] sees it.
pub struct Progress<'a> {
    /// The latency of this recording's updates (earlier recordings' are not included).
    pub latency: &'a Latency,
    scorer: &'a Scorer<usize>,
    earlier_false_alarms: u64,
}

impl Progress<'_> {
    /// False alarms so far over the scored vehicles of every recording (`O(vehicles)`).
    pub fn false_alarms(&self) -> u64 {
        self.earlier_false_alarms + self.scorer.false_alarms()
    }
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

/// What a stream gave (its update lines went to the [`LiveOut`]).
#[derive(Debug, Clone)]
pub struct Streamed {
    pub summary: StreamSummary,
    /// With [`StreamJob::plot`].
    pub plot: Option<VehiclePlot>,
}

/// What a stream counted.
struct Tally {
    counts: StreamCounts,
    latency: Latency,
    stats: UpdateStats,
    malformed: u64,
}

/// Streams `source` through `model` as `job` says, writing the updates to `out` as they come;
/// a request of `stop` ends it early (the summary says so).
pub fn stream(
    job: &StreamJob,
    model: StreamModel<'_>,
    source: StreamSource<'_>,
    out: &mut LiveOut,
    stop: &Stop,
) -> anyhow::Result<Streamed> {
    let rec = RecordWriter::new(EnergyPreset::builtins());
    let mut plot = job.plot.clone().map(|vehicle| VehiclePlot {
        vehicle,
        points: Vec::new(),
        markers: Vec::new(),
    });
    let started = Instant::now();
    let threads = job.threads.max(1);
    let mut nats = None;
    let (tally, scored, threads) = match source {
        StreamSource::Lines {
            input,
            frame_rate,
            strict,
        } => {
            let cfg = line_config(job, &model, frame_rate)?;
            let make = || {
                Streamer::new(model.network, model.norm.clone(), &cfg).expect("built once already")
            };
            let lines_cfg = LinesConfig {
                threads,
                frame_rate,
                strict,
            };
            let o = lines::run_lines(&lines_cfg, input, stop, &make, &rec, out)?;
            if o.counts.updates == 0 && o.counts.states > 0 {
                tracing::warn!("{}", no_update_hint(model.step_s));
            }
            let tally = Tally {
                counts: o.counts,
                latency: o.latency,
                stats: o.stats,
                malformed: o.malformed,
            };
            (tally, None, threads)
        }
        StreamSource::Nats { cfg, ready } => {
            let cfg_s = line_config(job, &model, cfg.frame_rate)?;
            let make = || {
                Streamer::new(model.network, model.norm.clone(), &cfg_s)
                    .expect("built once already")
            };
            let mut rec = rec.clone();
            let served = worker::serve(cfg, &make, &mut rec, stop, ready)?;
            let tally = Tally {
                counts: served.counts,
                latency: served.latency,
                stats: rec.stats(),
                malformed: served.malformed,
            };
            nats = Some(served.nats);
            (tally, None, 1)
        }
        StreamSource::Recordings {
            recordings,
            extract,
            scored,
            watch,
        } => {
            let replay = Replay {
                job,
                model,
                rec: &rec,
                stop,
            };
            let (tally, scored) = replay.run(recordings, extract, scored, out, &mut plot, watch)?;
            (tally, Some(scored), 1)
        }
    };
    out.flush()?;
    let seconds = started.elapsed().as_secs_f64();
    let counts = tally.counts;
    let (ground_truth, alarms) = scored.map_or((None, None), |(g, a)| (Some(g), Some(a)));
    Ok(Streamed {
        summary: StreamSummary {
            mode: format!("{:?}", job.mode).to_lowercase(),
            counts,
            malformed_lines: tally.malformed,
            seconds,
            updates_per_second: counts.updates as f64 / seconds.max(1e-9),
            latency: tally.latency.summary(),
            ops_per_update: tally.stats.ops(),
            energy_pj_per_update: tally.stats.energy_pj(),
            threads,
            peak_rss_bytes: spikelane_models::trainer::peak_rss_bytes(),
            interrupted_by: stop.signal().map(Stop::name),
            ground_truth,
            nats,
            alarms,
        },
        plot,
    })
}

/// A replay of recordings (one stream each, on its own frame clock), scored.
struct Replay<'a> {
    job: &'a StreamJob,
    model: StreamModel<'a>,
    rec: &'a RecordWriter,
    stop: &'a Stop,
}

impl Replay<'_> {
    fn run(
        &self,
        recordings: &Recordings,
        extract: &ExtractConfig,
        scored: Option<&HashSet<(String, String)>>,
        out: &mut LiveOut,
        plot: &mut Option<VehiclePlot>,
        mut watch: Option<&mut dyn Watch>,
    ) -> anyhow::Result<(Tally, (GroundTruthSummary, AlarmReport))> {
        let (job, model) = (self.job, self.model);
        let alarm_job = AlarmJob {
            grace_s: job.grace_s,
            ..model.policy.map_or_else(AlarmJob::default, |c| AlarmJob {
                hysteresis: c.hysteresis,
                min_updates: c.policy.min_updates,
                ..AlarmJob::default()
            })
        };
        let alarm_params = alarm_job.params(extract.window.horizon_s);
        let mut alarm_tally = AlarmTally::default();
        let mut rec = self.rec.clone();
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
        let mut tally = Tally {
            counts: StreamCounts::default(),
            latency: Latency::new(),
            stats: UpdateStats::new(rec.preset_names()),
            malformed: 0,
        };
        let mut scores = Scores::default();
        for trajectories in &all {
            let Some(rate) = trajectories.first().map(|t| t.frame_rate) else {
                continue;
            };
            let cfg = config(job, rate, &model);
            let mut s: Streamer<usize> = Streamer::new(model.network, model.norm.clone(), &cfg)?;
            let mut scorer = Scorer::new(params, rate);
            let policies = alarm_job.policies(model.policy.map(|c| &c.policy));
            let mut sweep: Sweep<usize> = Sweep::new(policies, alarm_params);
            let gap = max_gap_frames(model.step_s, extract.window.stride, rate);
            let grid = StepGrid::new(model.step_s, rate);
            let mut lane_events = Vec::with_capacity(trajectories.len());
            let index: HashMap<*const Trajectory, usize> = trajectories
                .iter()
                .enumerate()
                .map(|(i, t)| (std::ptr::from_ref(t), i))
                .collect();
            let mut changes = Vec::with_capacity(trajectories.len());
            for (i, t) in trajectories.iter().enumerate() {
                let events = lanechange::detect(t, &extract.lane_change);
                if let Some(plot) = plot.as_mut().filter(|p| p.vehicle == t.vehicle) {
                    plot.markers
                        .extend(lane_change_markers(&events.changes, rate));
                }
                let name = (t.source.clone(), t.vehicle.clone());
                let score = scored.is_none_or(|set| set.contains(&name));
                if score {
                    scorer.add_vehicle(i, &events.changes);
                }
                changes.push(events.changes.clone());
                lane_events.push((score, events));
            }
            if let Some(w) = watch.as_deref_mut() {
                w.recording(trajectories, &changes, rate);
            }
            let first = trajectories
                .iter()
                .map(Trajectory::first_frame)
                .min()
                .unwrap_or(0);
            let wall = Instant::now();
            for f in FrameOrder::new(trajectories) {
                if self.stop.signal().is_some() {
                    break;
                }
                if let Some(pace) = job.pace {
                    let due = Duration::from_secs_f64((f.frame - first) as f64 / (rate * pace));
                    if due > wall.elapsed() {
                        out.flush()?;
                    }
                    while let Some(wait) = due.checked_sub(wall.elapsed()) {
                        if self.stop.signal().is_some() {
                            break;
                        }
                        self.stop.sleep(wait);
                    }
                }
                let key = index[&std::ptr::from_ref(f.trajectory)];
                let name = &f.trajectory.vehicle;
                let (score, events) = &lane_events[key];
                s.push_state(&key, &f.state, |u| {
                    scorer.observe(u.vehicle, u.frame, Label::ALL[argmax(&u.probs)]);
                    // Scored as `eval` scores windows: a vehicle from its first labelled one.
                    if *score
                        && windowing::label_at(events, &grid, u.step, &extract.window, rate)
                            .is_some()
                    {
                        if !sweep.scores(u.vehicle) {
                            sweep.add_vehicle(*u.vehicle, rate, gap, &events.changes);
                        }
                        sweep.observe(u.vehicle, u.frame, &u.probs);
                    }
                    rec.write(&mut out.buf, name, &u);
                    if let Some(p) = plot.as_mut().filter(|p| &p.vehicle == name) {
                        p.points.push((u.time_s, u.probs));
                    }
                });
                if let Some(w) = watch.as_deref_mut() {
                    let progress = Progress {
                        latency: s.latency(),
                        scorer: &scorer,
                        earlier_false_alarms: scores.false_alarms,
                    };
                    w.state(&f, &progress);
                }
                out.maybe_flush()?;
            }
            tally.counts.add_after(&s.counts());
            tally.latency.add(s.latency());
            scores.absorb(scorer.finish());
            alarm_tally.absorb(sweep.finish());
        }
        tally.stats = rec.stats();
        let gt = GroundTruthSummary::new(params, scores, model.step_s);
        let alarms = AlarmReport::of_tally(&alarm_job, &alarm_tally, model.step_s, model.policy);
        Ok((tally, (gt, alarms)))
    }
}

/// The streamer configuration of JSON-line states at `frame_rate` (stdin's or the fleet's),
/// checked: a positive rate, and a streamer of `model` builds with it (so that the workers' or
/// partitions' streamers, built later, do).
fn line_config(
    job: &StreamJob,
    model: &StreamModel<'_>,
    frame_rate: f64,
) -> anyhow::Result<StreamConfig> {
    if !(frame_rate.is_finite() && frame_rate > 0.0) {
        bail!("--frame-rate must be positive, got {frame_rate}");
    }
    let cfg = config(job, frame_rate, model);
    Streamer::<String>::new(model.network, model.norm.clone(), &cfg)?;
    Ok(cfg)
}

fn config(job: &StreamJob, frame_rate: f64, model: &StreamModel<'_>) -> StreamConfig {
    StreamConfig {
        mode: job.mode,
        encoding: job.encoding,
        evict_after_s: job.evict_after_s,
        integer: model.integer,
        policy: model.policy.map(|c| c.policy),
        ..StreamConfig::new(frame_rate, model.step_s)
    }
}

/// The hint logged when a stream gave no update: what a vehicle needs first.
fn no_update_hint(step_s: f64) -> String {
    format!(
        "no update: a vehicle gives its first update once it has 12 model steps of warm states \
         ({:.1} s of its frames at the model's {step_s} s step; raw observations need the \
         differentiator's 0.6 s before they are warm)",
        12.0 * step_s
    )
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
