//! NGSIM trajectory reader (US-101, I-80, ...; DESIGN §2.1).
//!
//! The header names the columns (NGSIM's own names, case-insensitive, any order, comma- or
//! whitespace-separated). A file whose first line is data is read with NGSIM's standard 18
//! columns ([`STANDARD_COLUMNS`]). Required: `Vehicle_ID`, `Frame_ID`, `Local_X`, and `v_Vel` or
//! `Local_Y`; used when present: `v_Acc`, `Lane_ID`. Units are converted from feet to metres.
//!
//! The driver's frame: `Local_X` increases to the right of travel, so `lat = −Local_X` (m) and
//! `dy = centre − Local_X`, `vy = −d(Local_X)/dt` (positive = left). `vx = v_Vel`, `ax = v_Acc`;
//! without them they are estimated from `Local_Y` (and `vx`) by the causal differentiator of
//! [`crate::features`], which always estimates `vy` and `ay` from `Local_X`.
//!
//! Lanes ([`NgsimLanes`]): from `Lane_ID` when present (lane centre = mean `Local_X` of its
//! rows; order left to right by centre, so ramps and auxiliary lanes take their place); else
//! given centres; else inferred from the peaks of the `Local_X` histogram
//! ([`LaneInference::NGSIM_FEET`]), with edges midway between centres and half a lane beyond the
//! outermost ones. Rows outside every lane (shoulders, ramps, auxiliary lanes without a peak) are
//! skipped and counted, and split the trajectory. Rows with a non-finite value in a used column
//! are skipped and counted, and split the trajectory. The first pass (lanes) and the second
//! (trajectories) both stream the file.
//!
//! Rows must be grouped by vehicle (each vehicle's rows in ascending frame order, NGSIM's own
//! order) or in ascending frame order; a file in descending order is refused with the line
//! where it shows ([`crate::track`]). `Frame_ID` must lie within `±10^9`
//! ([`crate::limits::MAX_FRAME`]). The text rules (UTF-8 byte-order mark, blank lines, line
//! ends, quoting) are those of [`crate::text`].

use crate::DataError;
use crate::features::Observation;
use crate::lanes::{LaneInference, LaneLayout, PositionHistogram};
use crate::text::{self, Rows};
use crate::track::{AssemblyStats, Trajectory, TrajectoryAssembler};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Metres per foot.
pub const FT: f64 = 0.3048;

/// The most lanes a file may have (distinct `Lane_ID`s or histogram peaks).
pub const MAX_LANES: usize = 64;

/// NGSIM's column order in its own headerless text files.
pub const STANDARD_COLUMNS: [&str; 18] = [
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_Length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
];

/// Reading options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NgsimOptions {
    /// Frames per second (NGSIM: 10).
    pub frame_rate: f64,
    /// Lane centres in `Local_X` feet; when set, neither `Lane_ID` nor inference is used.
    pub lane_centres_ft: Option<Vec<f64>>,
    /// Lane inference from the `Local_X` histogram (feet).
    pub inference: LaneInference,
    /// Window of the causal differentiator (s), see [`crate::features::slope_samples`].
    pub slope_window_s: f64,
}

impl Default for NgsimOptions {
    fn default() -> Self {
        NgsimOptions {
            frame_rate: 10.0,
            lane_centres_ft: None,
            inference: LaneInference::NGSIM_FEET,
            slope_window_s: 0.6,
        }
    }
}

/// Where the columns are.
#[derive(Debug, Clone, Copy)]
struct Columns {
    vehicle: usize,
    frame: usize,
    local_x: usize,
    local_y: Option<usize>,
    v_vel: Option<usize>,
    v_acc: Option<usize>,
    lane_id: Option<usize>,
}

/// How the lanes of a file were found, and their centres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NgsimLanes {
    /// `"Lane_ID"`, `"given"` or `"inferred from Local_X peaks"`.
    pub method: String,
    /// Lane centres in `Local_X` feet, left to right.
    pub centres_ft: Vec<f64>,
    /// With `Lane_ID`: the id of each lane of `centres_ft`.
    pub lane_ids: Vec<i64>,
}

impl NgsimLanes {
    /// Lane centres in metres of `Local_X`, left to right.
    pub fn centres_m(&self) -> Vec<f64> {
        self.centres_ft.iter().map(|c| c * FT).collect()
    }
}

/// Counts of one pass over a file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReadStats {
    /// Data rows read.
    pub rows: u64,
    /// Rows skipped because a used value was NaN or infinite.
    pub non_finite_rows: u64,
    /// Rows skipped because the vehicle centre was outside every lane.
    pub off_lane_rows: u64,
    pub assembly: AssemblyStats,
}

