//! NGSIM reader on a slice of the real US-101 data (vehicles 31, 37, 49, 104, 114, 115, 555,
//! 704 of `us101-0750.csv`), and on the full file in `../shared/data` (which must be present).

use spikelane_datasets::extract::{ExtractConfig, extract_ngsim};
use spikelane_datasets::ngsim::{self, NgsimOptions};
use spikelane_datasets::split::{SplitConfig, SplitKind};
use spikelane_datasets::{Label, Split};
use std::path::{Path, PathBuf};

/// The lane centres (Local_X ft) inferred from the full US-101 file.
const US101_CENTRES_FT: [f64; 5] = [7.3, 18.7, 30.0, 40.9, 52.0];

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/us101-slice.csv")
}

fn config() -> ExtractConfig {
    ExtractConfig {
        lane_centres_ft: Some(US101_CENTRES_FT.to_vec()),
        split: SplitConfig {
            kind: SplitKind::None,
            ..SplitConfig::default()
        },
        ..ExtractConfig::default()
    }
}

/// (vehicle, direction, t_c) of every lane change.
fn changes(x: &spikelane_datasets::Extraction) -> Vec<(String, Label, i64)> {
    let mut c: Vec<_> = x
        .lane_changes
        .iter()
        .map(|c| (c.vehicle.clone(), c.direction, c.cross_frame))
        .collect();
    c.sort();
    c
}

/// Checked by reading the trajectories' lane runs (frames per lane, boundaries midway between
/// the centres): 31 lane 4 (290 frames) -> 3 (167): left at 353. 37: 2 (34) -> 1 (364) -> 2 (2,
/// too short): left at 154. 49: 2 (158) -> 1 (230) -> 2 (10 = 1 s, persists) -> 1 (4): left at
/// 297, right at 527. 104: lane 2 throughout. 114: 2 (390) -> 3 (4) -> 2 (2) -> 3 (16): right at
/// 651. 115: 0 (275) -> 1 (134) -> 0 (51): right at 524, left at 658. 555: 0 (4) -> 1 (102) -> 2
/// (326): right at 1315 and 1417. 704 drives on the marking between lanes 0 and 1 (Local_X
/// 10.6–15.3 ft around the 13.0 ft boundary): 0 (65) -> 1 (14) -> short flickers -> 1 (77) -> 0
/// (135) -> 1 (121): right at 1756, left at 1856, right at 1991.
fn expected_changes() -> Vec<(String, Label, i64)> {
    let mut e: Vec<(String, Label, i64)> = [
        ("31", Label::Left, 353),
        ("37", Label::Left, 154),
        ("49", Label::Left, 297),
        ("49", Label::Right, 527),
        ("114", Label::Right, 651),
        ("115", Label::Right, 524),
        ("115", Label::Left, 658),
        ("555", Label::Right, 1315),
        ("555", Label::Right, 1417),
        ("704", Label::Right, 1756),
        ("704", Label::Left, 1856),
        ("704", Label::Right, 1991),
    ]
    .iter()
    .map(|(v, l, f)| (v.to_string(), *l, *f))
    .collect();
    e.sort();
    e
}

