//! The extraction pipeline: recordings -> trajectories -> lane changes -> labelled windows ->
//! splits (DESIGN §2), and its outputs: the windows CSV of §2.4 and a RON sidecar
//! `<windows>.meta.ron` ([`meta_path`]) recording the parameters, inputs, lanes and counts.
//!
//! ```no_run
//! use spikelane_datasets::extract::{ExtractConfig, extract_ngsim};
//! let cfg = ExtractConfig::default();
//! let x = extract_ngsim(&["us101-0750.csv".into()], &cfg).unwrap();
//! println!("{} windows, {} lane changes", x.windows.len(), x.lane_changes.len());
//! ```
//!
//! Each trajectory is processed as soon as the reader completes it and then dropped, so memory
//! holds the open trajectories and the windows produced, never the whole file.

use crate::lanechange::{self, LaneChange, LaneChangeParams};
use crate::ngsim::{self, NgsimOptions, ReadStats};
use crate::split::{self, SplitConfig, TrajectoryInfo};
use crate::track::Trajectory;
use crate::windowing::{self, WindowParams, WindowStats};
use crate::{DataError, Label, N_CLASSES, Split, Window};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every parameter of the extraction (all recorded in the sidecar).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtractConfig {
    pub window: WindowParams,
    pub lane_change: LaneChangeParams,
    pub split: SplitConfig,
    /// Window of the causal differentiator for quantities a source does not measure (s).
    pub slope_window_s: f64,
    /// NGSIM frames per second.
    pub ngsim_frame_rate: f64,
    /// NGSIM lane centres (`Local_X` feet) instead of `Lane_ID` or inference.
    pub lane_centres_ft: Option<Vec<f64>>,
}

impl Default for ExtractConfig {
    fn default() -> Self {
        ExtractConfig {
            window: WindowParams::default(),
            lane_change: LaneChangeParams::default(),
            split: SplitConfig::default(),
            slope_window_s: 0.6,
            ngsim_frame_rate: 10.0,
            lane_centres_ft: None,
        }
    }
}

fn invalid(name: &str, message: impl Into<String>) -> DataError {
    DataError::InvalidParameter {
        name: name.into(),
        message: message.into(),
    }
}

impl ExtractConfig {
    /// Checks every parameter's range.
    pub fn validate(&self) -> Result<(), DataError> {
        let w = &self.window;
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(
                    name,
                    format!("must be positive and finite, got {v}"),
                ))
            }
        };
        let non_negative = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(invalid(
                    name,
                    format!("must be non-negative and finite, got {v}"),
                ))
            }
        };
        positive("step", w.step_s)?;
        if !(0.001..=10.0).contains(&w.step_s) {
            return Err(invalid(
                "step",
                format!("must lie in [0.001, 10] s, got {}", w.step_s),
            ));
        }
        non_negative("horizon", w.horizon_s)?;
        non_negative("margin", w.margin_s)?;
        if w.stride == 0 {
            return Err(invalid("stride", "must be at least 1"));
        }
        positive("persist", self.lane_change.persist_s)?;
        non_negative("threshold", self.lane_change.threshold)?;
        non_negative("max-initiation", self.lane_change.max_initiation_s)?;
        non_negative("slope-window", self.slope_window_s)?;
        if !crate::limits::frame_rate_in_range(self.ngsim_frame_rate) {
            return Err(invalid(
                "frame-rate",
                format!(
                    "{}, got {}",
                    crate::limits::FRAME_RATE_TEXT,
                    self.ngsim_frame_rate
                ),
            ));
        }
        let f = self.split.fractions;
        if f.iter().any(|v| !v.is_finite() || *v < 0.0) || f.iter().sum::<f64>() <= 0.0 {
            return Err(invalid(
                "fractions",
                format!("must be non-negative with a positive sum, got {f:?}"),
            ));
        }
        Ok(())
    }

    /// The NGSIM reading options these parameters imply.
    pub fn ngsim_options(&self) -> NgsimOptions {
        NgsimOptions {
            frame_rate: self.ngsim_frame_rate,
            lane_centres_ft: self.lane_centres_ft.clone(),
            slope_window_s: self.slope_window_s,
            ..NgsimOptions::default()
        }
    }
}

