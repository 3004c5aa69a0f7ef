//! Frame-by-frame replay reproduces the offline windows exactly: a streaming predictor that
//! keeps each vehicle's recent states (from [`replay::FrameOrder`]) and builds the window of every
//! grid point completed at the current frame gets the same features as `extract`.

use spikelane_datasets::extract::{ExtractConfig, extract_ngsim};
use spikelane_datasets::features::FrameState;
use spikelane_datasets::replay::{self, FrameOrder};
use spikelane_datasets::windowing::{grid_points_ending_at, window_features};
use spikelane_datasets::{N_FEATURES, WINDOW_STEPS};
use std::collections::HashMap;
use std::path::Path;

type Features = [[f32; N_FEATURES]; WINDOW_STEPS];

#[test]
fn replayed_windows_equal_extracted_windows() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/us101-slice.csv");
    let cfg = ExtractConfig {
        lane_centres_ft: Some(vec![7.3, 18.7, 30.0, 40.9, 52.0]),
        ..ExtractConfig::default()
    };
    let offline = extract_ngsim(std::slice::from_ref(&path), &cfg).unwrap();
    let trajectories = replay::ngsim_trajectories(&path, &cfg).unwrap();
    let step = cfg.window.step_s;
    // Bounded history: 3 s is more than the 1.1 s a window spans.
    let keep = 30;
    let mut history: HashMap<&str, Vec<FrameState>> = HashMap::new();
    let mut streamed: HashMap<(String, i64), Features> = HashMap::new();
    for f in FrameOrder::new(&trajectories) {
        let h = history.entry(f.trajectory.vehicle.as_str()).or_default();
        h.push(f.state);
        if h.len() > keep {
            h.remove(0);
        }
        let rate = f.trajectory.frame_rate;
        for k in grid_points_ending_at(f.frame, rate, step) {
            if let Some(x) = window_features(h, rate, step, k) {
                streamed.insert((f.trajectory.vehicle.clone(), f.frame), x);
            }
        }
    }
    assert!(!offline.windows.is_empty());
    for w in &offline.windows {
        let s = streamed
            .get(&(w.vehicle.clone(), w.end_frame))
            .unwrap_or_else(|| panic!("no streamed window for {} {}", w.vehicle, w.end_frame));
        assert_eq!(s, &w.x, "{} {}", w.vehicle, w.end_frame);
    }
    // Offline keeps only labelled windows; streaming sees every complete one.
    assert_eq!(
        streamed.len() as u64,
        offline.stats.windows.candidates,
        "every candidate window is streamed"
    );
}

#[test]
fn grid_points_at_25_hz() {
    // Steps of 2.5 frames: grid point k ends at frame ceil(2.5 k).
    let ends: Vec<(i64, Vec<i64>)> = (0..=6)
        .map(|f| (f, grid_points_ending_at(f, 25.0, 0.1).collect()))
        .collect();
    assert_eq!(
        ends,
        vec![
            (0, vec![0]),
            (1, vec![]),
            (2, vec![]),
            (3, vec![1]),
            (4, vec![]),
            (5, vec![2]),
            (6, vec![])
        ]
    );
}
