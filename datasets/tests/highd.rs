//! highD reader: hand-computed features in the driver's frame for both directions, lane changes
//! left (upper lanes) and right (lower lanes), and the extraction on a small recording.

use spikelane_datasets::extract::{ExtractConfig, extract_highd};
use spikelane_datasets::highd::{self, HighdPaths};
use spikelane_datasets::track::Trajectory;
use spikelane_datasets::{Label, Split};

mod common;

use common::{Row, changing_vehicles, write_recording};

fn read_all(paths: &HighdPaths) -> Vec<Trajectory> {
    let mut out = Vec::new();
    highd::read(paths, &mut |t| out.push(t)).unwrap();
    out.sort_by(|a, b| a.vehicle.cmp(&b.vehicle));
    out
}

#[test]
fn features_are_in_the_drivers_frame_for_both_directions() {
    let dir = tempfile::tempdir().unwrap();
    // Vehicle 1, direction 1 (towards −x, upper lanes): y = 4.5 -> centre y 5.5 in lane 1
    // (centre 4): dy = +1.5 (left is +y). xVelocity −30 -> vx 30; xAcceleration 0.5 -> ax −0.5
    // (slowing down); yVelocity 0.8 -> vy +0.8 (left); yAcceleration −0.1 -> ay −0.1.
    // Vehicle 2, direction 2 (towards +x, lower lanes): y = 16 -> centre y 17 in lane 0
    // (centre 16): dy = −1 (left is −y). xVelocity 25 -> vx 25; yVelocity 0.8 -> vy −0.8
    // (moving right); yAcceleration −0.1 -> ay +0.1.
    let v1: Vec<Row> = (1..=3)
        .map(|f| (f, 400.0 - 1.2 * f as f64, 4.5, -30.0, 0.8, 0.5, -0.1, 5))
        .collect();
    let v2: Vec<Row> = (1..=3)
        .map(|f| (f, 10.0 + f as f64, 16.0, 25.0, 0.8, 0.5, -0.1, 7))
        .collect();
    let paths = write_recording(dir.path(), &[(1, 1, v1), (2, 2, v2)]);
    let t = read_all(&paths);
    assert_eq!(t.len(), 2);
    let s1 = t[0].frames[1];
    assert_eq!(s1.lane, 1);
    assert_eq!(s1.frame, 2);
    let [dy, vx, ax, vy, ay] = s1.features();
    assert!((dy - 1.5).abs() < 1e-12, "{dy}");
    assert_eq!((vx, ax, vy, ay), (30.0, -0.5, 0.8, -0.1));
    let s2 = t[1].frames[2];
    assert_eq!(s2.lane, 0);
    let [dy, vx, ax, vy, ay] = s2.features();
    assert!((dy + 1.0).abs() < 1e-12, "{dy}");
    assert_eq!((vx, ax, vy, ay), (25.0, 0.5, -0.8, 0.1));
    assert!(t.iter().all(|t| t.frame_rate == 25.0));
}

#[test]
fn upper_lanes_change_left_and_lower_lanes_change_right() {
    let dir = tempfile::tempdir().unwrap();
    write_recording(dir.path(), &changing_vehicles());
    let cfg = ExtractConfig {
        split: spikelane_datasets::split::SplitConfig {
            kind: spikelane_datasets::split::SplitKind::None,
            ..Default::default()
        },
        ..ExtractConfig::default()
    };
    let x = extract_highd(&[dir.path().to_path_buf()], &cfg).unwrap();
    assert_eq!(x.lane_changes.len(), 2, "{:?}", x.lane_changes);
    let c1 = x.lane_changes.iter().find(|c| c.vehicle == "1").unwrap();
    assert_eq!(c1.direction, Label::Left);
    assert_eq!((c1.from_lane, c1.to_lane), (1, 0));
    assert_eq!(c1.cross_frame, 100);
    // Lateral speed 1 m/s > 0.2 from frame 51 on; 5 s back from 100 is before the start.
    assert_eq!(c1.start_frame, 51);
    let c2 = x.lane_changes.iter().find(|c| c.vehicle == "2").unwrap();
    assert_eq!(c2.direction, Label::Right);
    assert_eq!((c2.from_lane, c2.to_lane), (0, 1));
    assert_eq!((c2.start_frame, c2.cross_frame), (51, 100));
    assert_eq!(x.stats.lane_id_disagreements, 0);
    assert_eq!(x.source_lanes_count(), 2);

    // Windows every 0.1 s = 2.5 frames. Labelled left/right: last step in [51 − 75, 100),
    // i.e. grid points k·2.5 < 100 whose first step is at or after frame 1: k = 12..=39.
    for (vehicle, label) in [("1", Label::Left), ("2", Label::Right)] {
        let labelled: Vec<_> = x
            .windows
            .iter()
            .filter(|w| w.vehicle == vehicle && w.label == label)
            .collect();
        assert_eq!(labelled.len(), 28, "vehicle {vehicle}");
        let last = labelled.last().unwrap();
        // Last step at frame 97.5: y_c = 4 + 0.04·47.5 + 0.01 = 5.91 in lane 1 (centre 4)
        // for vehicle 1 -> dy = +1.91, vy = +1; for vehicle 2 dy = −1.91, vy = −1.
        let sign = if label == Label::Left { 1.0 } else { -1.0 };
        assert_eq!(last.end_frame, 98);
        assert!(
            (last.x[11][0] - sign * 1.91).abs() < 1e-5,
            "{:?}",
            last.x[11]
        );
        assert_eq!(last.x[11][3], sign);
        assert_eq!(last.x[11][1], 30.0);
    }
    // Vehicle 3 never changes lane: every window is keep.
    let v3: Vec<_> = x.windows.iter().filter(|w| w.vehicle == "3").collect();
    assert!(v3.iter().all(|w| w.label == Label::Keep));
    assert_eq!(v3.len(), 100 - 11);
    assert!(
        x.windows
            .iter()
            .all(|w| w.split == Split::Test && w.source == "01")
    );
}

#[test]
fn laneid_disagreement_is_counted() {
    let dir = tempfile::tempdir().unwrap();
    let mut v = changing_vehicles();
    for row in v[0].2.iter_mut() {
        row.7 = 3; // laneId never changes although the vehicle crosses a marking
    }
    let paths = write_recording(dir.path(), &v);
    let r = highd::read(&paths, &mut |_| {}).unwrap();
    assert_eq!(r.lane_id_disagreements, 1);
    assert_eq!(r.meta.upper_lane_markings, vec![2.0, 6.0, 10.0]);
    assert_eq!(r.meta.week_day, "Tue");
}

trait LanesCount {
    fn source_lanes_count(&self) -> usize;
}

impl LanesCount for spikelane_datasets::Extraction {
    fn source_lanes_count(&self) -> usize {
        self.lanes
            .iter()
            .filter(|l| l.source == "01" && l.centres_m.len() == 2)
            .count()
    }
}
