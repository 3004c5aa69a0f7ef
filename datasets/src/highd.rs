//! highD reader (DESIGN §2.1): a recording is `NN_tracks.csv`, `NN_tracksMeta.csv` and
//! `NN_recordingMeta.csv`, read with every column ([`TrackRow`], [`TrackMeta`],
//! [`RecordingMeta`]); tracks are streamed row by row.
//!
//! Geometry: `x, y` are the upper-left corner of the bounding box in image coordinates (y points
//! down), `width` is the vehicle's length and `height` its width, so the centre is
//! `(x + width/2, y + height/2)`. `drivingDirection` 1 = upper lanes travelling towards −x,
//! 2 = lower lanes towards +x. The driver's left is −y for direction 2 and +y for direction 1,
//! hence with `s = +1` for direction 1 and `s = −1` for direction 2:
//!
//! `lat = s·y_c`, `vy = s·yVelocity`, `ay = s·yAcceleration`, `vx = −s·xVelocity`,
//! `ax = −s·xAcceleration`, `dy = lat − lane centre`.
//!
//! Lanes come from the markings of the vehicle's direction (`upperLaneMarkings` for 1,
//! `lowerLaneMarkings` for 2): lane `k` lies between consecutive markings, centre midway, index 0
//! the driver's leftmost (next to the median). `laneId` is not used for the lane (its numbering
//! spans both directions); its changes are compared with the derived lane's and disagreements
//! counted. A centre outside its direction's lanes is off the lanes (row skipped, counted, the
//! trajectory split), as are rows with a non-finite position, size, speed or acceleration.
//!
//! The three files must agree: every track id in `tracks` is in `tracksMeta`, each id's rows are
//! `numFrames` frames from `initialFrame` to `finalFrame`, `tracksMeta` has `numVehicles` rows,
//! and the recording id matches the file names; otherwise the error names the files and id.
//! `frameRate` must lie in 1-1000 Hz and frame numbers within `±10^9` ([`crate::limits`]). An
//! input that is not one of a recording's three files (an NGSIM file, say) is refused with what
//! highD input is, and a recording with a file missing names every missing file.

use crate::DataError;
use crate::features::Observation;
use crate::lanes::LaneLayout;
use crate::ngsim::ReadStats;
use crate::text::{self, Rows};
use crate::track::{Trajectory, TrajectoryAssembler};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The three files of one recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HighdPaths {
    /// The recording number in the file names (`NN`).
    pub number: Option<u32>,
    pub tracks: PathBuf,
    pub tracks_meta: PathBuf,
    pub recording_meta: PathBuf,
}

impl HighdPaths {
    /// The files of the recording with prefix `prefix` (`DIR/NN`).
    pub fn from_prefix(prefix: &Path) -> Self {
        let with = |suffix: &str| {
            let mut s = prefix.as_os_str().to_os_string();
            s.push(suffix);
            PathBuf::from(s)
        };
        let number = prefix
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.parse().ok());
        HighdPaths {
            number,
            tracks: with("_tracks.csv"),
            tracks_meta: with("_tracksMeta.csv"),
            recording_meta: with("_recordingMeta.csv"),
        }
    }
}

const SUFFIXES: [&str; 3] = ["_tracks.csv", "_tracksMeta.csv", "_recordingMeta.csv"];

/// The recordings named by `inputs`: a directory (every `NN_tracks.csv` in it, by number), one
/// of a recording's three files, or a prefix `DIR/NN`.
pub fn recordings(inputs: &[PathBuf]) -> Result<Vec<HighdPaths>, DataError> {
    let mut out = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found: Vec<(u32, PathBuf)> = Vec::new();
            for entry in std::fs::read_dir(input).map_err(|e| DataError::io(input, e))? {
                let entry = entry.map_err(|e| DataError::io(input, e))?;
                let name = entry.file_name();
                let Some(name) = name.to_str() else { continue };
                if let Some(n) = name.strip_suffix("_tracks.csv")
                    && let Ok(num) = n.parse::<u32>()
                {
                    found.push((num, input.join(n)));
                }
            }
            if found.is_empty() {
                return Err(DataError::Empty {
                    path: input.clone(),
                    what: "no highD recording (NN_tracks.csv) in this directory".into(),
                });
            }
            found.sort();
            out.extend(found.into_iter().map(|(_, p)| HighdPaths::from_prefix(&p)));
            continue;
        }
        let name = input.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let prefix = match SUFFIXES.iter().find_map(|s| name.strip_suffix(s)) {
            Some(p) => input.with_file_name(p),
            None if input.is_file() || input.extension().is_some() => {
                return Err(not_highd(input));
            }
            None => input.clone(),
        };
        let paths = HighdPaths::from_prefix(&prefix);
        paths.check_complete(input)?;
        out.push(paths);
    }
    Ok(out)
}

