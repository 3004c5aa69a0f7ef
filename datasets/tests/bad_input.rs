//! Bad input: every case gets a clear error naming the file (and line and column where they
//! apply) or a documented, counted skip. Nothing panics.

mod common;

use common::{changing_vehicles, write_recording};
use proptest::prelude::*;
use spikelane_datasets::extract::{ExtractConfig, extract_highd, extract_ngsim};
use spikelane_datasets::ngsim::{self, NgsimOptions};
use spikelane_datasets::{DataError, highd};
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn ngsim_opts() -> NgsimOptions {
    NgsimOptions {
        lane_centres_ft: Some(vec![6.0, 18.0, 30.0]),
        ..NgsimOptions::default()
    }
}

/// Rows `id,frame,x,y,vel,acc` -> trajectories (vehicle, first, last) and the read counts.
/// (vehicle, first frame, last frame) of each trajectory.
type Spans = Vec<(String, i64, i64)>;

fn read_ngsim(text: &str) -> Result<(Spans, ngsim::ReadStats), DataError> {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "n.csv", text);
    let opts = ngsim_opts();
    let lanes = ngsim::lanes(&p, &opts)?;
    let mut t = Vec::new();
    let stats = ngsim::read(&p, &opts, &lanes, &mut |tr| {
        t.push((tr.vehicle.clone(), tr.first_frame(), tr.last_frame()))
    })?;
    t.sort();
    Ok((t, stats))
}

const HEADER: &str = "Vehicle_ID,Frame_ID,Local_X,Local_Y,v_Vel,v_Acc\n";