/// The lanes of one source (one direction of it for highD).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceLanes {
    pub source: String,
    /// highD driving direction (1 or 2); `None` for NGSIM.
    pub direction: Option<u8>,
    /// How they were found: `highD lane markings`, `Lane_ID`, `given`, `inferred from Local_X
    /// peaks`.
    pub method: String,
    /// Centres in the file's lateral coordinate in metres (NGSIM `Local_X`, highD image `y`),
    /// ascending (NGSIM: left to right).
    pub centres_m: Vec<f64>,
}

/// Counts over the whole extraction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExtractStats {
    pub read: ReadStats,
    pub windows: WindowStats,
    /// Lane crossings (any change of lane index, including short excursions).
    pub crossings: u64,
    /// highD: frames where the derived lane changed but `laneId` did not, or the reverse.
    pub lane_id_disagreements: u64,
}

impl ExtractStats {
    fn add_read(&mut self, r: &ReadStats) {
        let a = &mut self.read;
        a.rows += r.rows;
        a.non_finite_rows += r.non_finite_rows;
        a.off_lane_rows += r.off_lane_rows;
        a.assembly.trajectories += r.assembly.trajectories;
        a.assembly.gaps += r.assembly.gaps;
        a.assembly.backward += r.assembly.backward;
        a.assembly.duplicates += r.assembly.duplicates;
        a.assembly.skipped_rows += r.assembly.skipped_rows;
    }
}

/// The result of an extraction.
#[derive(Debug, Clone, PartialEq)]
pub struct Extraction {
    pub windows: Vec<Window>,
    pub lane_changes: Vec<LaneChange>,
    pub trajectories: Vec<TrajectoryInfo>,
    pub lanes: Vec<SourceLanes>,
    pub stats: ExtractStats,
    /// Frames per second of each source (the time base of lane changes' frames).
    pub frame_rates: BTreeMap<String, f64>,
}

/// Windows per class and lane changes per direction of one split.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitSummary {
    /// Windows of label keep, left, right.
    pub windows: [u64; N_CLASSES],
    /// Lane changes to the left and to the right.
    pub lane_changes_left: u64,
    pub lane_changes_right: u64,
}

/// Per split (train, val, test) and for lane changes without a split (random window split).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Summary {
    pub train: SplitSummary,
    pub val: SplitSummary,
    pub test: SplitSummary,
    /// Lane changes of a random window split (they belong to no split): left, right.
    pub unsplit_lane_changes: [u64; 2],
}

impl Summary {
    /// The summary of `split`.
    pub fn of(&self, split: Split) -> &SplitSummary {
        match split {
            Split::Train => &self.train,
            Split::Val => &self.val,
            Split::Test => &self.test,
        }
    }

    fn of_mut(&mut self, split: Split) -> &mut SplitSummary {
        match split {
            Split::Train => &mut self.train,
            Split::Val => &mut self.val,
            Split::Test => &mut self.test,
        }
    }
}

impl Extraction {
    /// Windows per class and lane changes per direction, per split.
    pub fn summary(&self) -> Summary {
        let mut s = Summary::default();
        for w in &self.windows {
            s.of_mut(w.split).windows[w.label.index()] += 1;
        }
        for c in &self.lane_changes {
            let left = c.direction == Label::Left;
            match c.split {
                Some(split) => {
                    let t = s.of_mut(split);
                    if left {
                        t.lane_changes_left += 1;
                    } else {
                        t.lane_changes_right += 1;
                    }
                }
                None => s.unsplit_lane_changes[usize::from(!left)] += 1,
            }
        }
        s
    }
}

/// Accumulates the per-trajectory results.
#[derive(Default)]
pub(crate) struct Collector {
    pub windows: Vec<Window>,
    pub lane_changes: Vec<LaneChange>,
    pub trajectories: Vec<TrajectoryInfo>,
    pub window_stats: WindowStats,
    pub crossings: u64,
    pub frame_rates: BTreeMap<String, f64>,
}

impl Collector {
    /// Lane changes and windows of one trajectory.
    pub fn take(&mut self, traj: &Trajectory, cfg: &ExtractConfig) {
        let events = lanechange::detect(traj, &cfg.lane_change);
        self.crossings += events.crossings.len() as u64;
        windowing::windows_into(
            traj,
            &events,
            &cfg.window,
            &mut self.window_stats,
            &mut self.windows,
        );
        self.lane_changes.extend(events.changes);
        self.trajectories.push(TrajectoryInfo::from(traj));
        self.frame_rates
            .entry(traj.source.clone())
            .or_insert(traj.frame_rate);
    }