/// What highD input is, as error messages say it.
const HIGHD_INPUT: &str = "highD input is a recording's `NN_tracks.csv` (with `NN_tracksMeta.csv` \
     and `NN_recordingMeta.csv` beside it), the prefix `DIR/NN` of those three files, or a \
     directory holding recordings";

/// The error for an input that is not one of a highD recording's files.
fn not_highd(input: &Path) -> DataError {
    let mut message = format!("not a highD tracks file: {HIGHD_INPUT}");
    if !input.exists() {
        message += " (and there is no such file)";
    } else if let Some(first) = first_line(input) {
        let names: Vec<&str> = first
            .split([',', ' ', '\t'])
            .map(|f| f.trim().trim_matches('"'))
            .collect();
        let has = |c: &str| names.iter().any(|n| n.eq_ignore_ascii_case(c));
        if has("Vehicle_ID") && has("Frame_ID") {
            message += "; its header names NGSIM's columns (Vehicle_ID, Frame_ID): it looks like \
                        an NGSIM trajectory file, which the NGSIM reader reads";
        }
    }
    DataError::Inconsistent {
        path: input.to_path_buf(),
        message,
    }
}

/// The first line of `path` (at most 64 KiB of it), without a UTF-8 byte-order mark.
fn first_line(path: &Path) -> Option<String> {
    use std::io::{BufRead, Read};
    let file = std::fs::File::open(path).ok()?;
    let mut line = Vec::new();
    std::io::BufReader::new(file.take(1 << 16))
        .read_until(b'\n', &mut line)
        .ok()?;
    let text = String::from_utf8_lossy(&line);
    Some(text.trim_start_matches('\u{feff}').trim_end().to_string())
}

impl HighdPaths {
    /// Checks that the three files exist, naming the missing ones (`input` is what was given).
    fn check_complete(&self, input: &Path) -> Result<(), DataError> {
        let missing: Vec<String> = [&self.tracks, &self.tracks_meta, &self.recording_meta]
            .iter()
            .filter(|p| !p.is_file())
            .map(|p| {
                p.file_name()
                    .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into())
            })
            .collect();
        if missing.is_empty() {
            return Ok(());
        }
        let dir = self
            .tracks
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        Err(DataError::Inconsistent {
            path: input.to_path_buf(),
            message: format!(
                "incomplete highD recording: {} not found in {} ({HIGHD_INPUT})",
                missing.join(", "),
                dir.display()
            ),
        })
    }
}

/// `NN_recordingMeta.csv`, every column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingMeta {
    pub id: u32,
    pub frame_rate: f64,
    pub location_id: i64,
    pub speed_limit: f64,
    pub month: String,
    pub week_day: String,
    pub start_time: String,
    pub duration: f64,
    pub total_driven_distance: f64,
    pub total_driven_time: f64,
    pub num_vehicles: u64,
    pub num_cars: u64,
    pub num_trucks: u64,
    /// y of the upper lanes' markings (m, image coordinates).
    pub upper_lane_markings: Vec<f64>,
    /// y of the lower lanes' markings (m, image coordinates).
    pub lower_lane_markings: Vec<f64>,
}

/// One row of `NN_tracksMeta.csv`, every column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackMeta {
    pub id: u64,
    pub width: f64,
    pub height: f64,
    pub initial_frame: i64,
    pub final_frame: i64,
    pub num_frames: u64,
    pub class: String,
    /// 1 = upper lanes towards −x, 2 = lower lanes towards +x.
    pub driving_direction: u8,
    pub traveled_distance: f64,
    pub min_x_velocity: f64,
    pub max_x_velocity: f64,
    pub mean_x_velocity: f64,
    pub min_dhw: f64,
    pub min_thw: f64,
    pub min_ttc: f64,
    pub num_lane_changes: i64,
}