fn find(header: &[String], name: &str) -> Option<usize> {
    header.iter().position(|h| h.eq_ignore_ascii_case(name))
}

fn open(path: &Path) -> Result<(Rows, Columns, bool), DataError> {
    let (mut rows, mut header) = text::open(path)?;
    let header_line = rows.line();
    let headerless = header
        .first()
        .is_some_and(|h| text::parse_f64(h.as_bytes()).is_some());
    if headerless {
        if header.len() != STANDARD_COLUMNS.len() {
            return Err(DataError::Record {
                path: path.to_path_buf(),
                line: header_line,
                message: format!(
                    "the first line is data with {} fields, not a header; a file without a \
                     header must have NGSIM's 18 standard columns ({}, ...)",
                    header.len(),
                    STANDARD_COLUMNS[..4].join(", ")
                ),
            });
        }
        header = STANDARD_COLUMNS.iter().map(|s| s.to_string()).collect();
        // Re-open so that the first line is read as data.
        let (again, _) = text::open_headerless(path)?;
        rows = again;
    }
    let need = |name: &str| {
        find(&header, name)
            .ok_or_else(|| DataError::missing_column(path, header_line, name, &header))
    };
    let columns = Columns {
        vehicle: need("Vehicle_ID")?,
        frame: need("Frame_ID")?,
        local_x: need("Local_X")?,
        local_y: find(&header, "Local_Y"),
        v_vel: find(&header, "v_Vel"),
        v_acc: find(&header, "v_Acc"),
        lane_id: find(&header, "Lane_ID"),
    };
    if columns.v_vel.is_none() && columns.local_y.is_none() {
        return Err(DataError::missing_column(
            path,
            header_line,
            "v_Vel (or Local_Y to estimate it)",
            &header,
        ));
    }
    Ok((rows, columns, headerless))
}