    /// Assigns the splits and returns the extraction.
    pub fn finish(
        mut self,
        cfg: &ExtractConfig,
        lanes: Vec<SourceLanes>,
        mut stats: ExtractStats,
    ) -> Result<Extraction, DataError> {
        split::assign(
            &cfg.split,
            &self.trajectories,
            &mut self.windows,
            &mut self.lane_changes,
        )
        .map_err(|e| invalid("split", e.to_string()))?;
        stats.windows = self.window_stats;
        stats.crossings = self.crossings;
        if stats.windows.dropped_non_finite > 0 {
            tracing::warn!(
                "{} windows dropped: a feature is beyond ±3.4e38 (not a finite f32)",
                stats.windows.dropped_non_finite
            );
        }
        Ok(Extraction {
            windows: self.windows,
            lane_changes: self.lane_changes,
            trajectories: self.trajectories,
            lanes,
            stats,
            frame_rates: self.frame_rates,
        })
    }
}

/// Extracts windows from NGSIM files (each file is one source, named by its stem).
/// `on_file` is called after each file (for progress).
pub fn extract_ngsim_with(
    paths: &[PathBuf],
    cfg: &ExtractConfig,
    on_file: &mut dyn FnMut(&Path),
) -> Result<Extraction, DataError> {
    cfg.validate()?;
    let opts = cfg.ngsim_options();
    let mut collector = Collector::default();
    let mut stats = ExtractStats::default();
    let mut lanes = Vec::new();
    for path in paths {
        let file_lanes = ngsim::lanes(path, &opts)?;
        let read = ngsim::read(path, &opts, &file_lanes, &mut |t| collector.take(&t, cfg))?;
        log_read(path, &read);
        stats.add_read(&read);
        lanes.push(SourceLanes {
            source: ngsim::source_name(path),
            direction: None,
            method: file_lanes.method.clone(),
            centres_m: file_lanes.centres_m(),
        });
        on_file(path);
    }
    collector.finish(cfg, lanes, stats)
}

/// Extracts windows from highD recordings (see [`crate::highd::recordings`] for `inputs`); each
/// recording is one source, named by its id (`01`). `on_file` is called after each recording.
pub fn extract_highd_with(
    inputs: &[PathBuf],
    cfg: &ExtractConfig,
    on_file: &mut dyn FnMut(&Path),
) -> Result<Extraction, DataError> {
    cfg.validate()?;
    let mut collector = Collector::default();
    let mut stats = ExtractStats::default();
    let mut lanes = Vec::new();
    for rec in crate::highd::recordings(inputs)? {
        let read = crate::highd::read(&rec, &mut |t| collector.take(&t, cfg))?;
        log_read(&rec.tracks, &read.stats);
        stats.add_read(&read.stats);
        stats.lane_id_disagreements += read.lane_id_disagreements;
        let source = format!("{:02}", read.meta.id);
        let mut upper = read.meta.upper_lane_markings.clone();
        let mut lower = read.meta.lower_lane_markings.clone();
        for (dir, m) in [(1u8, &mut upper), (2u8, &mut lower)] {
            m.sort_by(f64::total_cmp);
            lanes.push(SourceLanes {
                source: source.clone(),
                direction: Some(dir),
                method: "highD lane markings".into(),
                centres_m: m.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect(),
            });
        }
        on_file(&rec.tracks);
    }
    collector.finish(cfg, lanes, stats)
}

/// [`extract_highd_with`] without progress.
pub fn extract_highd(inputs: &[PathBuf], cfg: &ExtractConfig) -> Result<Extraction, DataError> {
    extract_highd_with(inputs, cfg, &mut |_| {})
}

/// [`extract_ngsim_with`] without progress.
pub fn extract_ngsim(paths: &[PathBuf], cfg: &ExtractConfig) -> Result<Extraction, DataError> {
    extract_ngsim_with(paths, cfg, &mut |_| {})
}

