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
    cfg.window.step_s = 1e-9;
    let err = extract_ngsim(&["x".into()], &cfg).unwrap_err().to_string();
    assert!(
        err.contains("`step`") && err.contains("[0.001, 10]"),
        "{err}"
    );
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

    /// Rows of wild numbers (huge, negative, non-finite) never panic either reader path
    /// (given centres, or lanes inferred from the data).
    #[test]
    fn wild_numbers_never_panic(
        rows in proptest::collection::vec(
            (0u64..4, -3i64..40, prop_oneof![
                Just("1e300".to_string()), Just("-inf".to_string()), Just("NaN".to_string()),
                Just("9223372036854775807".to_string()), (-1e4f64..1e4).prop_map(|v| v.to_string()),
            ]),
            0..60,
        ),
    ) {
        let mut text = String::from(HEADER);
        for (id, frame, x) in &rows {
            text += &format!("{id},{frame},{x},{frame},30,{x}\n");
        }
        let _ = read_ngsim(&text);
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "w.csv", &text);
        let _ = extract_ngsim(&[p], &ExtractConfig::default());
    }
}

// ---- Regression tests of issue 18 (hardening) ----

/// The error of `r`, without printing a whole extraction when there is none.
fn expect_err<T>(r: Result<T, DataError>) -> DataError {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

fn us101_slice() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/us101-slice.csv")
}

/// The fixture's data rows: 3,476 lines, the header and 3,475 rows (`wc -l`).
const SLICE_ROWS: u64 = 3475;

fn slice_config() -> ExtractConfig {
    ExtractConfig {
        lane_centres_ft: Some(vec![7.3, 18.7, 30.0, 40.9, 52.0]),
        ..ExtractConfig::default()
    }
}

/// (vehicle, end_frame, label) of every window, and (vehicle, t_c) of every lane change.
type Outline = (Vec<(String, i64, u8)>, Vec<(String, i64)>);

fn outline(x: &spikelane_datasets::Extraction) -> Outline {
    (
        x.windows
            .iter()
            .map(|w| (w.vehicle.clone(), w.end_frame, w.label as u8))
            .collect(),
        x.lane_changes
            .iter()
            .map(|c| (c.vehicle.clone(), c.cross_frame))
            .collect(),
    )
}

fn extract_text(
    dir: &Path,
    name: &str,
    bytes: &[u8],
) -> Result<spikelane_datasets::Extraction, DataError> {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    extract_ngsim(&[p], &slice_config())
}

#[test]
fn utf8_bom_before_the_header_is_skipped() {
    // Was: "missing required column `Vehicle_ID`" (the BOM was part of the first column name).
    let plain = std::fs::read(us101_slice()).unwrap();
    let want = extract_ngsim(&[us101_slice()], &slice_config()).unwrap();
    assert_eq!(want.stats.read.rows, SLICE_ROWS);
    assert_eq!(
        want.lane_changes.len(),
        12,
        "the hand-checked list of tests/ngsim.rs"
    );
    let dir = tempfile::tempdir().unwrap();
    let mut bom = b"\xEF\xBB\xBF".to_vec();
    bom.extend_from_slice(&plain);
    let got = extract_text(dir.path(), "bom.csv", &bom).unwrap();
    assert_eq!(got.stats.read.rows, SLICE_ROWS);
    assert_eq!(outline(&got), outline(&want));
    // With CRLF line ends as well (a file saved by a spreadsheet on Windows).
    let crlf = String::from_utf8(bom.clone())
        .unwrap()
        .replace('\n', "\r\n");
    let got = extract_text(dir.path(), "bom-crlf.csv", crlf.as_bytes()).unwrap();
    assert_eq!(outline(&got), outline(&want));

    // highD: a BOM in each of the three files.
    let paths = write_recording(dir.path(), &changing_vehicles());
    let want = highd::read(&paths, &mut |_| {}).unwrap();
    for p in [&paths.tracks, &paths.tracks_meta, &paths.recording_meta] {
        let mut b = b"\xEF\xBB\xBF".to_vec();
        b.extend_from_slice(&std::fs::read(p).unwrap());
        std::fs::write(p, b).unwrap();
    }
    let got = highd::read(&paths, &mut |_| {}).unwrap();
    assert_eq!(got.stats, want.stats);
    assert_eq!(got.stats.rows, 750);

    // The windows CSV.
    let w = dir.path().join("w.csv");
    spikelane_datasets::write_windows_csv(
        &w,
        &extract_ngsim(&[us101_slice()], &slice_config())
            .unwrap()
            .windows,
    )
    .unwrap();
    let n = spikelane_datasets::read_windows_csv(&w).unwrap().len();
    let mut b = b"\xEF\xBB\xBF".to_vec();
    b.extend_from_slice(&std::fs::read(&w).unwrap());
    std::fs::write(&w, b).unwrap();
    assert_eq!(spikelane_datasets::read_windows_csv(&w).unwrap().len(), n);
}