#[test]
fn missing_file_names_the_path() {
    let err = extract_ngsim(
        &["/nonexistent/us101.csv".into()],
        &ExtractConfig::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("/nonexistent/us101.csv"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let err = extract_highd(&[dir.path().join("07")], &ExtractConfig::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("07_recordingMeta.csv"), "{err}");
    let err = extract_highd(&[dir.path().to_path_buf()], &ExtractConfig::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("no highD recording"), "{err}");
}

#[test]
fn missing_column_is_named() {
    let err = read_ngsim("Vehicle_ID,Frame_ID,Local_Y,v_Vel\n1,1,2,3\n").unwrap_err();
    assert!(
        matches!(&err, DataError::MissingColumn { column, .. } if column == "Local_X"),
        "{err}"
    );
    let err = read_ngsim("Vehicle_ID,Frame_ID,Local_X\n1,1,2\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("v_Vel"), "{err}");

    let dir = tempfile::tempdir().unwrap();
    let paths = write_recording(dir.path(), &changing_vehicles());
    let text = std::fs::read_to_string(&paths.tracks).unwrap();
    std::fs::write(&paths.tracks, text.replacen("yVelocity", "yVel", 1)).unwrap();
    let err = highd::read(&paths, &mut |_| {}).unwrap_err().to_string();
    assert!(
        err.contains("01_tracks.csv") && err.contains("`yVelocity`"),
        "{err}"
    );
}

#[test]
fn unparsable_value_names_file_line_and_column() {
    let text = format!("{HEADER}1,1,6.0,0,30,0\n1,2,abc,4,30,0\n");
    let err = read_ngsim(&text).unwrap_err();
    match &err {
        DataError::Parse {
            line,
            column,
            value,
            path,
            ..
        } => {
            assert_eq!(
                (*line, column.as_str(), value.as_str()),
                (3, "Local_X", "abc")
            );
            assert!(path.ends_with("n.csv"));
        }
        other => panic!("{other}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("n.csv:3:") && msg.contains("Local_X"), "{msg}");

    let dir = tempfile::tempdir().unwrap();
    let paths = write_recording(dir.path(), &changing_vehicles());
    let text = std::fs::read_to_string(&paths.tracks).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[5].split(',').map(String::from).collect();
    f[6] = "fast".into();
    lines[5] = f.join(",");
    std::fs::write(&paths.tracks, lines.join("\n")).unwrap();
    let err = highd::read(&paths, &mut |_| {}).unwrap_err().to_string();
    assert!(
        err.contains("01_tracks.csv:6:") && err.contains("xVelocity"),
        "{err}"
    );
}

#[test]
fn wrong_number_of_fields_names_the_line() {
    let text = format!("{HEADER}1,1,6.0,0,30,0\n1,2,6.0,4,30\n");
    let err = read_ngsim(&text).unwrap_err().to_string();
    assert!(err.contains("n.csv:3:") && err.contains("fields"), "{err}");
}

#[test]
fn non_finite_rows_are_skipped_counted_and_split_the_trajectory() {
    let mut text = String::from(HEADER);
    for f in 1..=10 {
        let x = match f {
            4 => "NaN",
            7 => "inf",
            _ => "6.0",
        };
        text += &format!("1,{f},{x},{f},30,0\n");
    }
    let (t, s) = read_ngsim(&text).unwrap();
    assert_eq!(s.non_finite_rows, 2);
    assert_eq!(s.assembly.skipped_rows, 2);
    assert_eq!(
        t,
        vec![
            ("1".into(), 1, 3),
            ("1-2".into(), 5, 6),
            ("1-3".into(), 8, 10)
        ]
    );

    let dir = tempfile::tempdir().unwrap();
    let mut v = changing_vehicles();
    v[2].2[10].4 = f64::NAN;
    let paths = write_recording(dir.path(), &v);
    let r = highd::read(&paths, &mut |_| {}).unwrap();
    assert_eq!(r.stats.non_finite_rows, 1);
    assert_eq!(r.stats.assembly.trajectories, 4);
}

#[test]
fn duplicate_backward_and_gap_frames_split_and_are_counted() {
    let mut text = String::from(HEADER);
    for f in [1, 2, 3, 3, 4, 2, 3, 9, 10] {
        text += &format!("5,{f},6.0,{f},30,0\n");
    }
    let (t, s) = read_ngsim(&text).unwrap();
    assert_eq!(
        (s.assembly.duplicates, s.assembly.backward, s.assembly.gaps),
        (1, 1, 1)
    );
    assert_eq!(
        t,
        vec![
            ("5".into(), 1, 3),
            ("5-2".into(), 3, 4),
            ("5-3".into(), 2, 3),
            ("5-4".into(), 9, 10)
        ]
    );
}

#[test]
fn off_lane_rows_are_skipped_and_counted() {
    let mut text = String::from(HEADER);
    for f in 1..=6 {
        let x = if f == 3 { 60.0 } else { 6.0 };
        text += &format!("2,{f},{x},{f},30,0\n");
    }
    let (t, s) = read_ngsim(&text).unwrap();
    assert_eq!(s.off_lane_rows, 1);
    assert_eq!(t.len(), 2);
}

#[test]
fn empty_files_are_reported() {
    for text in ["", HEADER, "\n\n"] {
        let err = read_ngsim(text).unwrap_err();
        assert!(matches!(err, DataError::Empty { .. }), "{text:?}: {err}");
        assert!(err.to_string().contains("n.csv"), "{err}");
    }
    let dir = tempfile::tempdir().unwrap();
    let paths = write_recording(dir.path(), &changing_vehicles());
    std::fs::write(&paths.tracks, "").unwrap();
    let err = highd::read(&paths, &mut |_| {}).unwrap_err().to_string();
    assert!(
        err.contains("01_tracks.csv") && err.contains("empty"),
        "{err}"
    );
}

#[test]
fn lane_inference_without_peaks_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from(HEADER);
    for f in 1..=20 {
        text += &format!("1,{f},6.0,{f},30,0\n");
    }
    let p = write(dir.path(), "one_lane.csv", &text);
    let err = ngsim::lanes(&p, &NgsimOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("cannot infer lanes") && err.contains("1 peak"),
        "{err}"
    );
}

fn with_meta_edit(edit: impl Fn(&highd::HighdPaths)) -> String {
    let dir = tempfile::tempdir().unwrap();
    let paths = write_recording(dir.path(), &changing_vehicles());
    edit(&paths);
    highd::read(&paths, &mut |_| {}).unwrap_err().to_string()
}

fn replace_in(path: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{from}");
    std::fs::write(path, text.replacen(from, to, 1)).unwrap();
}

#[test]
fn highd_files_that_disagree_are_reported() {
    // numVehicles disagrees with tracksMeta.
    let err = with_meta_edit(|p| replace_in(&p.recording_meta, ",3,3,0,", ",4,4,0,"));
    assert!(
        err.contains("numVehicles = 4") && err.contains("3 vehicles"),
        "{err}"
    );
    // A track id missing from tracksMeta.
    let err = with_meta_edit(|p| replace_in(&p.tracks_meta, "\n3,", "\n9,"));
    assert!(
        err.contains("vehicle id 3 is not in") && err.contains("01_tracks.csv:"),
        "{err}"
    );
    // numFrames disagrees.
    let err = with_meta_edit(|p| replace_in(&p.tracks_meta, "1,250,250,", "1,250,249,"));
    assert!(
        err.contains("numFrames = 249") && err.contains("250 rows"),
        "{err}"
    );
    // Recording id disagrees with the file names.
    let err = with_meta_edit(|p| replace_in(&p.recording_meta, "\n1,25,", "\n2,25,"));
    assert!(err.contains("does not match the file name"), "{err}");
    // Bad markings and direction.
    let err = with_meta_edit(|p| replace_in(&p.recording_meta, "2.0;6.0;10.0", "2.0"));
    assert!(err.contains("upperLaneMarkings"), "{err}");
    let err = with_meta_edit(|p| replace_in(&p.tracks_meta, ",Car,1,", ",Car,3,"));
    assert!(
        err.contains("drivingDirection") && err.contains(":2:"),
        "{err}"
    );
}

#[test]
fn invalid_parameters_are_named() {
    let mut cfg = ExtractConfig::default();
    cfg.window.step_s = 0.0;
    let err = extract_ngsim(&["x".into()], &cfg).unwrap_err().to_string();
    assert!(err.contains("`step`"), "{err}");
    let mut cfg = ExtractConfig::default();
    cfg.split.fractions = [-1.0, 0.5, 0.5];
    let err = extract_ngsim(&["x".into()], &cfg).unwrap_err().to_string();
    assert!(err.contains("`fractions`"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Arbitrary text after a valid header never panics the reader.
    #[test]
    fn arbitrary_rows_never_panic(body in "[0-9a-zNn,. \\-\n]{0,400}") {
        let _ = read_ngsim(&format!("{HEADER}{body}"));
        let _ = read_ngsim(&body);
    }
}
