//! `spikelane stream`: real-time intention prediction (DESIGN §6) on a replayed highD / NGSIM
//! recording (at maximum speed, or paced with `--realtime`) or on JSON lines from stdin (schema
//! in [`crate::stream::source`]).
//!
//! Output: one JSON line per update on stdout (or `--out FILE`, written atomically):
//! `{"t": s, "frame": f, "vehicle": "id", "p": [keep, left, right], "label": "left"}`, then the
//! summary ([`StreamSummary`]) on stderr, or as the last stdout line with `--json`
//! (`{"summary": {...}}`). A malformed JSON line is reported with its number and skipped
//! (counted), or stops the stream with `--strict`. `--plot VEHICLE --plot-out FILE.svg` draws the
//! vehicle's three probabilities over time with its lane changes marked.

use crate::plot::{LineChart, Series, render_line_chart, write_svg};
use crate::stream::source::{StateInput, parse_line};
use crate::stream::summary::{GroundTruthSummary, ScoreParams, Scores};
use crate::stream::{Mode, Scorer, StreamConfig, StreamSummary, Streamer, Update};
use anyhow::{Context, bail};
use spikelane_datasets::lanechange::{self, LaneChange};
use spikelane_datasets::replay::{self, FrameOrder};
use spikelane_datasets::track::Trajectory;
use spikelane_datasets::{ExtractConfig, Label};
use spikelane_models::{ModelFile, Snn};
use std::collections::HashSet;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Flags of `spikelane stream`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON, an SNN).
    #[arg(long)]
    pub model: PathBuf,
    /// Recording format.
    #[arg(long, value_parser = ["highd", "ngsim"], requires = "input")]
    pub format: Option<String>,
    /// Recording files (highD: a recording prefix or any of its files; NGSIM: the CSV).
    #[arg(long, num_args = 1..)]
    pub input: Vec<PathBuf>,
    /// Read JSON lines from stdin instead of a recording.
    #[arg(long, conflicts_with_all = ["format", "input"])]
    pub stdin: bool,
    /// Pace a replayed recording in real time (frame by frame at its frame rate).
    #[arg(long)]
    pub realtime: bool,
    /// Run the network without resets (different from the offline windows).
    #[arg(long)]
    pub continuous: bool,
    /// Frames per second of stdin states (recordings know their own).
    #[arg(long, default_value_t = 10.0)]
    pub frame_rate: f64,
    /// Evict vehicles unseen for this many seconds.
    #[arg(long, default_value_t = 2.0)]
    pub evict_after: f64,
    /// Consecutive agreeing updates that make a prediction stable (anticipation, false alarms).
    #[arg(long, default_value_t = 3)]
    pub stable: u32,
    /// Grace after a crossing during which a stable prediction of it is not a false alarm (s).
    #[arg(long, default_value_t = 1.0)]
    pub grace: f64,
    /// Score (anticipation, false alarms) only these vehicles: a CSV with a `source,vehicle`
    /// header, as in the windows CSV (e.g. the test split's); every vehicle is still streamed.
    #[arg(long, conflicts_with = "stdin")]
    pub score_vehicles: Option<PathBuf>,
    /// Stop at the first malformed input line.
    #[arg(long)]
    pub strict: bool,
    /// Write the updates to this file instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as the last stdout line (JSON) instead of on stderr.
    #[arg(long)]
    pub json: bool,
    /// Plot this vehicle's probabilities over time.
    #[arg(long, requires = "plot_out")]
    pub plot: Option<String>,
    /// The SVG file of `--plot`.
    #[arg(long)]
    pub plot_out: Option<PathBuf>,
}

/// The `(source, vehicle)` pairs of a CSV with `source` and `vehicle` columns (a header row;
/// other columns are ignored, so the windows CSV itself works too).
pub fn read_vehicle_list(path: &Path) -> anyhow::Result<HashSet<(String, String)>> {
    let mut reader = csv::Reader::from_path(path)
        .with_context(|| format!("opening the vehicle list {}", path.display()))?;
    let headers = reader
        .headers()
        .with_context(|| format!("{}: reading the header", path.display()))?
        .clone();
    let column = |name: &str| {
        headers
            .iter()
            .position(|h| h.trim() == name)
            .with_context(|| {
                format!(
                    "{}: line 1: no `{name}` column (need `source` and `vehicle`)",
                    path.display()
                )
            })
    };
    let (source, vehicle) = (column("source")?, column("vehicle")?);
    let mut vehicles = HashSet::new();
    for record in reader.records() {
        let record = record.with_context(|| format!("{}: malformed CSV", path.display()))?;
        let line = record.position().map_or(0, csv::Position::line);
        let field = |i: usize, name: &str| {
            record
                .get(i)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
                .with_context(|| format!("{}: line {line}: empty `{name}`", path.display()))
        };
        vehicles.insert((field(source, "source")?, field(vehicle, "vehicle")?));
    }
    Ok(vehicles)
}