#[test]
fn utf16_text_is_refused_with_the_encoding_named() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = vec![0xFF, 0xFE];
    for c in "Vehicle_ID,Frame_ID\n".encode_utf16() {
        b.extend_from_slice(&c.to_le_bytes());
    }
    let err = expect_err(extract_text(dir.path(), "u16.csv", &b)).to_string();
    assert!(
        err.contains("u16.csv:1:") && err.contains("UTF-16") && err.contains("UTF-8"),
        "{err}"
    );
}

#[test]
fn blank_lines_before_the_header_are_skipped_and_lines_stay_true() {
    // Was: "empty file (no header)" for a file of 3,475 rows.
    let plain = std::fs::read_to_string(us101_slice()).unwrap();
    let want = extract_ngsim(&[us101_slice()], &slice_config()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let got = extract_text(dir.path(), "blank.csv", format!("\n \n{plain}").as_bytes()).unwrap();
    assert_eq!(got.stats.read.rows, SLICE_ROWS);
    assert_eq!(outline(&got), outline(&want));
    // Line numbers in errors are the file's own lines, blank ones included: the header is
    // line 3, the first row line 4, and a blank line inside moves the rows after it by one.
    let mut lines: Vec<String> = plain.lines().map(String::from).collect();
    lines.insert(10, String::new());
    let mut f: Vec<&str> = lines[20].split(',').collect();
    f[6] = "x";
    lines[20] = f.join(",");
    let text = format!("\n\n{}\n", lines.join("\n"));
    let err = expect_err(extract_text(dir.path(), "bad.csv", text.as_bytes()));
    assert_eq!(err.line(), Some(23), "{err}");
    assert!(
        err.to_string().contains("bad.csv:23: column `v_Vel`"),
        "{err}"
    );
    // A file of blank lines only.
    let err = expect_err(extract_text(dir.path(), "blanks.csv", b"\n\n  \n")).to_string();
    assert!(
        err.contains("blanks.csv") && err.contains("only 3 blank line(s)"),
        "{err}"
    );
}

#[test]
fn rows_in_descending_frame_order_are_an_error_naming_file_and_line() {
    // Was: 0 windows, exit 0 and one WARN (every row became a one-frame trajectory).
    let plain = std::fs::read_to_string(us101_slice()).unwrap();
    let mut lines: Vec<&str> = plain.lines().collect();
    lines[1..].reverse();
    let dir = tempfile::tempdir().unwrap();
    let err = expect_err(extract_text(
        dir.path(),
        "rev.csv",
        lines.join("\n").as_bytes(),
    ))
    .to_string();
    // The last row of the fixture is vehicle 704's; reversed, its third row (line 4) is the
    // second step back.
    assert!(
        err.contains("rev.csv: line 4 (columns Vehicle_ID, Frame_ID): vehicle 704")
            && err.contains("ascending frame order"),
        "{err}"
    );
    // Sorted by frame, descending (another export order): also refused.
    let mut rows: Vec<&str> = plain.lines().skip(1).collect();
    let frame = |l: &str| l.split(',').nth(1).unwrap().parse::<i64>().unwrap();
    rows.sort_by_key(|l| std::cmp::Reverse(frame(l)));
    let text = format!("{}\n{}\n", lines[0], rows.join("\n"));
    let err = expect_err(extract_text(dir.path(), "desc.csv", text.as_bytes())).to_string();
    assert!(
        err.contains("desc.csv: line ") && err.contains("backwards in time"),
        "{err}"
    );
    // Sorted by frame, ascending: read as the grouped file.
    rows.reverse();
    let text = format!("{}\n{}\n", lines[0], rows.join("\n"));
    let got = extract_text(dir.path(), "asc.csv", text.as_bytes()).unwrap();
    let want = extract_ngsim(&[us101_slice()], &slice_config()).unwrap();
    let sorted = |mut o: Outline| {
        o.0.sort();
        o.1.sort();
        o
    };
    assert_eq!(sorted(outline(&got)), sorted(outline(&want)));

    // highD tracks in descending order.
    let paths = write_recording(dir.path(), &changing_vehicles());
    let text = std::fs::read_to_string(&paths.tracks).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[1..].reverse();
    std::fs::write(&paths.tracks, lines.join("\n")).unwrap();
    let err = highd::read(&paths, &mut |_| {}).unwrap_err().to_string();
    assert!(
        err.contains("01_tracks.csv: line 4 (columns id, frame): vehicle 3")
            && err.contains("ascending frame order"),
        "{err}"
    );
}

#[test]
fn highd_input_that_is_not_a_highd_file_says_what_is_expected() {
    // Was: "...us101-slice.csv_recordingMeta.csv: No such file or directory (os error 2)".
    let err = expect_err(extract_highd(&[us101_slice()], &ExtractConfig::default())).to_string();
    assert!(
        err.contains("us101-slice.csv: not a highD tracks file")
            && err.contains("`NN_tracks.csv`")
            && err.contains("`NN_tracksMeta.csv`")
            && err.contains("looks like an NGSIM trajectory file")
            && !err.contains("_recordingMeta.csv:"),
        "{err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let err = expect_err(extract_highd(
        &[dir.path().join("nothing.csv")],
        &ExtractConfig::default(),
    ))
    .to_string();
    assert!(
        err.contains("not a highD tracks file") && err.contains("no such file"),
        "{err}"
    );
    // A recording with a file missing: every missing file named.
    let paths = write_recording(dir.path(), &changing_vehicles());
    std::fs::remove_file(&paths.tracks_meta).unwrap();
    std::fs::remove_file(&paths.recording_meta).unwrap();
    let err = expect_err(extract_highd(
        std::slice::from_ref(&paths.tracks),
        &ExtractConfig::default(),
    ))
    .to_string();
    assert!(
        err.contains(
            "01_tracks.csv: incomplete highD recording: 01_tracksMeta.csv, \
                       01_recordingMeta.csv not found in"
        ),
        "{err}"
    );
}

