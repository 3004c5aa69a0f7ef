//! The LSTM's hand-written BPTT against central finite differences (in f64), for every
//! parameter tensor, plus the paper-size parameter count, chunking, f32 vs f64, determinism and
//! a short descent on a separable problem.
//!
//! Gradient check: `Lstm<f64>` runs the same code as the f32 model; ε = 1e-5 and
//! `|fd − g| ≤ 1e-8 + 1e-5 · max(|fd|, |g|)`. Every entry of every tensor at H = 5 (weights
//! scaled ×6 so that gates saturate partly), and 6 random entries per tensor at H = 256.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_models::lstm::{CHUNK, Lstm, LstmConfig, LstmError};
use spikelane_models::{Batch, Classifier};

const VALUES_PER_WINDOW: usize = 12 * 5;

fn random_windows(n: usize, seed: u64) -> (Vec<f64>, Vec<u8>, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x = (0..n * VALUES_PER_WINDOW)
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let y = (0..n).map(|_| rng.random_range(0..3u8)).collect();
    let w = (0..n).map(|_| rng.random_range(0.2..3.0f32)).collect();
    (x, y, w)
}

/// Checks `∂L/∂θ_k` against `(L(θ + ε e_k) − L(θ − ε e_k)) / 2ε` for the given entries.
fn check_entries(lstm: &mut Lstm<f64>, x: &[f64], y: &[u8], w: &[f32], entries: &[(&str, usize)]) {
    let mut grad = vec![0.0; lstm.parameters().len()];
    lstm.loss_and_grad(x, y, Some(w), &mut grad);
    let mut scratch = vec![0.0; grad.len()];
    let eps = 1e-5;
    for &(name, k) in entries {
        let orig = lstm.parameters()[k];
        lstm.parameters_mut()[k] = orig + eps;
        let up = lstm.loss_and_grad(x, y, Some(w), &mut scratch);
        lstm.parameters_mut()[k] = orig - eps;
        let down = lstm.loss_and_grad(x, y, Some(w), &mut scratch);
        lstm.parameters_mut()[k] = orig;
        let fd = (up - down) / (2.0 * eps);
        let tol = 1e-8 + 1e-5 * fd.abs().max(grad[k].abs());
        assert!(
            (fd - grad[k]).abs() <= tol,
            "{name}[{k}]: finite difference {fd:e}, BPTT {:e}",
            grad[k]
        );
    }
}

#[test]
fn paper_size_lstm_has_269_059_parameters() {
    let lstm: Lstm = Lstm::new(&LstmConfig::default()).unwrap();
    assert_eq!(lstm.n_params(), 269_059);
    let bound = 1.0 / 16.0;
    assert!(lstm.params().iter().all(|v| v.abs() <= bound));
}

#[test]
fn every_parameter_of_a_small_lstm_matches_finite_differences() {
    let mut lstm: Lstm<f64> = Lstm::new(&LstmConfig { hidden: 5, seed: 3 }).unwrap();
    // Larger weights than the init so that gates saturate partly and every term matters.
    for v in lstm.parameters_mut() {
        *v *= 6.0;
    }
    let (x, y, w) = random_windows(4, 11);
    let layout = *lstm.layout();
    let entries: Vec<(&str, usize)> = layout
        .tensors()
        .into_iter()
        .flat_map(|(name, range, _)| range.map(move |k| (name, k)))
        .collect();
    assert_eq!(entries.len(), layout.len());
    check_entries(&mut lstm, &x, &y, &w, &entries);
}

#[test]
fn sampled_parameters_of_the_paper_size_lstm_match_finite_differences() {
    let mut lstm: Lstm<f64> = Lstm::new(&LstmConfig::default()).unwrap();
    let (x, y, w) = random_windows(3, 5);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let entries: Vec<(&str, usize)> = lstm
        .layout()
        .tensors()
        .into_iter()
        .flat_map(|(name, range, _)| {
            let picks: Vec<usize> = (0..6).map(|_| rng.random_range(range.clone())).collect();
            picks.into_iter().map(move |k| (name, k))
        })
        .collect();
    check_entries(&mut lstm, &x, &y, &w, &entries);
}

