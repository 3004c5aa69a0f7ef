//! Windows → the flat, normalised arrays the models consume ([`crate::Batch`] layout), model
//! outputs → a predictions CSV, and a seeded synthetic window generator for tests and benchmarks.

use crate::normalise::Normalisation;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use spikelane_datasets::{DataError, Label, N_CLASSES, N_FEATURES, Split, WINDOW_STEPS, Window};
use std::path::Path;

/// Values per window in the flat layout (12 steps × 5 features).
pub const WINDOW_LEN: usize = WINDOW_STEPS * N_FEATURES;

/// The windows of one split, normalised and flattened.
///
/// `x[(i * 12 + t) * 5 + f]` is feature `f` of step `t` of window `i`; `y[i]` its class;
/// `index[i]` its position in the slice of windows it was built from.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dataset {
    pub x: Vec<f32>,
    pub y: Vec<u8>,
    pub index: Vec<usize>,
}

impl Dataset {
    /// The windows of `split` among `windows`, normalised with `norm`.
    pub fn from_windows(windows: &[Window], split: Split, norm: &Normalisation) -> Dataset {
        Dataset::select(windows, norm, |w| w.split == split)
    }

    /// The windows for which `keep` is true, normalised with `norm`.
    pub fn select(
        windows: &[Window],
        norm: &Normalisation,
        keep: impl Fn(&Window) -> bool,
    ) -> Dataset {
        let mut ds = Dataset::default();
        for (i, w) in windows.iter().enumerate().filter(|(_, w)| keep(w)) {
            let start = ds.x.len();
            ds.x.resize(start + WINDOW_LEN, 0.0);
            norm.apply(w, &mut ds.x[start..]);
            ds.y.push(w.label as u8);
            ds.index.push(i);
        }
        ds
    }

    /// Number of windows.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// True when there is no window.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    /// Window `i`'s 60 values.
    pub fn window(&self, i: usize) -> &[f32] {
        &self.x[i * WINDOW_LEN..(i + 1) * WINDOW_LEN]
    }

    /// Windows per class.
    pub fn class_counts(&self) -> [usize; N_CLASSES] {
        let mut counts = [0; N_CLASSES];
        for &y in &self.y {
            counts[usize::from(y)] += 1;
        }
        counts
    }
}

/// The header of the predictions CSV: one row per window, the window's identity and label
/// (0 keep, 1 left, 2 right) and the model's three class probabilities.
pub const PREDICTIONS_HEADER: [&str; 8] = [
    "split",
    "source",
    "vehicle",
    "end_frame",
    "label",
    "p_keep",
    "p_left",
    "p_right",
];

/// Writes `probs[k * 3 + c]` of the windows `windows[ds.index[k]]` as a predictions CSV
/// ([`PREDICTIONS_HEADER`]), atomically.
pub fn write_predictions_csv(
    path: &Path,
    windows: &[Window],
    ds: &Dataset,
    probs: &[f32],
) -> Result<(), DataError> {
    let csv_err = |e: csv::Error| DataError::io(path, std::io::Error::other(e));
    spikelane_datasets::io::write_atomic(path, |out| {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(PREDICTIONS_HEADER).map_err(csv_err)?;
        for (&i, p) in ds.index.iter().zip(probs.chunks_exact(N_CLASSES)) {
            let win = &windows[i];
            w.write_record([
                win.split.name().to_string(),
                win.source.clone(),
                win.vehicle.clone(),
                win.end_frame.to_string(),
                win.label.index().to_string(),
                p[0].to_string(),
                p[1].to_string(),
                p[2].to_string(),
            ])
            .map_err(csv_err)?;
        }
        w.flush().map_err(|e| DataError::io(path, e))
    })
}