/// First pass: the lanes of `path` (see the module docs).
pub fn lanes(path: &Path, opts: &NgsimOptions) -> Result<NgsimLanes, DataError> {
    if let Some(c) = &opts.lane_centres_ft {
        let mut c = c.clone();
        c.sort_by(f64::total_cmp);
        if c.len() < 2 || c.iter().any(|v| !v.is_finite()) {
            return Err(DataError::Inconsistent {
                path: path.to_path_buf(),
                message: format!("need at least two finite lane centres, got {c:?}"),
            });
        }
        return Ok(NgsimLanes {
            method: "given".into(),
            centres_ft: c,
            lane_ids: Vec::new(),
        });
    }
    let (mut rows, cols, _) = open(path)?;
    let mut hist = PositionHistogram::new(opts.inference.bin);
    let mut by_id: BTreeMap<i64, (f64, u64)> = BTreeMap::new();
    let mut n = 0u64;
    while rows.next_row()? {
        n += 1;
        let x = rows.f64(cols.local_x, "Local_X")?;
        if !x.is_finite() {
            continue;
        }
        match cols.lane_id {
            Some(l) => {
                let id = rows.i64(l, "Lane_ID")?;
                let e = by_id.entry(id).or_insert((0.0, 0));
                e.0 += x;
                e.1 += 1;
            }
            None => {
                hist.add(x);
            }
        }
    }
    if n == 0 {
        return Err(DataError::Empty {
            path: path.to_path_buf(),
            what: "no data rows".into(),
        });
    }
    let (method, centres_ft, lane_ids) = if cols.lane_id.is_some() {
        let mut lanes: Vec<(f64, i64)> = by_id
            .iter()
            .map(|(id, (sum, count))| (sum / *count as f64, *id))
            .collect();
        lanes.sort_by(|a, b| a.0.total_cmp(&b.0));
        (
            "Lane_ID".to_string(),
            lanes.iter().map(|l| l.0).collect(),
            lanes.iter().map(|l| l.1).collect(),
        )
    } else {
        (
            "inferred from Local_X peaks".to_string(),
            hist.peaks(&opts.inference),
            Vec::new(),
        )
    };
    if lane_ids.len() > MAX_LANES {
        return Err(DataError::Inconsistent {
            path: path.to_path_buf(),
            message: format!(
                "{} distinct Lane_ID values: not lanes of one road (at most {MAX_LANES})",
                lane_ids.len()
            ),
        });
    }
    if cols.lane_id.is_none() && centres_ft.len() < 2 {
        return Err(DataError::Inconsistent {
            path: path.to_path_buf(),
            message: format!(
                "cannot infer lanes: the Local_X histogram of {} positions has {} peak(s); \
                 give the lane centres instead",
                hist.total(),
                centres_ft.len()
            ),
        });
    }
    if hist.rejected() > 0 {
        tracing::warn!(
            "{}: {} Local_X values far outside the others ignored for lane inference",
            path.display(),
            hist.rejected()
        );
    }
    tracing::info!(
        "{}: lanes {method}: centres {} ft",
        path.display(),
        centres_ft
            .iter()
            .map(|c| format!("{c:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(NgsimLanes {
        method,
        centres_ft,
        lane_ids,
    })
}

enum LaneMap {
    Positions(LaneLayout),
    Ids(BTreeMap<i64, (u16, f64)>),
}

/// The source name of a file: its stem.
pub fn source_name(path: &Path) -> String {
    path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// Second pass: streams the trajectories of `path` to `emit` (each as soon as it is complete).
pub fn read(
    path: &Path,
    opts: &NgsimOptions,
    lanes: &NgsimLanes,
    emit: &mut dyn FnMut(Trajectory),
) -> Result<ReadStats, DataError> {
    if !crate::limits::frame_rate_in_range(opts.frame_rate) {
        return Err(DataError::InvalidParameter {
            name: "frame-rate".into(),
            message: format!(
                "{}, got {}",
                crate::limits::FRAME_RATE_TEXT,
                opts.frame_rate
            ),
        });
    }
    let (mut rows, cols, _) = open(path)?;
    let use_ids = cols.lane_id.is_some() && !lanes.lane_ids.is_empty();
    let map = if use_ids {
        LaneMap::Ids(
            lanes
                .lane_ids
                .iter()
                .zip(&lanes.centres_ft)
                .enumerate()
                .map(|(i, (id, c))| (*id, (i as u16, -c * FT)))
                .collect(),
        )
    } else {
        let lat: Vec<f64> = lanes.centres_ft.iter().map(|c| -c * FT).collect();
        LaneMap::Positions(LaneLayout::from_centres(&lat).ok_or_else(|| {
            DataError::Inconsistent {
                path: path.to_path_buf(),
                message: "need at least two lane centres".into(),
            }
        })?)
    };
    let window = crate::features::slope_samples(opts.slope_window_s, opts.frame_rate);
    let mut asm = TrajectoryAssembler::new(&source_name(path), opts.frame_rate, window);
    let mut stats = ReadStats::default();
    while rows.next_row()? {
        stats.rows += 1;
        let id_raw = rows.i64(cols.vehicle, "Vehicle_ID")?;
        let id = u64::try_from(id_raw).map_err(|_| DataError::Parse {
            path: path.to_path_buf(),
            line: rows.line(),
            column: "Vehicle_ID".into(),
            value: id_raw.to_string(),
            reason: "expected a non-negative id".into(),
        })?;
        let frame = rows.frame(cols.frame, "Frame_ID")?;
        let x = rows.f64(cols.local_x, "Local_X")?;
        let lon = cols.local_y.map(|c| rows.f64(c, "Local_Y")).transpose()?;
        let vel = cols.v_vel.map(|c| rows.f64(c, "v_Vel")).transpose()?;
        let acc = cols.v_acc.map(|c| rows.f64(c, "v_Acc")).transpose()?;
        let finite = x.is_finite()
            && lon.is_none_or(f64::is_finite)
            && vel.is_none_or(f64::is_finite)
            && acc.is_none_or(f64::is_finite);
        if !finite {
            stats.non_finite_rows += 1;
            asm.skip_row(id, emit);
            continue;
        }
        let lat = -x * FT;
        let lane = match &map {
            LaneMap::Positions(layout) => layout.locate(lat).map(|(i, l)| (i, l.centre)),
            LaneMap::Ids(ids) => {
                let lane_id = rows.i64(cols.lane_id.unwrap_or(0), "Lane_ID")?;
                ids.get(&lane_id).copied()
            }
        };
        let Some((lane, lane_centre)) = lane else {
            stats.off_lane_rows += 1;
            asm.skip_row(id, emit);
            continue;
        };
        let obs = Observation {
            frame,
            lat,
            lane,
            lane_centre,
            lon: lon.map(|v| v * FT),
            vx: vel.map(|v| v * FT),
            ax: if vel.is_some() {
                acc.map(|v| v * FT)
            } else {
                None
            },
            vy: None,
            ay: None,
        };
        asm.push(id, &obs, emit)
            .map_err(|e| DataError::Inconsistent {
                path: path.to_path_buf(),
                message: format!("line {} (columns Vehicle_ID, Frame_ID): {e}", rows.line()),
            })?;
    }
    if stats.rows == 0 {
        return Err(DataError::Empty {
            path: path.to_path_buf(),
            what: "no data rows".into(),
        });
    }
    stats.assembly = asm.finish(emit);
    Ok(stats)
}