#[test]
fn a_batch_larger_than_a_chunk_gives_the_weighted_mean_of_its_parts() {
    let cfg = LstmConfig { hidden: 4, seed: 1 };
    let mut lstm: Lstm<f64> = Lstm::new(&cfg).unwrap();
    let n = CHUNK + 40;
    let (x, y, w) = random_windows(n, 2);
    let p = lstm.parameters().len();
    let mut g_all = vec![0.0; p];
    let l_all = lstm.loss_and_grad(&x, &y, Some(&w), &mut g_all);
    let split = 100;
    let w_sum = |ws: &[f32]| ws.iter().map(|&v| f64::from(v)).sum::<f64>();
    let (wa, wb) = (w_sum(&w[..split]), w_sum(&w[split..]));
    let (mut ga, mut gb) = (vec![0.0; p], vec![0.0; p]);
    let la = lstm.loss_and_grad(
        &x[..split * VALUES_PER_WINDOW],
        &y[..split],
        Some(&w[..split]),
        &mut ga,
    );
    let lb = lstm.loss_and_grad(
        &x[split * VALUES_PER_WINDOW..],
        &y[split..],
        Some(&w[split..]),
        &mut gb,
    );
    let mix = |a: f64, b: f64| (wa * a + wb * b) / (wa + wb);
    assert!((l_all - mix(la, lb)).abs() < 1e-12);
    for k in 0..p {
        assert!((g_all[k] - mix(ga[k], gb[k])).abs() < 1e-12, "param {k}");
    }
}

