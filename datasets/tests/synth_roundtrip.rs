//! Round trip: synthetic highway -> highD files -> highD reader -> lane changes and windows.
//! The reader derives lanes from the written y and the markings (not from `laneId`); the
//! simulator decides `laneId` on the same written centre, so the reader must give back the
//! simulator's lane changes exactly: same vehicles, sides and first frames in the new lane
//! (`t_c`), in both directions and to both sides, and no other.

use spikelane_datasets::extract::{ExtractConfig, extract_highd};
use spikelane_datasets::synth::{self, LaneChangeCounts, LaneChangeEvent, Side, SynthConfig};
use spikelane_datasets::{Label, Split};
use std::collections::HashMap;

#[test]
fn synthetic_lane_changes_are_recovered_exactly() {
    let cfg = SynthConfig {
        minutes: 3.0,
        warm_up_seconds: 60.0,
        seed: 21,
        ..SynthConfig::default()
    };
    let rec = synth::generate(&cfg).unwrap().remove(0);
    let dir = tempfile::tempdir().unwrap();
    synth::write_highd(dir.path(), &rec).unwrap();
    let x = extract_highd(&[dir.path().to_path_buf()], &ExtractConfig::default()).unwrap();

    assert_eq!(
        x.stats.read.rows as usize,
        rec.tracks.iter().map(|t| t.rows.len()).sum::<usize>()
    );
    assert_eq!(x.stats.read.off_lane_rows, 0);
    assert_eq!(x.stats.read.non_finite_rows, 0);

    // The reader keeps changes that persist at least 1 s.
    let truth: Vec<&LaneChangeEvent> = rec
        .lane_changes
        .iter()
        .filter(|e| e.frames_in_new_lane >= 25)
        .collect();
    assert!(truth.len() >= 40, "{} lane changes", truth.len());
    let counts = LaneChangeCounts::of(&rec.lane_changes);
    assert!(
        counts.min() >= 5,
        "both sides in both directions: {counts:?}"
    );
    let mut found: HashMap<u64, Vec<(i64, Label, i64)>> = HashMap::new();
    for c in &x.lane_changes {
        assert_eq!(c.source, "01");
        found
            .entry(c.vehicle_id)
            .or_default()
            .push((c.cross_frame, c.direction, c.start_frame));
    }
    let mut matched = 0;
    for e in &truth {
        let label = match e.side {
            Side::Left => Label::Left,
            Side::Right => Label::Right,
        };
        let hit = found.get(&(e.id as u64)).and_then(|v| {
            v.iter()
                .find(|(f, l, _)| *l == label && *f == e.frame as i64)
        });
        let Some(&(_, _, t_s)) = hit else {
            panic!("simulated lane change not found by the reader: {e:?}");
        };
        matched += 1;
        // t_s: lateral speed above 0.2 m/s, reached a little after the manoeuvre starts (the
        // minimum-jerk profile crosses 0.2 m/s at 10 to 13 % of its duration).
        let track_start = rec.tracks[e.id as usize - 1].meta.initial_frame as i64;
        let earliest = e.start_frame.max(track_start) - 2;
        let latest = e.start_frame + (0.25 * e.duration * 25.0) as i64;
        if e.start_frame >= track_start {
            assert!(
                (earliest..=latest).contains(&t_s),
                "{e:?}: reader's t_s {t_s} not in {earliest}..={latest}"
            );
        }
    }
    assert_eq!(matched, truth.len());
    assert_eq!(
        x.lane_changes.len(),
        truth.len(),
        "the reader finds no lane change the simulator did not make"
    );
    // The reader's lanes (from y and the markings) are the files' laneIds, frame for frame, and
    // its crossings are every simulated change, persistent or not.
    assert_eq!(x.stats.lane_id_disagreements, 0);
    assert_eq!(x.stats.crossings as usize, rec.lane_changes.len());

    // The initiation lies before the crossing, within 5 s.
    for c in &x.lane_changes {
        assert!(c.start_frame <= c.cross_frame && c.cross_frame - c.start_frame <= 125);
    }
    // Windows of every label come out, in every split.
    let summary = x.summary();
    for split in Split::ALL {
        let s = summary.of(split);
        assert!(s.windows.iter().all(|&n| n > 0), "{split:?}: {s:?}");
    }
}