/// One row of `NN_tracks.csv`, every column (ids of neighbours: 0 = none).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackRow {
    pub frame: i64,
    pub id: u64,
    pub x: f64,
    pub y: f64,
    pub width: f64,
    pub height: f64,
    pub x_velocity: f64,
    pub y_velocity: f64,
    pub x_acceleration: f64,
    pub y_acceleration: f64,
    pub front_sight_distance: f64,
    pub back_sight_distance: f64,
    pub dhw: f64,
    pub thw: f64,
    pub ttc: f64,
    pub preceding_x_velocity: f64,
    pub preceding_id: i64,
    pub following_id: i64,
    pub left_preceding_id: i64,
    pub left_alongside_id: i64,
    pub left_following_id: i64,
    pub right_preceding_id: i64,
    pub right_alongside_id: i64,
    pub right_following_id: i64,
    pub lane_id: i64,
}

impl TrackRow {
    /// True if every value the features use (position, size, speeds, accelerations) is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.x,
            self.y,
            self.width,
            self.height,
            self.x_velocity,
            self.y_velocity,
            self.x_acceleration,
            self.y_acceleration,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    /// The bounding-box centre (x, y) in image coordinates.
    pub fn centre(&self) -> (f64, f64) {
        (self.x + 0.5 * self.width, self.y + 0.5 * self.height)
    }
}

/// The columns of `NN_tracks.csv`, in highD's order.
pub const TRACK_COLUMNS: [&str; 25] = [
    "frame",
    "id",
    "x",
    "y",
    "width",
    "height",
    "xVelocity",
    "yVelocity",
    "xAcceleration",
    "yAcceleration",
    "frontSightDistance",
    "backSightDistance",
    "dhw",
    "thw",
    "ttc",
    "precedingXVelocity",
    "precedingId",
    "followingId",
    "leftPrecedingId",
    "leftAlongsideId",
    "leftFollowingId",
    "rightPrecedingId",
    "rightAlongsideId",
    "rightFollowingId",
    "laneId",
];

/// The columns of `NN_tracksMeta.csv`.
pub const TRACK_META_COLUMNS: [&str; 16] = [
    "id",
    "width",
    "height",
    "initialFrame",
    "finalFrame",
    "numFrames",
    "class",
    "drivingDirection",
    "traveledDistance",
    "minXVelocity",
    "maxXVelocity",
    "meanXVelocity",
    "minDHW",
    "minTHW",
    "minTTC",
    "numLaneChanges",
];

/// The columns of `NN_recordingMeta.csv`.
pub const RECORDING_META_COLUMNS: [&str; 15] = [
    "id",
    "frameRate",
    "locationId",
    "speedLimit",
    "month",
    "weekDay",
    "startTime",
    "duration",
    "totalDrivenDistance",
    "totalDrivenTime",
    "numVehicles",
    "numCars",
    "numTrucks",
    "upperLaneMarkings",
    "lowerLaneMarkings",
];

/// Opens `path` and maps each of `names` to its column, naming the first missing one.
fn open_columns<const N: usize>(
    path: &Path,
    names: &[&str; N],
) -> Result<(Rows, [usize; N]), DataError> {
    let (rows, header) = text::open(path)?;
    let mut idx = [0usize; N];
    for (slot, name) in idx.iter_mut().zip(names) {
        *slot = header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| DataError::missing_column(path, rows.line(), name, &header))?;
    }
    Ok((rows, idx))
}

fn string(rows: &Rows, i: usize) -> String {
    String::from_utf8_lossy(rows.field(i)).trim().to_string()
}

fn unsigned(rows: &Rows, i: usize, column: &str) -> Result<u64, DataError> {
    let v = rows.i64(i, column)?;
    u64::try_from(v).map_err(|_| DataError::Parse {
        path: rows.path().to_path_buf(),
        line: rows.line(),
        column: column.into(),
        value: v.to_string(),
        reason: "expected a non-negative integer".into(),
    })
}

fn markings(rows: &Rows, i: usize, column: &str) -> Result<Vec<f64>, DataError> {
    let raw = string(rows, i);
    let values: Option<Vec<f64>> = raw
        .split(';')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match values {
        Some(v) if v.len() >= 2 => Ok(v),
        _ => Err(DataError::Parse {
            path: rows.path().to_path_buf(),
            line: rows.line(),
            column: column.into(),
            value: raw,
            reason: "expected at least two `;`-separated finite y values".into(),
        }),
    }
}

