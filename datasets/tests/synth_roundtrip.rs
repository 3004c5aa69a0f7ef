//! Round trip: synthetic highway -> highD files -> highD reader -> lane changes and windows.
//! The reader's lane changes (from the noisy written y and the markings, not `laneId`) must be
//! the simulator's ground truth, in both directions and to both sides. The simulator's `t_c` is
//! the noise-free centre's crossing; the written y carries a few centimetres of tracking noise,
//! so near the marking the lane flickers for a few frames and the reader's `t_c` (the first
//! frame of the run that persists) may come a few frames later or earlier: at most 5 frames
//! (0.2 s) here.

use spikelane_datasets::extract::{ExtractConfig, extract_highd};
use spikelane_datasets::synth::{self, Side, SynthConfig};
use spikelane_datasets::{Label, Split};
use std::collections::BTreeSet;

#[test]
fn synthetic_lane_changes_are_recovered_exactly() {
    let cfg = SynthConfig {
        minutes: 2.0,
        warm_up_seconds: 60.0,
        ..SynthConfig::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let recordings = synth::generate(&cfg).unwrap();
    for r in &recordings {
        synth::write_highd(dir.path(), r).unwrap();
    }
    let truth: BTreeSet<(String, i64, Label)> = recordings[0]
        .lane_changes
        .iter()
        .filter(|e| e.frames_in_new_lane >= 25)
        .map(|e| {
            let label = if e.side == Side::Left {
                Label::Left
            } else {
                Label::Right
            };
            (e.id.to_string(), e.frame as i64, label)
        })
        .collect();
    let x = extract_highd(&[dir.path().to_path_buf()], &ExtractConfig::default()).unwrap();
    assert_eq!(x.lane_changes.len(), truth.len());
    for (vehicle, frame, label) in &truth {
        let matched = x.lane_changes.iter().any(|c| {
            &c.vehicle == vehicle && c.direction == *label && (c.cross_frame - frame).abs() <= 5
        });
        assert!(
            matched,
            "ground truth {vehicle} {frame} {label:?} not found"
        );
    }
    assert_eq!(x.stats.read.off_lane_rows, 0);
    let dirs: BTreeSet<(u32, Side)> = recordings[0]
        .lane_changes
        .iter()
        .map(|e| (e.driving_direction as u32, e.side))
        .collect();
    assert_eq!(dirs.len(), 4, "both sides in both directions: {dirs:?}");
    let s = x.summary();
    let all = |i: usize| {
        Split::ALL
            .iter()
            .map(|sp| s.of(*sp).windows[i])
            .sum::<u64>()
    };
    assert!(all(0) > 0 && all(1) > 0 && all(2) > 0, "{s:?}");
    // The initiation lies before the crossing, within 5 s.
    for c in &x.lane_changes {
        assert!(c.start_frame <= c.cross_frame && c.cross_frame - c.start_frame <= 125);
    }
}
