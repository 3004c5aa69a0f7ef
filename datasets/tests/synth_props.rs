//! Property tests of the synthetic highway over random seeds and settings: the invariants of a
//! highD recording hold whatever the traffic (checked on the in-memory recording, which says
//! exactly what the files say).

use proptest::prelude::*;
use spikelane_datasets::highd::TrackRow;
use spikelane_datasets::synth::{self, Recording, SynthConfig};
use std::collections::{BTreeMap, HashMap};

/// Checks the invariants of `rec`; returns the number of lane changes whose invariants were
/// checked.
fn check(rec: &Recording, lanes: usize) -> usize {
    let m = &rec.meta;
    let n = lanes as i64;
    let mut dir_of: HashMap<u64, u8> = HashMap::new();
    let mut by_frame: BTreeMap<i64, Vec<&TrackRow>> = BTreeMap::new();
    for t in &rec.tracks {
        let dir = t.meta.driving_direction;
        dir_of.insert(t.meta.id, dir);
        assert_eq!(t.rows.len() as u64, t.meta.num_frames);
        for (k, r) in t.rows.iter().enumerate() {
            assert_eq!(
                r.frame,
                t.meta.initial_frame + k as i64,
                "contiguous frames"
            );
            let y = r.y + r.height / 2.0;
            // Direction 1: [m_k, m_k+1) of the upper markings; direction 2: (m_k, m_k+1] of the
            // lower ones (a centre on a marking is in the lane on the driver's left).
            let lane = if dir == 1 {
                let u = &m.upper_lane_markings;
                u.windows(2)
                    .position(|w| y >= w[0] && y < w[1])
                    .map(|k| k as i64 + 2)
            } else {
                let l = &m.lower_lane_markings;
                l.windows(2)
                    .position(|w| y > w[0] && y <= w[1])
                    .map(|k| k as i64 + n + 3)
            };
            assert_eq!(lane, Some(r.lane_id), "{r:?}");
            by_frame.entry(r.frame).or_default().push(r);
        }
    }
    for rows in by_frame.values() {
        let at: HashMap<i64, &TrackRow> = rows.iter().map(|r| (r.id as i64, *r)).collect();
        for r in rows {
            let ids = [
                r.preceding_id,
                r.following_id,
                r.left_preceding_id,
                r.left_alongside_id,
                r.left_following_id,
                r.right_preceding_id,
                r.right_alongside_id,
                r.right_following_id,
            ];
            for id in ids.into_iter().filter(|&id| id != 0) {
                let o = at.get(&id).expect("neighbour present in the frame");
                assert_eq!(dir_of[&(id as u64)], dir_of[&r.id]);
                assert!(o.lane_id.abs_diff(r.lane_id) <= 1);
            }
            if r.preceding_id != 0 {
                assert_eq!(at[&r.preceding_id].lane_id, r.lane_id);
                assert_eq!(at[&r.preceding_id].following_id, r.id as i64);
                assert!(r.dhw > 0.0, "gap {}", r.dhw);
            }
        }
    }
    let (lo, hi) = (3.0, 7.0);
    for e in &rec.lane_changes {
        assert!((lo..=hi).contains(&e.duration));
        assert!((0.5..=1.5).contains(&e.peak_lateral_speed));
        let t = &rec.tracks[e.id as usize - 1];
        let k = (i64::from(e.frame) - t.meta.initial_frame) as usize;
        assert_eq!(t.rows[k].lane_id, i64::from(e.to_lane_id));
        assert_eq!(t.rows[k - 1].lane_id, i64::from(e.from_lane_id));
    }
    let transitions: i64 = rec.tracks.iter().map(|t| t.meta.num_lane_changes).sum();
    assert_eq!(transitions as usize, rec.lane_changes.len());
    rec.lane_changes.len()
}

/// The most seeds tried for a recording with a lane change (dense or sparse traffic may have
/// none in 30 s: about 60 % of seeds at 5,000 vehicles/h on two lanes).
const SEED_TRIES: u64 = 40;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn recordings_are_consistent_for_any_seed_and_traffic(
        seed in any::<u64>(),
        flow in 1000.0..5000.0f64,
        truck_share in 0.0..0.4f64,
        lanes in 2usize..=4,
    ) {
        let cfg = SynthConfig {
            seed,
            flow_per_direction: flow,
            truck_share,
            lanes_per_direction: lanes,
            minutes: 0.5,
            warm_up_seconds: 45.0,
            ..SynthConfig::default()
        };
        let rec = synth::generate(&cfg).unwrap().remove(0);
        check(&rec, lanes);
        // The lane-change invariants must be checked on at least one change: the same traffic
        // with the next seeds until one has a change.
        let mut checked = rec.lane_changes.len();
        let mut tries = 1;
        while checked == 0 && tries < SEED_TRIES {
            let cfg = SynthConfig { seed: seed.wrapping_add(tries), ..cfg.clone() };
            checked = check(&synth::generate(&cfg).unwrap().remove(0), lanes);
            tries += 1;
        }
        prop_assert!(
            checked > 0,
            "no lane change in {SEED_TRIES} recordings of this traffic from seed {seed}"
        );
    }
}