/// `n` seeded synthetic windows that look like highway traffic: keep windows wander around the
/// lane centre, left / right windows drift sideways with a growing lateral speed, with enough
/// noise that classes overlap. Classes are drawn 60 % keep, 20 % left, 20 % right; one vehicle
/// per window, split 70 / 15 / 15 % train / val / test. For tests and benchmarks only.
pub fn synthetic_windows(n: usize, seed: u64) -> Vec<Window> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0f32, 1.0).expect("unit normal");
    (0..n)
        .map(|i| {
            let label = match rng.random_range(0..10) {
                0 | 1 => Label::Left,
                2 | 3 => Label::Right,
                _ => Label::Keep,
            };
            let side = match label {
                Label::Keep => 0.0,
                Label::Left => 1.0,
                Label::Right => -1.0,
            };
            // How far into the manoeuvre the window ends (0 = not started yet).
            let progress: f32 = rng.random_range(0.0..1.0);
            let vx0: f32 = rng.random_range(15.0..35.0);
            let mut dy = 0.4 * noise.sample(&mut rng);
            let mut x = [[0f32; N_FEATURES]; WINDOW_STEPS];
            let mut vy_prev = 0.0;
            for (t, step) in x.iter_mut().enumerate() {
                let phase = progress * (t + 1) as f32 / WINDOW_STEPS as f32;
                let vy = side * 0.9 * phase + 0.25 * noise.sample(&mut rng);
                dy += 0.1 * vy;
                let ax = 0.3 * noise.sample(&mut rng);
                step[0] = dy;
                step[1] = vx0 + 0.1 * t as f32 * ax;
                step[2] = ax;
                step[3] = vy;
                step[4] = (vy - vy_prev) / 0.1 * 0.2;
                vy_prev = vy;
            }
            let split = match rng.random_range(0..20) {
                0..14 => Split::Train,
                14..17 => Split::Val,
                _ => Split::Test,
            };
            Window {
                split,
                source: "synthetic".into(),
                vehicle: i.to_string(),
                end_frame: 11,
                label,
                x,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn select_keeps_order_and_layout() {
        let windows = synthetic_windows(50, 1);
        let norm = Normalisation::identity();
        let ds = Dataset::from_windows(&windows, Split::Train, &norm);
        assert!(!ds.is_empty());
        assert_eq!(ds.x.len(), ds.len() * WINDOW_LEN);
        for (k, &i) in ds.index.iter().enumerate() {
            let w = &windows[i];
            assert_eq!(w.split, Split::Train);
            assert_eq!(ds.y[k], w.label as u8);
            assert_eq!(ds.window(k)[7 * 5 + 3], w.x[7][3]);
        }
        let total: usize = Split::ALL
            .iter()
            .map(|&s| Dataset::from_windows(&windows, s, &norm).len())
            .sum();
        assert_eq!(total, 50);
        assert_eq!(ds.class_counts().iter().sum::<usize>(), ds.len());
    }

    #[test]
    fn predictions_csv_has_one_row_per_window() {
        let mut windows = synthetic_windows(4, 2);
        windows[1].vehicle = "7,b".into();
        let ds = Dataset::select(&windows, &Normalisation::identity(), |_| true);
        let probs: Vec<f32> = (0..12).map(|i| i as f32 / 12.0).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        write_predictions_csv(&path, &windows, &ds, &probs).unwrap();
        let mut rdr = csv::Reader::from_path(&path).unwrap();
        assert_eq!(rdr.headers().unwrap(), PREDICTIONS_HEADER.as_slice());
        let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 4);
        assert_eq!(&rows[1][2], "7,b");
        assert_eq!(&rows[1][4], windows[1].label.index().to_string());
        assert_eq!(rows[2][6].parse::<f32>().unwrap(), 7.0 / 12.0);
    }

    #[test]
    fn synthetic_is_seeded() {
        assert_eq!(synthetic_windows(20, 3), synthetic_windows(20, 3));
        assert_ne!(synthetic_windows(20, 3), synthetic_windows(20, 4));
    }
}