/// Reads `NN_recordingMeta.csv` (exactly one data row).
pub fn read_recording_meta(path: &Path) -> Result<RecordingMeta, DataError> {
    let (mut rows, c) = open_columns(path, &RECORDING_META_COLUMNS)?;
    if !rows.next_row()? {
        return Err(DataError::Empty {
            path: path.to_path_buf(),
            what: "no data row".into(),
        });
    }
    let n = &RECORDING_META_COLUMNS;
    let id = rows.i64(c[0], n[0])?;
    let meta = RecordingMeta {
        id: u32::try_from(id).map_err(|_| DataError::Parse {
            path: path.to_path_buf(),
            line: rows.line(),
            column: n[0].into(),
            value: id.to_string(),
            reason: "expected a non-negative recording id".into(),
        })?,
        frame_rate: rows.f64(c[1], n[1])?,
        location_id: rows.i64(c[2], n[2])?,
        speed_limit: rows.f64(c[3], n[3])?,
        month: string(&rows, c[4]),
        week_day: string(&rows, c[5]),
        start_time: string(&rows, c[6]),
        duration: rows.f64(c[7], n[7])?,
        total_driven_distance: rows.f64(c[8], n[8])?,
        total_driven_time: rows.f64(c[9], n[9])?,
        num_vehicles: unsigned(&rows, c[10], n[10])?,
        num_cars: unsigned(&rows, c[11], n[11])?,
        num_trucks: unsigned(&rows, c[12], n[12])?,
        upper_lane_markings: markings(&rows, c[13], n[13])?,
        lower_lane_markings: markings(&rows, c[14], n[14])?,
    };
    if !crate::limits::frame_rate_in_range(meta.frame_rate) {
        return Err(rows.parse_error(c[1], n[1], crate::limits::FRAME_RATE_TEXT));
    }
    if rows.next_row()? {
        return Err(DataError::Inconsistent {
            path: path.to_path_buf(),
            message: format!("line {}: more than one recording row", rows.line()),
        });
    }
    Ok(meta)
}

/// Reads `NN_tracksMeta.csv`.
pub fn read_tracks_meta(path: &Path) -> Result<Vec<TrackMeta>, DataError> {
    let (mut rows, c) = open_columns(path, &TRACK_META_COLUMNS)?;
    let n = &TRACK_META_COLUMNS;
    let mut out = Vec::new();
    while rows.next_row()? {
        let dir = rows.i64(c[7], n[7])?;
        if dir != 1 && dir != 2 {
            return Err(DataError::Parse {
                path: path.to_path_buf(),
                line: rows.line(),
                column: n[7].into(),
                value: dir.to_string(),
                reason: "expected 1 (upper lanes, −x) or 2 (lower lanes, +x)".into(),
            });
        }
        out.push(TrackMeta {
            id: unsigned(&rows, c[0], n[0])?,
            width: rows.f64(c[1], n[1])?,
            height: rows.f64(c[2], n[2])?,
            initial_frame: rows.frame(c[3], n[3])?,
            final_frame: rows.frame(c[4], n[4])?,
            num_frames: unsigned(&rows, c[5], n[5])?,
            class: string(&rows, c[6]),
            driving_direction: dir as u8,
            traveled_distance: rows.f64(c[8], n[8])?,
            min_x_velocity: rows.f64(c[9], n[9])?,
            max_x_velocity: rows.f64(c[10], n[10])?,
            mean_x_velocity: rows.f64(c[11], n[11])?,
            min_dhw: rows.f64(c[12], n[12])?,
            min_thw: rows.f64(c[13], n[13])?,
            min_ttc: rows.f64(c[14], n[14])?,
            num_lane_changes: rows.i64(c[15], n[15])?,
        });
    }
    if out.is_empty() {
        return Err(DataError::Empty {
            path: path.to_path_buf(),
            what: "no vehicles".into(),
        });
    }
    Ok(out)
}

/// Streams the rows of `NN_tracks.csv`.
pub struct TrackReader {
    rows: Rows,
    c: [usize; 25],
}

impl TrackReader {
    /// Opens `path`, checking that every column is present.
    pub fn open(path: &Path) -> Result<Self, DataError> {
        let (rows, c) = open_columns(path, &TRACK_COLUMNS)?;
        Ok(TrackReader { rows, c })
    }