#[test]
fn frames_and_frame_rates_outside_the_documented_range_are_refused() {
    use spikelane_datasets::limits::{MAX_FRAME, MAX_FRAME_RATE, MIN_FRAME_RATE};
    assert_eq!(
        (MAX_FRAME, MIN_FRAME_RATE, MAX_FRAME_RATE),
        (1_000_000_000, 1.0, 1000.0)
    );
    // NGSIM Frame_ID: 10^9 is read, 10^9 + 1 (and 2^53, 2^63 - 1) are refused by name.
    let ok = format!("{HEADER}1,1000000000,6.0,0,30,0\n1,999999999,6.0,0,30,0\n");
    let (t, s) = read_ngsim(&ok).unwrap();
    assert_eq!(
        t,
        vec![
            ("1".into(), 1_000_000_000, 1_000_000_000),
            ("1-2".into(), 999_999_999, 999_999_999)
        ]
    );
    assert_eq!(s.assembly.backward, 1);
    for big in [
        "1000000001",
        "-1000000001",
        "9007199254740992",
        "9223372036854775807",
        "1e18",
    ] {
        let text = format!("{HEADER}1,1,6.0,0,30,0\n1,{big},6.0,0,30,0\n");
        let err = read_ngsim(&text).unwrap_err().to_string();
        assert!(
            err.contains("n.csv:3: column `Frame_ID`") && err.contains("at most 1000000000"),
            "{big}: {err}"
        );
    }
    // highD frame, initialFrame and frameRate.
    let err = with_meta_edit(|p| replace_in(&p.tracks, "\n250,1,", "\n2000000000,1,"));
    assert!(
        err.contains("01_tracks.csv:251: column `frame`") && err.contains("10^9"),
        "{err}"
    );
    let err =
        with_meta_edit(|p| replace_in(&p.tracks_meta, "\n1,4.5,2.0,1,", "\n1,4.5,2.0,-1e12,"));
    assert!(
        err.contains("01_tracksMeta.csv:2: column `initialFrame`"),
        "{err}"
    );
    for rate in ["0.5", "1e-300", "1001", "inf"] {
        let err =
            with_meta_edit(|p| replace_in(&p.recording_meta, "\n1,25,", &format!("\n1,{rate},")));
        assert!(
            err.contains("01_recordingMeta.csv:2: column `frameRate`")
                && err.contains("from 1 to 1000 Hz"),
            "{rate}: {err}"
        );
    }
    let cfg = ExtractConfig {
        ngsim_frame_rate: 0.5,
        ..ExtractConfig::default()
    };
    let err = extract_ngsim(&["x".into()], &cfg).unwrap_err().to_string();
    assert!(
        err.contains("`frame-rate`") && err.contains("from 1 to 1000 Hz"),
        "{err}"
    );
}

