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
    let mut s: Streamer<String> = Streamer::new(
        &snn.to_network().unwrap(),
        norm,
        &StreamConfig::new(10.0, 0.1),
    )
    .unwrap();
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
    let mut a: Streamer<u8> =
        Streamer::new(&snn.to_network().unwrap(), Normalisation::identity(), &sc).unwrap();
    let mut b: Streamer<u8> =
        Streamer::new(&snn.to_network().unwrap(), Normalisation::identity(), &sc).unwrap();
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
    let mut s: Streamer<u32> =
        Streamer::new(&snn.to_network().unwrap(), Normalisation::identity(), &cfg).unwrap();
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

/// One state with an outlier frame (2^31 − 1, the largest stdin takes) in a stream of 50 live
/// vehicles: no live vehicle loses its window, sweeps go on evicting the vehicles that leave,
/// the outlier's vehicle is dropped, and a run of states on a new time base moves the clock.
#[test]
fn an_outlier_frame_neither_evicts_the_live_vehicles_nor_stops_the_sweeps() {
    let snn = Snn::new(SnnConfig::default(), 6);
    let network = snn.to_network().unwrap();
    let cfg = StreamConfig::new(10.0, 0.1); // evict after 2 s = 20 frames
    let run = |outlier: bool| {
        let mut s: Streamer<u32> =
            Streamer::new(&network, Normalisation::identity(), &cfg).unwrap();
        let mut updates = Vec::new();
        for frame in 0..200i64 {
            // Vehicles 0..50 live throughout; 100 + k lives for frames 10k..10k + 15.
            let mut ids: Vec<u32> = (0..50).collect();
            ids.extend(
                (0..20u32)
                    .filter(|k| (i64::from(*k) * 10..i64::from(*k) * 10 + 15).contains(&frame))
                    .map(|k| 100 + k),
            );
            for id in ids {
                s.push_state(&id, &state(frame, f64::from(id % 5)), |u| {
                    updates.push((*u.vehicle, u.frame, u.probs));
                });
            }
            if outlier && frame == 60 {
                s.push_state(&999, &state(i64::from(i32::MAX), 1.0), |_| {});
            }
        }
        (updates, s.counts(), s.table().len())
    };
    let (clean, c0, live0) = run(false);
    let (with_outlier, c1, live1) = run(true);
    assert_eq!(
        clean, with_outlier,
        "the live vehicles' updates are untouched"
    );
    assert_eq!(
        (c0.clock_jumps, c1.clock_jumps, c1.clock_rebases),
        (0, 1, 0)
    );
    // Vehicles 100..=115 left by frame 170, 30 frames (1.5 × evict-after) before the end.
    assert!(c0.evicted >= 16, "{} evicted", c0.evicted);
    assert_eq!(
        c1.evicted,
        c0.evicted + 1,
        "and dropped the outlier's vehicle"
    );
    assert_eq!(live1, live0);

    // A new time base (every vehicle 10^6 frames on): the clock follows after a run of
    // REBASE_AFTER states, and the vehicles of the old base are evicted.
    let mut s: Streamer<u32> = Streamer::new(&network, Normalisation::identity(), &cfg).unwrap();
    for frame in (0..30).chain(1_000_000..1_000_030) {
        for id in 0..10 {
            let id = if frame >= 1_000_000 { id + 10 } else { id };
            s.push_state(&id, &state(frame, 1.0), |_| {});
        }
    }
    let c = s.counts();
    assert_eq!(c.clock_rebases, 1);
    assert_eq!(
        c.clock_jumps,
        u64::from(spikelane::stream::state::REBASE_AFTER)
    );
    assert_eq!(s.table().len(), 10, "only the new base's vehicles are held");
}

#[test]
fn duplicates_out_of_order_and_gaps_are_counted_and_skipped() {
    let snn = Snn::new(SnnConfig::default(), 2);
    for mode in [Mode::Windowed, Mode::Continuous] {
        let cfg = StreamConfig {
            mode,
            ..StreamConfig::new(10.0, 0.1)
        };
        let mut s: Streamer<&str> =
            Streamer::new(&snn.to_network().unwrap(), Normalisation::identity(), &cfg).unwrap();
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
    let mut s: Streamer<String> = Streamer::new(
        &snn.to_network().unwrap(),
        norm,
        &StreamConfig::new(rate, 0.1),
    )
    .unwrap();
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

/// NIR graphs (the committed snnTorch fixtures), streamed windowed on raw features, give on
/// every US-101 window the dense executor's probabilities over that window (the way `eval` runs
/// imported networks: another executor, from rest, 12 steps): bit for bit for the two-layer
/// feed-forward graph (per-vehicle state on the streaming network); for the recurrent and the
/// current-based graphs, which each update re-runs on the event-driven executor, within the
/// f32 tolerance of event against dense.
#[test]
fn nir_graphs_stream_as_the_dense_executor_runs_their_windows() {
    use spikelane_engine::{DenseExecutor, Float, softmax};
    let cfg = ExtractConfig::default();
    let x = extract_ngsim(&[fixture()], &cfg).unwrap();
    let raw = Dataset::select(&x.windows, &Normalisation::identity(), |_| true);
    let trajectories = ngsim_trajectories(&fixture(), &cfg).unwrap();
    for (name, tolerance) in [("two_hidden", 0.0), ("recurrent", 1e-5), ("cubalif", 1e-5)] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join(format!("tests/fixtures/nir/{name}.nir"));
        let graph = spikelane_nir::NirFile::read(&path).unwrap().graph;
        let network = spikelane_nir::to_network(&graph).unwrap().network;
        let mut dense = DenseExecutor::new(&network, Float).unwrap();
        let mut s: Streamer<String> = Streamer::new(
            &network,
            Normalisation::identity(),
            &StreamConfig::new(10.0, 0.1),
        )
        .unwrap();
        let mut streamed: HashMap<(String, i64), [f32; 3]> = HashMap::new();
        for f in FrameOrder::new(&trajectories) {
            s.push_state(&f.trajectory.vehicle, &f.state, |u| {
                streamed.insert((u.vehicle.clone(), u.frame), u.probs);
            });
        }
        assert_eq!(s.counts().updates, x.stats.windows.candidates, "{name}");
        let distinct: std::collections::HashSet<[u32; 3]> =
            streamed.values().map(|p| p.map(f32::to_bits)).collect();
        assert!(
            distinct.len() > 10,
            "{name}: {} distinct outputs",
            distinct.len()
        );
        let mut worst = 0f32;
        for (i, w) in x.windows.iter().enumerate() {
            let record = dense.run_frames(12, &raw.x[i * 60..(i + 1) * 60]).unwrap();
            let want = softmax(&record.logits);
            let got = streamed[&(w.vehicle.clone(), w.end_frame)];
            for c in 0..3 {
                worst = worst.max((got[c] - want[c]).abs());
            }
        }
        assert!(worst <= tolerance, "{name}: |Δp| up to {worst}");
    }
}