    /// The next row, or `None` at the end of the file.
    pub fn next_row(&mut self) -> Result<Option<TrackRow>, DataError> {
        if !self.rows.next_row()? {
            return Ok(None);
        }
        let (r, c, n) = (&self.rows, &self.c, &TRACK_COLUMNS);
        let f = |i: usize| r.f64(c[i], n[i]);
        let int = |i: usize| r.i64(c[i], n[i]);
        Ok(Some(TrackRow {
            frame: r.frame(c[0], n[0])?,
            id: unsigned(r, c[1], n[1])?,
            x: f(2)?,
            y: f(3)?,
            width: f(4)?,
            height: f(5)?,
            x_velocity: f(6)?,
            y_velocity: f(7)?,
            x_acceleration: f(8)?,
            y_acceleration: f(9)?,
            front_sight_distance: f(10)?,
            back_sight_distance: f(11)?,
            dhw: f(12)?,
            thw: f(13)?,
            ttc: f(14)?,
            preceding_x_velocity: f(15)?,
            preceding_id: int(16)?,
            following_id: int(17)?,
            left_preceding_id: int(18)?,
            left_alongside_id: int(19)?,
            left_following_id: int(20)?,
            right_preceding_id: int(21)?,
            right_alongside_id: int(22)?,
            right_following_id: int(23)?,
            lane_id: int(24)?,
        }))
    }

    /// The line of the row last read.
    pub fn line(&self) -> u64 {
        self.rows.line()
    }
}

/// The lanes of both directions, in each direction's driver frame.
#[derive(Debug, Clone, PartialEq)]
pub struct HighdLanes {
    /// Direction 1 (upper lanes): `lat = +y`.
    pub upper: LaneLayout,
    /// Direction 2 (lower lanes): `lat = −y`.
    pub lower: LaneLayout,
}

impl HighdLanes {
    /// The lanes of `meta`'s markings.
    pub fn new(meta: &RecordingMeta, path: &Path) -> Result<Self, DataError> {
        let bad = |which: &str| DataError::Inconsistent {
            path: path.to_path_buf(),
            message: format!("{which} must hold at least two distinct markings"),
        };
        let upper = LaneLayout::from_markings(&meta.upper_lane_markings)
            .ok_or_else(|| bad("upperLaneMarkings"))?;
        let lower_lat: Vec<f64> = meta.lower_lane_markings.iter().map(|y| -y).collect();
        let lower =
            LaneLayout::from_markings(&lower_lat).ok_or_else(|| bad("lowerLaneMarkings"))?;
        Ok(HighdLanes { upper, lower })
    }

    /// The sign `s` of the driver frame: +1 for direction 1, −1 for direction 2.
    pub fn sign(direction: u8) -> f64 {
        if direction == 1 { 1.0 } else { -1.0 }
    }

    /// The observation of `row` for a vehicle of `direction`, or `None` off its lanes.
    pub fn observe(&self, row: &TrackRow, direction: u8) -> Option<Observation> {
        let s = Self::sign(direction);
        let (xc, yc) = row.centre();
        let lat = s * yc;
        let layout = if direction == 1 {
            &self.upper
        } else {
            &self.lower
        };
        let (lane, l) = layout.locate(lat)?;
        Some(Observation {
            frame: row.frame,
            lat,
            lane,
            lane_centre: l.centre,
            lon: Some(-s * xc),
            vx: Some(-s * row.x_velocity),
            ax: Some(-s * row.x_acceleration),
            vy: Some(s * row.y_velocity),
            ay: Some(s * row.y_acceleration),
        })
    }
}

/// What reading a recording found.
#[derive(Debug, Clone, PartialEq)]
pub struct HighdRead {
    pub meta: RecordingMeta,
    pub lanes: HighdLanes,
    pub stats: ReadStats,
    /// Frames where the derived lane changed and `laneId` did not, or the reverse.
    pub lane_id_disagreements: u64,
}

struct Seen {
    rows: u64,
    first: i64,
    last: i64,
    prev: Option<(i64, i64, u16)>,
}