#[test]
fn fixture_lane_changes_match_the_hand_checked_list() {
    let x = extract_ngsim(&[fixture()], &config()).unwrap();
    assert_eq!(changes(&x), expected_changes());
    let left = x
        .lane_changes
        .iter()
        .filter(|c| c.direction == Label::Left)
        .count();
    assert_eq!((left, x.lane_changes.len() - left), (5, 7));
    assert_eq!(x.stats.read.rows, 3475);
    assert_eq!(x.stats.read.assembly.trajectories, 8);
    assert_eq!(x.stats.read.off_lane_rows, 0);
    assert!(x.windows.iter().all(|w| w.split == Split::Test));
    // Vehicle 104 never changes lane: all its windows are keep, and its lateral speed (causal
    // slope of Local_X) stays small.
    let w104: Vec<_> = x.windows.iter().filter(|w| w.vehicle == "104").collect();
    assert!(!w104.is_empty());
    assert!(w104.iter().all(|w| w.label == Label::Keep));
    // Every window's speeds are in SI: US-101 traffic is below 40 m/s.
    assert!(
        x.windows
            .iter()
            .all(|w| w.x.iter().all(|s| s[1] >= 0.0 && s[1] < 40.0))
    );
    // dy positive = left: vehicle 31 moves left (Local_X decreasing) before its change at 353.
    let before = x
        .windows
        .iter()
        .find(|w| w.vehicle == "31" && w.end_frame == 352)
        .unwrap();
    assert_eq!(before.label, Label::Left);
    assert!(
        before.x[11][0] > 1.0 && before.x[11][3] > 0.2,
        "{:?}",
        before.x[11]
    );
}

#[test]
fn first_rows_of_vehicle_31_convert_feet_to_si_in_the_drivers_frame() {
    let opts = NgsimOptions {
        lane_centres_ft: Some(US101_CENTRES_FT.to_vec()),
        ..NgsimOptions::default()
    };
    let lanes = ngsim::lanes(&fixture(), &opts).unwrap();
    let mut trajs = Vec::new();
    ngsim::read(&fixture(), &opts, &lanes, &mut |t| trajs.push(t)).unwrap();
    let t = trajs.iter().find(|t| t.vehicle == "31").unwrap();
    // Row 1: Local_X 52.884 ft in lane 4 (centre 52.0 ft), v_Vel 35.27 ft/s, v_Acc 0.
    let s = t.frames[0];
    assert_eq!((s.frame, s.lane), (63, 4));
    assert!((s.dy() - (52.0 - 52.884) * 0.3048).abs() < 1e-12);
    assert!((s.vx - 35.27 * 0.3048).abs() < 1e-12);
    assert_eq!(s.ax, 0.0);
    // Frame 64: Local_X 52.863; vy = −(52.863 − 52.884) ft / 0.1 s, in m/s.
    let s = t.frames[1];
    assert!((s.vy - 0.021 * 0.3048 / 0.1).abs() < 1e-9, "{}", s.vy);
    // Frame 65 (52.845): least-squares slope over three samples = (52.845 − 52.884) / 0.2 s.
    let s = t.frames[2];
    assert!((s.vy - 0.039 * 0.3048 / 0.2).abs() < 1e-9, "{}", s.vy);
}

#[test]
fn whitespace_and_column_subsets_give_the_same_lane_changes() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture()).unwrap();
    // Whitespace-separated, columns reordered, without v_Vel and v_Acc (estimated from Local_Y).
    let mut out = String::from("Frame_ID   Local_X  Vehicle_ID\tLocal_Y\n");
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        out += &format!("{}   {}  {}\t{}\n", f[1], f[4], f[0], f[5]);
    }
    let path = dir.path().join("slice.txt");
    std::fs::write(&path, out).unwrap();
    let x = extract_ngsim(&[path], &config()).unwrap();
    assert_eq!(changes(&x), expected_changes());
    assert!(
        x.windows
            .iter()
            .all(|w| w.x.iter().all(|s| s[1] > 0.0 && s[1] < 40.0))
    );
}

#[test]
fn lanes_inferred_from_the_slice_are_near_the_full_file_centres() {
    let lanes = ngsim::lanes(&fixture(), &NgsimOptions::default()).unwrap();
    assert_eq!(lanes.method, "inferred from Local_X peaks");
    assert_eq!(lanes.centres_ft.len(), 5, "{:?}", lanes.centres_ft);
    for (got, want) in lanes.centres_ft.iter().zip(US101_CENTRES_FT) {
        assert!((got - want).abs() < 1.5, "{:?}", lanes.centres_ft);
    }
}