#[test]
fn long_fields_are_cut_in_messages() {
    // Was: a 3 MB bad field echoed in full.
    let long = "7".repeat(3 << 20) + "x";
    let text = format!("{HEADER}1,1,6.0,0,30,0\n1,2,{long},0,30,0\n");
    let err = read_ngsim(&text).unwrap_err().to_string();
    assert!(err.len() < 300, "{} bytes", err.len());
    assert!(
        err.contains(&format!("\"{}… ({} bytes)\"", "7".repeat(80), long.len())),
        "{err}"
    );
    // A long header name in a missing-column message.
    let text = format!("Vehicle_ID,{long},Local_X,v_Vel\n1,1,2,3\n");
    let err = read_ngsim(&text).unwrap_err().to_string();
    assert!(
        err.len() < 400 && err.contains("missing required column `Frame_ID`"),
        "{err}"
    );
    // The windows CSV.
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("w.csv");
    let mut header = spikelane_datasets::window::csv_header();
    header[7] = long.clone();
    std::fs::write(&w, header.join(",") + "\n").unwrap();
    let err = spikelane_datasets::read_windows_csv(&w)
        .unwrap_err()
        .to_string();
    assert!(
        err.len() < 400 && err.contains("header column 8") && err.contains("`ax_0`"),
        "{err}"
    );
}

#[test]
fn errors_name_file_line_field_and_what_was_expected() {
    // A missing column: the header's line and what the header has.
    let err = read_ngsim("\nVehicle_ID,Frame,Local_X,v_Vel\n1,1,2,3\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(
            "n.csv:2: missing required column `Frame_ID` in the header (the header has \
                       \"Vehicle_ID\", \"Frame\", \"Local_X\", \"v_Vel\")"
        ),
        "{err}"
    );
    // A negative vehicle id.
    let err = read_ngsim(&format!("{HEADER}-1,1,6.0,0,30,0\n"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("n.csv:2: column `Vehicle_ID`") && err.contains("non-negative"),
        "{err}"
    );
    // An unclosed quote.
    let err = read_ngsim(&format!("{HEADER}1,1,\"6.0,0,30,0\n"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("n.csv:2: field 3: a quoted field must end on its line"),
        "{err}"
    );
    // Windows CSV: a value, an unknown split, a non-UTF-8 vehicle.
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("w.csv");
    let x = extract_ngsim(&[us101_slice()], &slice_config()).unwrap();
    spikelane_datasets::write_windows_csv(&w, &x.windows[..3]).unwrap();
    let text = std::fs::read(&w).unwrap();
    // Field `i` of the first row replaced by `to`.
    let edit = |i: usize, to: &[u8]| -> String {
        let mut lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
        let mut fields: Vec<Vec<u8>> = lines[1].split(|&b| b == b',').map(<[u8]>::to_vec).collect();
        fields[i] = to.to_vec();
        lines[1] = fields.join(&b',');
        std::fs::write(&w, lines.join(&b'\n')).unwrap();
        spikelane_datasets::read_windows_csv(&w)
            .unwrap_err()
            .to_string()
    };
    let err = edit(0, b"tset");
    assert!(
        err.contains("w.csv:2: column `split`") && err.contains("expected train, val or test"),
        "{err}"
    );
    let err = edit(2, b"31\xFF");
    assert!(
        err.contains("w.csv:2: column `vehicle`") && err.contains("expected UTF-8 text"),
        "{err}"
    );
}

#[test]
fn a_missing_file_is_said_once() {
    // Was: "No such file or directory (os error 2): No such file or directory (os error 2)"
    // when the chain of causes was printed.
    let err = spikelane_datasets::read_windows_csv(Path::new("/nonexistent/w.csv")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.starts_with("/nonexistent/w.csv: "), "{msg}");
    assert!(std::error::Error::source(&err).is_none(), "{msg}");
    assert_eq!(msg.matches("os error 2").count(), 1, "{msg}");
}

#[test]
fn values_beyond_f32_give_no_infinite_window() {
    // Found by the fuzzer: v_Vel `44e51` (finite as f64) made windows holding inf, which the
    // windows CSV reader then refused. Such windows are dropped and counted.
    let plain = std::fs::read_to_string(us101_slice()).unwrap();
    let mut lines: Vec<String> = plain.lines().map(String::from).collect();
    let mut f: Vec<&str> = lines[200].split(',').collect();
    f[6] = "44e51";
    lines[200] = f.join(",");
    let dir = tempfile::tempdir().unwrap();
    let x = extract_text(dir.path(), "big.csv", lines.join("\n").as_bytes()).unwrap();
    let want = extract_ngsim(&[us101_slice()], &slice_config()).unwrap();
    // The 12 windows whose steps include that frame are gone.
    assert_eq!(x.stats.windows.dropped_non_finite, 12);
    assert_eq!(x.windows.len(), want.windows.len() - 12);
    assert!(
        x.windows
            .iter()
            .all(|w| w.x.iter().flatten().all(|v| v.is_finite()))
    );
    let w = dir.path().join("w.csv");
    spikelane_datasets::write_windows_csv(&w, &x.windows).unwrap();
    assert_eq!(
        spikelane_datasets::read_windows_csv(&w).unwrap().len(),
        x.windows.len()
    );
}