/// Streams the trajectories of one recording to `emit`, after checking the metadata files; the
/// per-vehicle row counts and frame ranges are checked against `tracksMeta` at the end.
pub fn read(paths: &HighdPaths, emit: &mut dyn FnMut(Trajectory)) -> Result<HighdRead, DataError> {
    let meta = read_recording_meta(&paths.recording_meta)?;
    if let Some(n) = paths.number
        && n != meta.id
    {
        return Err(DataError::Inconsistent {
            path: paths.recording_meta.clone(),
            message: format!(
                "recording id {} does not match the file name's {n:02}",
                meta.id
            ),
        });
    }
    let lanes = HighdLanes::new(&meta, &paths.recording_meta)?;
    let tracks_meta = read_tracks_meta(&paths.tracks_meta)?;
    if tracks_meta.len() as u64 != meta.num_vehicles {
        return Err(DataError::Inconsistent {
            path: paths.tracks_meta.clone(),
            message: format!(
                "{} vehicles, but {} says numVehicles = {}",
                tracks_meta.len(),
                paths.recording_meta.display(),
                meta.num_vehicles
            ),
        });
    }
    let mut by_id: HashMap<u64, &TrackMeta> = HashMap::with_capacity(tracks_meta.len());
    for t in &tracks_meta {
        if by_id.insert(t.id, t).is_some() {
            return Err(DataError::Inconsistent {
                path: paths.tracks_meta.clone(),
                message: format!("vehicle id {} appears twice", t.id),
            });
        }
    }
    let source = format!("{:02}", meta.id);
    let mut asm = TrajectoryAssembler::new(&source, meta.frame_rate, 2);
    let mut reader = TrackReader::open(&paths.tracks)?;
    let mut stats = ReadStats::default();
    let mut seen: HashMap<u64, Seen> = HashMap::with_capacity(tracks_meta.len());
    let mut disagreements = 0u64;
    while let Some(row) = reader.next_row()? {
        stats.rows += 1;
        let Some(tm) = by_id.get(&row.id) else {
            return Err(DataError::Inconsistent {
                path: paths.tracks.clone(),
                message: format!(
                    "line {}: vehicle id {} is not in {}",
                    reader.line(),
                    row.id,
                    paths.tracks_meta.display()
                ),
            });
        };
        let s = seen.entry(row.id).or_insert(Seen {
            rows: 0,
            first: row.frame,
            last: row.frame,
            prev: None,
        });
        s.rows += 1;
        s.first = s.first.min(row.frame);
        s.last = s.last.max(row.frame);
        if !row.is_finite() {
            stats.non_finite_rows += 1;
            s.prev = None;
            asm.skip_row(row.id, emit);
            continue;
        }
        let Some(obs) = lanes.observe(&row, tm.driving_direction) else {
            stats.off_lane_rows += 1;
            s.prev = None;
            asm.skip_row(row.id, emit);
            continue;
        };
        if let Some((pf, plid, plane)) = s.prev
            && pf + 1 == row.frame
            && (plid != row.lane_id) != (plane != obs.lane)
        {
            disagreements += 1;
        }
        s.prev = Some((row.frame, row.lane_id, obs.lane));
        asm.push(row.id, &obs, emit)
            .map_err(|e| DataError::Inconsistent {
                path: paths.tracks.clone(),
                message: format!("line {} (columns id, frame): {e}", reader.line()),
            })?;
    }
    if stats.rows == 0 {
        return Err(DataError::Empty {
            path: paths.tracks.clone(),
            what: "no data rows".into(),
        });
    }
    for t in &tracks_meta {
        let (rows, first, last) = seen
            .get(&t.id)
            .map_or((0, 0, 0), |s| (s.rows, s.first, s.last));
        if rows != t.num_frames || (rows > 0 && (first != t.initial_frame || last != t.final_frame))
        {
            return Err(DataError::Inconsistent {
                path: paths.tracks.clone(),
                message: format!(
                    "vehicle {}: {rows} rows in frames {first}..={last}, but {} says numFrames = \
                     {} in {}..={}",
                    t.id,
                    paths.tracks_meta.display(),
                    t.num_frames,
                    t.initial_frame,
                    t.final_frame
                ),
            });
        }
    }
    stats.assembly = asm.finish(emit);
    if disagreements > 0 {
        tracing::warn!(
            "{}: {disagreements} frames where laneId and the lane from the markings disagree \
             about a lane change",
            paths.tracks.display()
        );
    }
    Ok(HighdRead {
        meta,
        lanes,
        stats,
        lane_id_disagreements: disagreements,
    })
}