#[test]
fn lane_id_column_is_used_when_present() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture()).unwrap();
    let lane = |x: f64| {
        let b = [13.0, 24.35, 35.45, 46.45];
        1 + b.iter().filter(|&&v| x >= v).count()
    };
    let mut out = String::from("Vehicle_ID,Frame_ID,Local_X,v_Vel,v_Acc,Lane_ID\n");
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let x: f64 = f[4].parse().unwrap();
        out += &format!("{},{},{},{},{},{}\n", f[0], f[1], f[4], f[6], f[7], lane(x));
    }
    let path = dir.path().join("with_lanes.csv");
    std::fs::write(&path, out).unwrap();
    let cfg = ExtractConfig {
        lane_centres_ft: None,
        ..config()
    };
    let x = extract_ngsim(&[path], &cfg).unwrap();
    assert_eq!(x.lanes[0].method, "Lane_ID");
    assert_eq!(x.lanes[0].centres_m.len(), 5);
    assert_eq!(changes(&x), expected_changes());
}

/// The real US-101 file, which CI and every checkout have beside the repository
/// (`../shared/data/ngsim-us101/`); its absence is a failure, not a skip.
fn us101_file() -> PathBuf {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/ngsim-us101/us101-0750.csv");
    assert!(
        path.is_file(),
        "{} not found: this test needs the real NGSIM US-101 sample (`us101-0750.csv`, 105,245 \
         rows) in ../shared/data/ngsim-us101/ beside the repository",
        path.display()
    );
    path
}

/// The whole file with the defaults of `spikelane extract --format ngsim`. The expected figures
/// are the README's (212 lane changes: 140 left, 72 right; 83,200 windows: 74,877 keep, 5,595
/// left, 2,728 right), and were recounted from the raw file by an implementation of DESIGN
/// §2.2-2.3 that shares no code with this crate (`scripts/us101-independent-count.py`: its own
/// histogram peaks, lanes, runs, causal slope and labels), which gives the same numbers.
#[test]
fn full_us101_file_gives_the_readme_figures() {
    let path = us101_file();
    let lanes = ngsim::lanes(&path, &NgsimOptions::default()).unwrap();
    assert_eq!(lanes.centres_ft.len(), 5);
    for (got, want) in lanes.centres_ft.iter().zip(US101_CENTRES_FT) {
        assert!((got - want).abs() < 0.1, "{:?}", lanes.centres_ft);
    }
    let x = extract_ngsim(&[path], &ExtractConfig::default()).unwrap();
    assert_eq!(x.stats.read.rows, 105_245, "the data README's row count");
    let left = x
        .lane_changes
        .iter()
        .filter(|c| c.direction == Label::Left)
        .count();
    assert_eq!(
        (x.lane_changes.len(), left, x.lane_changes.len() - left),
        (212, 140, 72),
        "lane changes: total, left, right"
    );
    let count = |l: Label| x.windows.iter().filter(|w| w.label == l).count();
    assert_eq!(
        (
            x.windows.len(),
            count(Label::Keep),
            count(Label::Left),
            count(Label::Right)
        ),
        (83_200, 74_877, 5_595, 2_728),
        "windows: total, keep, left, right"
    );
}

#[test]
fn headerless_standard_ngsim_text_is_read() {
    // NGSIM's own text files: no header, 18 whitespace-separated columns.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture()).unwrap();
    let mut out = String::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        out += &format!(
            "{:>5} {:>6} {:>4} {} {:>8} {:>9} 0 0 15.0 6.0 2 {:>6} {:>6} 0 0 0 {} {}\n",
            f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9]
        );
    }
    let path = dir.path().join("trajectories-0750am-0805am.txt");
    std::fs::write(&path, out).unwrap();
    // Lane_ID is 0 everywhere here, so give the centres; the columns are found by position.
    let x = extract_ngsim(&[path], &config()).unwrap();
    assert_eq!(changes(&x), expected_changes());
    assert_eq!(x.stats.read.rows, 3475);
}
