//! Writes a [`Recording`] as highD's three CSV files, `NN_tracks.csv`, `NN_tracksMeta.csv` and
//! `NN_recordingMeta.csv`, each atomically. Numbers carry two decimals as in highD; tracks rows are
//! sorted by id, then frame; lane markings are `;`-separated. The columns are the reader's
//! ([`crate::highd`]), so writer and reader cannot drift apart.

use super::recording::{Recording, Track};
use crate::DataError;
use crate::highd::{RECORDING_META_COLUMNS, RecordingMeta, TRACK_COLUMNS, TRACK_META_COLUMNS};
use crate::io::write_atomic;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The three files of recording `id` in `dir`: tracks, tracks meta, recording meta.
pub fn highd_paths(dir: &Path, id: u32) -> [PathBuf; 3] {
    [
        dir.join(format!("{id:02}_tracks.csv")),
        dir.join(format!("{id:02}_tracksMeta.csv")),
        dir.join(format!("{id:02}_recordingMeta.csv")),
    ]
}

/// Writes `recording` into `dir` (created if missing) as highD files; returns their paths.
pub fn write_highd(dir: &Path, recording: &Recording) -> Result<[PathBuf; 3], DataError> {
    std::fs::create_dir_all(dir).map_err(|e| DataError::io(dir, e))?;
    let paths = highd_paths(dir, recording.meta.id);
    let [tracks, tracks_meta, recording_meta] = &paths;
    write_atomic(tracks, |w| {
        write_tracks(w, &recording.tracks).map_err(|e| DataError::io(tracks, e))
    })?;
    write_atomic(tracks_meta, |w| {
        write_tracks_meta(w, &recording.tracks).map_err(|e| DataError::io(tracks_meta, e))
    })?;
    write_atomic(recording_meta, |w| {
        write_recording_meta(w, &recording.meta).map_err(|e| DataError::io(recording_meta, e))
    })?;
    Ok(paths)
}

/// A value with two decimals, formatted from its integer number of hundredths (the files' values
/// are already rounded to them; this prints exactly what `{:.2}` would, faster).
struct Cents(f64);

impl std::fmt::Display for Cents {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = (self.0 * 100.0).round() as i64;
        let sign = if c < 0 { "-" } else { "" };
        let a = c.unsigned_abs();
        write!(f, "{sign}{}.{:02}", a / 100, a % 100)
    }
}

fn write_tracks(w: &mut dyn Write, tracks: &[Track]) -> std::io::Result<()> {
    writeln!(w, "{}", TRACK_COLUMNS.join(","))?;
    for r in tracks.iter().flat_map(|t| &t.rows) {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.frame,
            r.id,
            Cents(r.x),
            Cents(r.y),
            Cents(r.width),
            Cents(r.height),
            Cents(r.x_velocity),
            Cents(r.y_velocity),
            Cents(r.x_acceleration),
            Cents(r.y_acceleration),
            Cents(r.front_sight_distance),
            Cents(r.back_sight_distance),
            Cents(r.dhw),
            Cents(r.thw),
            Cents(r.ttc),
            Cents(r.preceding_x_velocity),
            r.preceding_id,
            r.following_id,
            r.left_preceding_id,
            r.left_alongside_id,
            r.left_following_id,
            r.right_preceding_id,
            r.right_alongside_id,
            r.right_following_id,
            r.lane_id
        )?;
    }
    Ok(())
}

fn write_tracks_meta(w: &mut dyn Write, tracks: &[Track]) -> std::io::Result<()> {
    writeln!(w, "{}", TRACK_META_COLUMNS.join(","))?;
    for t in tracks {
        let m = &t.meta;
        writeln!(
            w,
            "{},{:.2},{:.2},{},{},{},{},{},{:.2},{:.2},{:.2},{:.2},{:.2},{:.2},{:.2},{}",
            m.id,
            m.width,
            m.height,
            m.initial_frame,
            m.final_frame,
            m.num_frames,
            m.class,
            m.driving_direction,
            m.traveled_distance,
            m.min_x_velocity,
            m.max_x_velocity,
            m.mean_x_velocity,
            m.min_dhw,
            m.min_thw,
            m.min_ttc,
            m.num_lane_changes
        )?;
    }
    Ok(())
}

/// Lane markings as highD writes them: `;`-separated, two decimals.
fn markings(ys: &[f64]) -> String {
    ys.iter()
        .map(|y| format!("{y:.2}"))
        .collect::<Vec<_>>()
        .join(";")
}

fn write_recording_meta(w: &mut dyn Write, m: &RecordingMeta) -> std::io::Result<()> {
    writeln!(w, "{}", RECORDING_META_COLUMNS.join(","))?;
    writeln!(
        w,
        "{},{},{},{:.2},{},{},{},{:.2},{:.2},{:.2},{},{},{},{},{}",
        m.id,
        m.frame_rate,
        m.location_id,
        m.speed_limit,
        m.month,
        m.week_day,
        m.start_time,
        m.duration,
        m.total_driven_distance,
        m.total_driven_time,
        m.num_vehicles,
        m.num_cars,
        m.num_trucks,
        markings(&m.upper_lane_markings),
        markings(&m.lower_lane_markings)
    )
}