#[test]
fn f32_model_agrees_with_f64_model() {
    let cfg = LstmConfig {
        hidden: 32,
        seed: 4,
    };
    let mut l32: Lstm = Lstm::new(&cfg).unwrap();
    let mut l64: Lstm<f64> = Lstm::new(&cfg).unwrap();
    let (x, y, w) = random_windows(20, 8);
    let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let mut g32 = vec![0.0f32; l32.n_params()];
    let mut g64 = vec![0.0f64; g32.len()];
    let loss32 = l32.loss_grad(
        &Batch {
            x: &x32,
            y: &y,
            weight: Some(&w),
        },
        &mut g32,
    );
    let loss64 = l64.loss_and_grad(&x, &y, Some(&w), &mut g64);
    assert!((f64::from(loss32) - loss64).abs() < 1e-5);
    let scale = g64.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in g32.iter().zip(&g64) {
        assert!((f64::from(*a) - b).abs() < 1e-4 * scale);
    }
    let mut p32 = vec![0.0f32; 60];
    let mut p64 = vec![0.0f64; 60];
    l32.predict_proba(&x32, &mut p32);
    l64.probabilities(&x, &mut p64);
    for (row32, row64) in p32.chunks(3).zip(p64.chunks(3)) {
        assert!((row32.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        for (a, b) in row32.iter().zip(row64) {
            assert!((f64::from(*a) - b).abs() < 1e-5);
        }
    }
}

#[test]
fn same_seed_same_model_and_saved_parts_round_trip() {
    let cfg = LstmConfig {
        hidden: 8,
        seed: 21,
    };
    let a: Lstm = Lstm::new(&cfg).unwrap();
    let b: Lstm = Lstm::new(&cfg).unwrap();
    let c: Lstm = Lstm::new(&LstmConfig {
        seed: 22,
        ..cfg.clone()
    })
    .unwrap();
    assert_eq!(a.params(), b.params());
    assert_ne!(a.params(), c.params());
    let restored = Lstm::from_parts(cfg.clone(), a.params().to_vec()).unwrap();
    assert_eq!(restored.params(), a.params());
    let err = Lstm::<f32>::from_parts(cfg.clone(), vec![0.0; 10]).unwrap_err();
    assert_eq!(
        err,
        LstmError::ParamCount {
            hidden: 8,
            expected: a.n_params(),
            found: 10
        }
    );
    assert!(err.to_string().contains("10 were given"));
    let mut bad = a.params().to_vec();
    bad[7] = f32::NAN;
    assert!(matches!(
        Lstm::from_parts(cfg, bad),
        Err(LstmError::NonFinite { index: 7, .. })
    ));
    assert_eq!(
        Lstm::<f32>::new(&LstmConfig { hidden: 0, seed: 0 }).unwrap_err(),
        LstmError::ZeroHidden(0)
    );
}

#[test]
fn gradient_descent_learns_a_separable_problem() {
    // Class = sign pattern of the mean of feature 0 over the window: < −0.3 right, > 0.3 left.
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let n = 96;
    let mut x = vec![0.0f32; n * VALUES_PER_WINDOW];
    let mut y = vec![0u8; n];
    for i in 0..n {
        let class = (i % 3) as u8;
        let level = [0.0f32, 1.0, -1.0][class as usize];
        for t in 0..12 {
            for f in 0..5 {
                let noise = rng.random_range(-0.3..0.3f32);
                x[(i * 12 + t) * 5 + f] = if f == 0 {
                    level * t as f32 / 6.0 + noise
                } else {
                    noise
                };
            }
        }
        y[i] = class;
    }
    let mut lstm: Lstm = Lstm::new(&LstmConfig {
        hidden: 16,
        seed: 2,
    })
    .unwrap();
    let mut grad = vec![0.0; lstm.n_params()];
    let batch = Batch {
        x: &x,
        y: &y,
        weight: None,
    };
    let first = lstm.loss_grad(&batch, &mut grad);
    let mut last = first;
    for _ in 0..150 {
        last = lstm.loss_grad(&batch, &mut grad);
        for (p, g) in lstm.params_mut().iter_mut().zip(&grad) {
            *p -= 0.5 * g;
        }
    }
    assert!(first > 1.0 && last < 0.1, "loss {first} -> {last}");
    let mut probs = vec![0.0; n * 3];
    lstm.predict_proba(&x, &mut probs);
    let correct = probs
        .chunks(3)
        .zip(&y)
        .filter(|(p, y)| {
            let arg = (0..3).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
            arg == usize::from(**y)
        })
        .count();
    assert_eq!(correct, n);
}

#[test]
fn lstm_config_round_trips_through_ron() {
    let cfg = LstmConfig {
        hidden: 12,
        seed: 99,
    };
    let text = ron::to_string(&cfg).unwrap();
    assert_eq!(ron::from_str::<LstmConfig>(&text).unwrap(), cfg);
    assert_eq!(
        ron::from_str::<LstmConfig>("()").unwrap(),
        LstmConfig::default()
    );
    assert!(ron::from_str::<LstmConfig>("(hiden: 3)").is_err());
}

#[test]
fn named_arrays_round_trip_and_name_what_is_wrong() {
    let cfg = LstmConfig { hidden: 6, seed: 2 };
    let lstm: Lstm = Lstm::new(&cfg).unwrap();
    let arrays = lstm.named_arrays();
    let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["w_ih", "w_hh", "b", "w_out", "b_out"]);
    assert_eq!(arrays[1].shape, vec![24, 6]);
    let back = Lstm::from_named_arrays(cfg.clone(), &arrays).unwrap();
    assert_eq!(back.params(), lstm.params());
    let mut missing = arrays.clone();
    missing.remove(2);
    assert_eq!(
        Lstm::from_named_arrays(cfg.clone(), &missing)
            .unwrap_err()
            .to_string(),
        "LSTM weights.b is missing"
    );
    let mut wrong = arrays.clone();
    wrong[3].shape = vec![6, 3];
    assert!(
        Lstm::from_named_arrays(cfg.clone(), &wrong)
            .unwrap_err()
            .to_string()
            .contains("weights.w_out has 6 rows, expected 3")
    );
    let mut extra = arrays;
    extra.push(spikelane_models::named::array("w_hh2", &[1], &[0.0]));
    assert!(
        Lstm::from_named_arrays(cfg, &extra)
            .unwrap_err()
            .to_string()
            .contains("weights.w_hh2 is not a weight")
    );
}

/// Predictions always use the current parameters: after a gradient call and a parameter
/// update, and on a model that never computed a gradient (a loaded one), they equal those of a
/// fresh model built from the same parameters.
#[test]
fn predictions_follow_parameter_updates() {
    let cfg = LstmConfig { hidden: 8, seed: 4 };
    let (x, y, _) = random_windows(5, 9);
    let x: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let mut trained: Lstm = Lstm::new(&cfg).unwrap();
    let mut grad = vec![0f32; trained.n_params()];
    let batch = Batch {
        x: &x,
        y: &y,
        weight: None,
    };
    trained.loss_grad(&batch, &mut grad);
    for (p, g) in trained.params_mut().iter_mut().zip(&grad) {
        *p -= 0.5 * g;
    }
    let mut after_step = vec![0f32; 15];
    trained.predict_proba(&x, &mut after_step);
    let mut fresh = Lstm::from_parts(cfg, trained.params().to_vec()).unwrap();
    let mut reference = vec![0f32; 15];
    fresh.predict_proba(&x, &mut reference);
    assert_eq!(after_step, reference);
}