/// The SNN and normalisation of a model file.
pub fn load_snn(path: &std::path::Path) -> anyhow::Result<(Snn, ModelFile)> {
    let file = ModelFile::load(path)?;
    let snn = file.snn(path)?;
    Ok((snn, file))
}

/// Collects the output lines and the plotted vehicle's points.
struct Sink {
    out: Vec<u8>,
    plot: Option<String>,
    points: Vec<(f64, [f32; 3])>,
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
        if self.plot.as_deref() == Some(name) {
            self.points.push((u.time_s, u.probs));
        }
    }
}

/// Runs `spikelane stream`.
pub fn run(args: Args) -> anyhow::Result<()> {
    stream(&args).map(|_| ())
}

/// Streams as `spikelane stream` does (updates to stdout or `--out`, the plot) and returns the
/// final summary.
pub fn stream(args: &Args) -> anyhow::Result<StreamSummary> {
    let (snn, file) = load_snn(&args.model)?;
    let mode = if args.continuous {
        Mode::Continuous
    } else {
        Mode::Windowed
    };
    let mut sink = Sink {
        out: Vec::new(),
        plot: args.plot.clone(),
        points: Vec::new(),
    };
    // The step as written (the f32's shortest decimal, e.g. 0.1, not 0.10000000149), so that
    // the step grid is the one the windows were extracted on.
    let step_s: f64 = file.step_seconds.to_string().parse()?;
    let mut markers: Vec<(f64, String)> = Vec::new();
    let started = Instant::now();
    let (counts, latency, malformed, ground_truth) = if args.stdin {
        if !(args.frame_rate.is_finite() && args.frame_rate > 0.0) {
            bail!("--frame-rate must be positive, got {}", args.frame_rate);
        }
        let cfg = config(mode, args.frame_rate, step_s, args.evict_after);
        let mut s: Streamer<String> = Streamer::new(&snn, file.normalisation.clone(), &cfg);
        let mut malformed = 0u64;
        let stdin = std::io::stdin().lock();
        for (i, line) in stdin.lines().enumerate() {
            let line = line.context("reading stdin")?;
            let n = i as u64 + 1;
            let state = match parse_line(&line, n, args.frame_rate) {
                Ok(Some(s)) => s,
                Ok(None) => continue,
                Err(e) if args.strict => bail!("stdin {e}"),
                Err(e) => {
                    tracing::warn!("stdin {e} (skipped)");
                    malformed += 1;
                    continue;
                }
            };
            let emit = |u: Update<'_, String>| sink.write(u.vehicle, &u);
            match &state.input {
                StateInput::Features(f) => s.push_state(&state.vehicle, f, emit),
                StateInput::Raw(o) => s.push_observation(&state.vehicle, o, emit),
            }
        }
        (s.counts(), s.latency().clone(), malformed, None)
    } else {
        let format = args
            .format
            .as_deref()
            .context("give --format and --input, or --stdin")?;
        let recordings: Vec<Vec<Trajectory>> = match format {
            "ngsim" => {
                let cfg = ExtractConfig::default();
                let mut all = Vec::new();
                for path in &args.input {
                    all.push(replay::ngsim_trajectories(path, &cfg)?);
                }
                all
            }
            _ => replay::highd_trajectories(&args.input)?,
        };
        let extract = ExtractConfig::default();
        let scored = args
            .score_vehicles
            .as_deref()
            .map(read_vehicle_list)
            .transpose()?;
        let mut counts = crate::stream::StreamCounts::default();
        let mut latency = crate::stream::Latency::new();
        let mut scores = Scores::default();
        for trajectories in &recordings {
            let Some(rate) = trajectories.first().map(|t| t.frame_rate) else {
                continue;
            };
            let cfg = config(mode, rate, step_s, args.evict_after);
            let mut s: Streamer<usize> = Streamer::new(&snn, file.normalisation.clone(), &cfg);
            let mut scorer = Scorer::new(ScoreParams {
                stable_updates: args.stable.max(1),
                horizon_s: extract.window.horizon_s,
                grace_s: args.grace,
                frame_rate: rate,
            });
            let index: std::collections::HashMap<*const Trajectory, usize> = trajectories
                .iter()
                .enumerate()
                .map(|(i, t)| (std::ptr::from_ref(t), i))
                .collect();
            for (i, t) in trajectories.iter().enumerate() {
                let events = lanechange::detect(t, &extract.lane_change);
                if args.plot.as_deref() == Some(t.vehicle.as_str()) {
                    markers.extend(lane_change_markers(&events.changes, rate));
                }
                let name = (t.source.clone(), t.vehicle.clone());
                if scored.as_ref().is_none_or(|set| set.contains(&name)) {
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
                if args.realtime {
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
            let c = s.counts();
            add_counts(&mut counts, &c);
            latency.add(s.latency());
            scores.absorb(scorer.finish());
        }
        let gt = GroundTruthSummary::new(args.stable.max(1), scores, step_s);
        (counts, latency, 0, Some(gt))
    };
    let seconds = started.elapsed().as_secs_f64();
    let summary = StreamSummary {
        mode: format!("{mode:?}").to_lowercase(),
        counts,
        malformed_lines: malformed,
        seconds,
        updates_per_second: counts.updates as f64 / seconds.max(1e-9),
        latency: latency.summary(),
        ground_truth,
    };
    let summary_json = serde_json::json!({ "summary": summary });
    if args.json {
        sink.out
            .extend_from_slice(summary_json.to_string().as_bytes());
        sink.out.push(b'\n');
    }
    match &args.out {
        Some(path) => {
            spikelane_datasets::io::write_atomic::<spikelane_datasets::DataError>(path, |w| {
                w.write_all(&sink.out)
                    .map_err(|e| spikelane_datasets::DataError::io(path, e))
            })
            .with_context(|| format!("writing {}", path.display()))?
        }
        None => {
            let mut stdout = std::io::stdout().lock();
            stdout.write_all(&sink.out).context("writing stdout")?;
            stdout.flush().context("writing stdout")?;
        }
    }
    if !args.json {
        eprintln!("{}", serde_json::to_string_pretty(&summary)?);
    }
    if let (Some(vehicle), Some(path)) = (&args.plot, &args.plot_out) {
        if sink.points.is_empty() {
            bail!("--plot {vehicle}: the vehicle had no update");
        }
        let series = Label::ALL
            .iter()
            .enumerate()
            .map(|(c, l)| Series {
                name: format!("p({})", l.name()),
                points: sink
                    .points
                    .iter()
                    .map(|(t, p)| (*t, f64::from(p[c])))
                    .collect(),
            })
            .collect();
        let chart = LineChart {
            title: format!("vehicle {vehicle}: intention probabilities"),
            x_label: "time (s)".into(),
            y_label: "probability".into(),
            series,
            markers,
            y_range: Some((0.0, 1.0)),
            log_x: false,
        };
        write_svg(path, &render_line_chart(&chart)?)?;
        tracing::info!("wrote {}", path.display());
    }
    Ok(summary)
}

fn config(mode: Mode, frame_rate: f64, step_s: f64, evict_after: f64) -> StreamConfig {
    StreamConfig {
        mode,
        evict_after_s: evict_after,
        ..StreamConfig::new(frame_rate, step_s)
    }
}

fn lane_change_markers(changes: &[LaneChange], rate: f64) -> Vec<(f64, String)> {
    changes
        .iter()
        .map(|c| {
            (
                c.cross_frame as f64 / rate,
                format!("t_c ({})", c.direction.name()),
            )
        })
        .collect()
}

fn add_counts(a: &mut crate::stream::StreamCounts, b: &crate::stream::StreamCounts) {
    a.states += b.states;
    a.updates += b.updates;
    a.vehicles += b.vehicles;
    a.duplicates += b.duplicates;
    a.out_of_order += b.out_of_order;
    a.gaps += b.gaps;
    a.evicted += b.evicted;
    a.peak_vehicles = a.peak_vehicles.max(b.peak_vehicles);
}
