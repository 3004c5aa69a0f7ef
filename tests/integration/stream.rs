//! Streaming against offline evaluation, bounded memory, and bad order.

use spikelane::stream::{Mode, StreamConfig, Streamer};
use spikelane_datasets::features::{FrameState, Observation};
use spikelane_datasets::replay::{FrameOrder, ngsim_trajectories};
use spikelane_datasets::{ExtractConfig, extract_ngsim};
use spikelane_models::dataset::Dataset;
use spikelane_models::{Classifier, Normalisation, Snn, SnnConfig};
use std::collections::HashMap;
use std::path::PathBuf;

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv")
}

#[test]
fn windowed_stream_equals_eval_on_every_us101_window() {
    let cfg = ExtractConfig::default();
    let x = extract_ngsim(&[fixture()], &cfg).unwrap();
    assert!(x.windows.len() > 100, "{} windows", x.windows.len());
    let norm = Normalisation::fit(&x.windows).unwrap();
    let mut snn = Snn::new(SnnConfig::default(), 11);
    // What `spikelane eval` computes: normalised windows through predict_proba.
    let ds = Dataset::select(&x.windows, &norm, |_| true);
    let mut offline = vec![0f32; ds.len() * 3];
    snn.predict_proba(&ds.x, &mut offline);

    let trajectories = ngsim_trajectories(&fixture(), &cfg).unwrap();
    let mut s: Streamer<String> = Streamer::new(&snn, norm, &StreamConfig::new(10.0, 0.1)).unwrap();
    let mut streamed: HashMap<(String, i64), [f32; 3]> = HashMap::new();
    for f in FrameOrder::new(&trajectories) {
        s.push_state(&f.trajectory.vehicle, &f.state, |u| {
            assert_eq!(u.frame, f.frame);
            let old = streamed.insert((u.vehicle.clone(), u.frame), u.probs);
            assert!(old.is_none(), "two updates of {} at {}", u.vehicle, u.frame);
        });
    }
    // Every grid point with 12 warm steps gives an update, labelled or not.
    assert_eq!(s.counts().updates, x.stats.windows.candidates);
    assert_eq!(s.counts().updates as usize, streamed.len());
    let mut positive = 0;
    for (i, w) in x.windows.iter().enumerate() {
        let got = streamed[&(w.vehicle.clone(), w.end_frame)];
        assert_eq!(
            got,
            offline[i * 3..i * 3 + 3],
            "window {} @ {}",
            w.vehicle,
            w.end_frame
        );
        positive += usize::from(w.label as u8 != 0);
    }
    assert!(positive > 0, "the fixture has lane-change windows");
    // Latency runs from a state's arrival to its update (12 LIF steps and a readout, well
    // under a millisecond), not from the stream's start; an update without one records 0.
    let lat = s.latency().summary();
    assert!(lat.p50_ns > 0 && lat.p50_ns < 1_000_000, "{lat:?}");
}

#[test]
fn raw_observations_give_the_features_the_reader_computes() {
    // Streaming raw NGSIM-like observations runs the same FeatureTracker as extraction: the
    // updates equal those of the replayed states.
    let cfg = ExtractConfig::default();
    let trajectories = ngsim_trajectories(&fixture(), &cfg).unwrap();
    let t = trajectories.iter().max_by_key(|t| t.frames.len()).unwrap();
    let snn = Snn::new(SnnConfig::default(), 5);
    let sc = StreamConfig::new(10.0, 0.1);
    let mut a: Streamer<u8> = Streamer::new(&snn, Normalisation::identity(), &sc).unwrap();
    let mut b: Streamer<u8> = Streamer::new(&snn, Normalisation::identity(), &sc).unwrap();
    let (mut ua, mut ub) = (Vec::new(), Vec::new());
    for st in &t.frames {
        a.push_state(&0, st, |u| ua.push((u.frame, u.probs)));
        let o = Observation {
            frame: st.frame,
            lat: st.lat,
            lane: st.lane,
            lane_centre: st.lane_centre,
            lon: None,
            vx: Some(st.vx),
            ax: Some(st.ax),
            vy: None,
            ay: None,
        };
        b.push_observation(&0, &o, |u| ub.push((u.frame, u.probs)));
    }
    assert!(!ua.is_empty());
    assert_eq!(ua, ub);
}

fn state(frame: i64, v: f64) -> FrameState {
    FrameState {
        frame,
        lat: 0.1 * v,
        lon: None,
        lane: 0,
        lane_centre: 0.0,
        vx: 30.0 + v,
        ax: 0.0,
        vy: 0.05 * v,
        ay: 0.0,
        warm: true,
    }
}