pub(crate) fn log_read(path: &Path, r: &ReadStats) {
    let a = &r.assembly;
    tracing::info!(
        "{}: {} rows, {} trajectories",
        path.display(),
        r.rows,
        a.trajectories
    );
    if r.non_finite_rows > 0 || r.off_lane_rows > 0 {
        tracing::warn!(
            "{}: skipped {} rows with NaN/infinite values and {} rows off the lanes",
            path.display(),
            r.non_finite_rows,
            r.off_lane_rows
        );
    }
    if a.gaps + a.backward + a.duplicates > 0 {
        tracing::warn!(
            "{}: trajectories split at {} gaps, {} backward and {} duplicate frames",
            path.display(),
            a.gaps,
            a.backward,
            a.duplicates
        );
    }
}

/// The sidecar file of a windows CSV: `<out>.meta.ron` (e.g. `w.csv` -> `w.csv.meta.ron`).
pub fn meta_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_os_string();
    s.push(".meta.ron");
    PathBuf::from(s)
}

/// What the sidecar records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtractMeta {
    /// Format version of this file.
    pub version: u32,
    /// `highd` or `ngsim`.
    pub format: String,
    pub inputs: Vec<String>,
    pub config: ExtractConfig,
    pub lanes: Vec<SourceLanes>,
    pub stats: ExtractStats,
    pub summary: Summary,
    /// Every lane change found, with its split (t_s, t_c, lanes, direction).
    pub lane_changes: Vec<LaneChange>,
    pub windows: usize,
    /// Frames per second of each source (absent in sidecars written before it was recorded).
    #[serde(default)]
    pub frame_rates: BTreeMap<String, f64>,
}

impl ExtractMeta {
    /// The sidecar's current format version.
    pub const VERSION: u32 = 1;

    /// The record of `x`, extracted from `inputs` in `format` with `config`.
    pub fn new(format: &str, inputs: &[PathBuf], config: &ExtractConfig, x: &Extraction) -> Self {
        ExtractMeta {
            version: Self::VERSION,
            format: format.to_string(),
            inputs: inputs.iter().map(|p| p.display().to_string()).collect(),
            config: config.clone(),
            lanes: x.lanes.clone(),
            stats: x.stats,
            summary: x.summary(),
            lane_changes: x.lane_changes.clone(),
            windows: x.windows.len(),
            frame_rates: x.frame_rates.clone(),
        }
    }
}

/// The input files of `meta` (NGSIM files; highD recordings' three files).
fn input_files(meta: &ExtractMeta) -> Vec<PathBuf> {
    let inputs: Vec<PathBuf> = meta.inputs.iter().map(PathBuf::from).collect();
    if meta.format == "highd" {
        crate::highd::recordings(&inputs)
            .map(|r| {
                r.into_iter()
                    .flat_map(|p| [p.tracks, p.tracks_meta, p.recording_meta])
                    .collect()
            })
            .unwrap_or(inputs)
    } else {
        inputs
    }
}

/// Refuses to write `out` when it is one of the inputs (the same file, by whatever path).
fn refuse_input(out: &Path, inputs: &[PathBuf]) -> Result<(), DataError> {
    let Ok(o) = std::fs::canonicalize(out) else {
        return Ok(());
    };
    for input in inputs {
        if std::fs::canonicalize(input).is_ok_and(|i| i == o) {
            return Err(DataError::Inconsistent {
                path: out.to_path_buf(),
                message: format!(
                    "is an input of this extraction ({}): not overwritten; choose another \
                     output path",
                    input.display()
                ),
            });
        }
    }
    Ok(())
}

/// Writes the windows CSV at `out` and its sidecar [`meta_path`], both atomically. Neither may
/// be one of the inputs recorded in `meta` (refused, naming both).
pub fn write_outputs(out: &Path, x: &Extraction, meta: &ExtractMeta) -> Result<(), DataError> {
    let inputs = input_files(meta);
    refuse_input(out, &inputs)?;
    refuse_input(&meta_path(out), &inputs)?;
    crate::write_windows_csv(out, &x.windows)?;
    let path = meta_path(out);
    let text = ron::ser::to_string_pretty(meta, ron::ser::PrettyConfig::default())
        .map_err(|e| DataError::io(&path, std::io::Error::other(e)))?;
    crate::io::write_atomic(&path, |w| {
        w.write_all(text.as_bytes())
            .map_err(|e| DataError::io(&path, e))
    })
}

/// Reads a sidecar written by [`write_outputs`].
pub fn read_meta(path: &Path) -> Result<ExtractMeta, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    ron::from_str(&text).map_err(|e| DataError::Inconsistent {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