#[test]
fn hundred_thousand_vehicles_stay_in_bounded_memory() {
    // 10 new vehicles per frame, each seen for 20 frames (2 s): about 200 live at a time.
    let snn = Snn::new(SnnConfig::default(), 1);
    let cfg = StreamConfig {
        evict_after_s: 1.0,
        ..StreamConfig::new(10.0, 0.1)
    };
    let mut s: Streamer<u32> = Streamer::new(&snn, Normalisation::identity(), &cfg).unwrap();
    let n = 100_000u32;
    let life = 20i64;
    let per_frame = 10u32;
    let last_frame = i64::from(n / per_frame) + life;
    let mut max_cap = 0;
    for frame in 0..last_frame {
        let newest = ((frame + 1) * i64::from(per_frame)).min(i64::from(n)) as u32;
        let oldest = ((frame - life + 1).max(0) * i64::from(per_frame)).min(i64::from(n)) as u32;
        for id in oldest..newest {
            s.push_state(&id, &state(frame, f64::from(id % 7)), |_| {});
        }
        max_cap = max_cap.max(s.table().capacity());
    }
    let c = s.counts();
    assert_eq!(c.vehicles, u64::from(n));
    // Live: 200 in their life + at most 1.5 s (15 frames × 10) awaiting eviction.
    assert!(c.peak_vehicles <= 200 + 150, "peak {}", c.peak_vehicles);
    assert!(max_cap <= 1024, "capacity {max_cap}");
    assert!(c.evicted >= u64::from(n) - 350);
    assert_eq!(c.updates, u64::from(n) * 9, "20 frames give 9 updates each");
}

#[test]
fn duplicates_out_of_order_and_gaps_are_counted_and_skipped() {
    let snn = Snn::new(SnnConfig::default(), 2);
    for mode in [Mode::Windowed, Mode::Continuous] {
        let cfg = StreamConfig {
            mode,
            ..StreamConfig::new(10.0, 0.1)
        };
        let mut s: Streamer<&str> = Streamer::new(&snn, Normalisation::identity(), &cfg).unwrap();
        let mut updates = Vec::new();
        for f in [0, 1, 2, 2, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 11, 12, 20, 21] {
            s.push_state(&"a", &state(f, 1.0), |u| updates.push(u.frame));
        }
        let c = s.counts();
        assert_eq!((c.duplicates, c.out_of_order, c.gaps), (2, 1, 1));
        assert_eq!(c.states, 18);
        // Frames 0..=12 give updates at 11 and 12; after the gap at 20 the window restarts.
        assert_eq!(updates, vec![11, 12]);
    }
}

#[test]
fn windowed_stream_equals_eval_on_synthetic_highd_at_25_hz() {
    // 25 Hz with a 0.1 s step: steps fall between frames, so this checks the interpolation.
    use spikelane_datasets::extract_highd;
    use spikelane_datasets::replay::highd_trajectories;
    use spikelane_datasets::synth::{SynthConfig, generate, highd_csv::write_highd};
    let dir = tempfile::tempdir().unwrap();
    let cfg = SynthConfig {
        minutes: 0.5,
        seed: 9,
        ..SynthConfig::default()
    };
    let rec = generate(&cfg).unwrap();
    let files = write_highd(dir.path(), &rec[0]).unwrap();
    let inputs = vec![files[0].clone()];
    let x = extract_highd(&inputs, &ExtractConfig::default()).unwrap();
    assert!(!x.windows.is_empty());
    let norm = Normalisation::fit(&x.windows).unwrap();
    let mut snn = Snn::new(SnnConfig::default(), 4);
    let ds = Dataset::select(&x.windows, &norm, |_| true);
    let mut offline = vec![0f32; ds.len() * 3];
    snn.predict_proba(&ds.x, &mut offline);
    let trajectories = highd_trajectories(&inputs).unwrap().remove(0);
    let rate = trajectories[0].frame_rate;
    assert_eq!(rate, 25.0);
    let mut s: Streamer<String> = Streamer::new(&snn, norm, &StreamConfig::new(rate, 0.1)).unwrap();
    let mut streamed: HashMap<(String, i64), [f32; 3]> = HashMap::new();
    for f in FrameOrder::new(&trajectories) {
        s.push_state(&f.trajectory.vehicle, &f.state, |u| {
            streamed.insert((u.vehicle.clone(), u.frame), u.probs);
        });
    }
    assert_eq!(s.counts().updates, x.stats.windows.candidates);
    for (i, w) in x.windows.iter().enumerate() {
        assert_eq!(
            streamed[&(w.vehicle.clone(), w.end_frame)],
            offline[i * 3..i * 3 + 3],
            "window {} @ {}",
            w.vehicle,
            w.end_frame
        );
    }
}
