//! The ESN: reservoir construction, the state update against a naive f64 reference and a
//! hand-computed one-unit case, the readout gradient, ridge fitting and error reporting.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_models::esn::{Esn, EsnConfig, EsnError, Reservoir};
use spikelane_models::{Batch, Classifier, softmax_readout};

const PER_WINDOW: usize = 60;

/// Windows whose class sets the drift of feature 0 (keep 0, left +, right −), with noise.
fn drifting_windows(n: usize, seed: u64) -> (Vec<f32>, Vec<u8>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = vec![0.0f32; n * PER_WINDOW];
    let y: Vec<u8> = (0..n).map(|i| (i % 3) as u8).collect();
    for i in 0..n {
        let slope = [0.0f32, 1.0, -1.0][usize::from(y[i])];
        for t in 0..12 {
            for f in 0..5 {
                let noise = rng.random_range(-0.4..0.4f32);
                x[(i * 12 + t) * 5 + f] = if f == 0 {
                    slope * t as f32 / 6.0 + noise
                } else {
                    noise
                };
            }
        }
    }
    (x, y)
}

fn accuracy(model: &mut impl Classifier, x: &[f32], y: &[u8]) -> f64 {
    let mut probs = vec![0.0; y.len() * 3];
    model.predict_proba(x, &mut probs);
    let hits = probs
        .chunks(3)
        .zip(y)
        .filter(|(p, y)| (0..3).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap() == usize::from(**y))
        .count();
    hits as f64 / y.len() as f64
}

/// `h_12` by the definition, in f64 with exact tanh and a dense `W`.
fn reference_states(r: &Reservoir, x: &[f32]) -> Vec<f64> {
    let n = r.units;
    let mut dense = vec![0.0f64; n * n];
    for u in 0..n {
        for e in r.row_ptr[u] as usize..r.row_ptr[u + 1] as usize {
            dense[u * n + r.col[e] as usize] = f64::from(r.val[e]);
        }
    }
    let a = f64::from(r.leak_rate);
    let mut out = Vec::new();
    for win in x.chunks(PER_WINDOW) {
        let mut h = vec![0.0f64; n];
        for t in 0..12 {
            let xt = &win[t * 5..t * 5 + 5];
            let next: Vec<f64> = (0..n)
                .map(|u| {
                    let pre = f64::from(r.bias[u])
                        + (0..5)
                            .map(|f| f64::from(r.w_in[u * 5 + f]) * f64::from(xt[f]))
                            .sum::<f64>()
                        + (0..n).map(|v| dense[u * n + v] * h[v]).sum::<f64>();
                    (1.0 - a) * h[u] + a * pre.tanh()
                })
                .collect();
            h = next;
        }
        out.extend(h);
    }
    out
}

#[test]
fn default_esn_has_1503_parameters_and_the_requested_spectral_radius() {
    let cfg = EsnConfig::default();
    let esn = Esn::new(&cfg).unwrap();
    assert_eq!(esn.n_params(), 1_503);
    let r = esn.reservoir();
    assert_eq!(r.row_ptr.len(), 501);
    assert!(
        r.row_ptr.windows(2).all(|w| w[1] - w[0] == 10),
        "fixed in-degree 10"
    );
    for u in 0..500 {
        let cols = &r.col[r.row_ptr[u] as usize..r.row_ptr[u + 1] as usize];
        assert!(
            cols.windows(2).all(|w| w[0] < w[1]),
            "distinct sorted sources"
        );
    }
    // Re-estimated from another start vector.
    let rho = r.spectral_radius(12345);
    assert!((rho - 0.9).abs() < 2e-3, "spectral radius {rho}");
    assert!(r.w_in.iter().all(|v| v.abs() <= 0.5) && r.bias.iter().all(|v| v.abs() <= 0.2));
    r.validate().unwrap();
}

#[test]
fn same_seed_same_network() {
    let cfg = EsnConfig {
        units: 60,
        ..EsnConfig::default()
    };
    let (a, b) = (Esn::new(&cfg).unwrap(), Esn::new(&cfg).unwrap());
    let c = Esn::new(&EsnConfig {
        seed: 1,
        ..cfg.clone()
    })
    .unwrap();
    assert_eq!(a.reservoir(), b.reservoir());
    assert_eq!(a.params(), b.params());
    assert_ne!(a.reservoir(), c.reservoir());
}

#[test]
fn states_match_the_definition_computed_naively() {
    let cfg = EsnConfig {
        units: 40,
        connectivity: 0.2,
        leak_rate: 0.3,
        input_scaling: 1.0,
        ..EsnConfig::default()
    };
    let esn = Esn::new(&cfg).unwrap();
    let (x, _) = drifting_windows(70, 3); // more than one chunk of lanes, not a multiple of it
    let got = esn.features(&x);
    let want = reference_states(esn.reservoir(), &x);
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert!((f64::from(*g) - w).abs() < 2e-5, "{g} vs {w}");
    }
}

#[test]
fn one_unit_reservoir_by_hand() {
    // N = 1: W = [±ρ] (its own spectral radius is |w|), h_t = (1 − a) h + a tanh(w_in·x_t + w h + b).
    let cfg = EsnConfig {
        units: 1,
        connectivity: 1.0,
        spectral_radius: 0.5,
        leak_rate: 0.25,
        ..EsnConfig::default()
    };
    let esn = Esn::new(&cfg).unwrap();
    let r = esn.reservoir();
    assert_eq!(r.val.len(), 1);
    assert!((r.val[0].abs() - 0.5).abs() < 1e-6);
    let x: Vec<f32> = (0..60).map(|i| (i as f32 * 0.37).sin()).collect();
    let mut h = 0.0f64;
    for t in 0..12 {
        let drive: f64 = (0..5)
            .map(|f| f64::from(r.w_in[f]) * f64::from(x[t * 5 + f]))
            .sum();
        h = 0.75 * h + 0.25 * (drive + f64::from(r.val[0]) * h + f64::from(r.bias[0])).tanh();
    }
    assert!((f64::from(esn.features(&x)[0]) - h).abs() < 1e-6);
}

#[test]
fn loss_grad_is_the_softmax_readout_gradient_on_the_final_states() {
    let cfg = EsnConfig {
        units: 50,
        ..EsnConfig::default()
    };
    let mut esn = Esn::new(&cfg).unwrap();
    let n = 300; // more than one chunk
    let (x, y) = drifting_windows(n, 5);
    let w: Vec<f32> = (0..n).map(|i| 0.5 + (i % 4) as f32).collect();
    let mut grad = vec![0.0f32; esn.n_params()];
    let loss = esn.loss_grad(
        &Batch {
            x: &x,
            y: &y,
            weight: Some(&w),
        },
        &mut grad,
    );
    let feats: Vec<f64> = esn.features(&x).iter().map(|&v| f64::from(v)).collect();
    let p: Vec<f64> = esn.params().iter().map(|&v| f64::from(v)).collect();
    let (w_out, b_out) = p.split_at(150);
    let mut z = vec![0.0f64; n * 3];
    softmax_readout::logits(w_out, b_out, &feats, 50, &mut z);
    let want_loss = softmax_readout::nll_backward(
        &mut z,
        &y,
        Some(&w),
        softmax_readout::total_weight(n, Some(&w)),
    );
    let (mut gw, mut gb) = (vec![0.0; 150], vec![0.0; 3]);
    softmax_readout::backward(&z, &feats, 50, w_out, &mut gw, &mut gb, None);
    assert!((f64::from(loss) - want_loss).abs() < 1e-5);
    for (g, want) in grad.iter().zip(gw.iter().chain(&gb)) {
        assert!((f64::from(*g) - want).abs() < 1e-6);
    }
    // And a central difference on a few entries, in f32 (hence the loose tolerance).
    for k in [0usize, 17, 149, 150, 152] {
        let orig = esn.params()[k];
        let mut scratch = vec![0.0; grad.len()];
        let batch = Batch {
            x: &x,
            y: &y,
            weight: Some(&w),
        };
        esn.params_mut()[k] = orig + 1e-2;
        let up = esn.loss_grad(&batch, &mut scratch);
        esn.params_mut()[k] = orig - 1e-2;
        let down = esn.loss_grad(&batch, &mut scratch);
        esn.params_mut()[k] = orig;
        let fd = (up - down) / 2e-2;
        assert!(
            (fd - grad[k]).abs() < 2e-3,
            "param {k}: fd {fd} vs {}",
            grad[k]
        );
    }
}

#[test]
fn ridge_readout_separates_a_separable_problem_and_generalises() {
    let mut esn = Esn::new(&EsnConfig::default()).unwrap();
    let (x, y) = drifting_windows(600, 7);
    let lambda = esn.config().ridge_lambda;
    esn.fit_ridge(&x, &y, None, lambda).unwrap();
    let (xt, yt) = drifting_windows(300, 8);
    assert!(accuracy(&mut esn, &x, &y) > 0.97);
    assert!(
        accuracy(&mut esn, &xt, &yt) > 0.95,
        "test accuracy {}",
        accuracy(&mut esn, &xt, &yt)
    );
    let mut probs = vec![0.0; 9];
    esn.predict_proba(&xt[..180], &mut probs);
    for row in probs.chunks(3) {
        assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }
}

#[test]
fn ridge_weight_two_equals_a_duplicated_sample() {
    let cfg = EsnConfig {
        units: 30,
        ..EsnConfig::default()
    };
    let (x, y) = drifting_windows(40, 9);
    let mut weighted = Esn::new(&cfg).unwrap();
    let mut w = vec![1.0f32; 40];
    w[5] = 2.0;
    weighted.fit_ridge(&x, &y, Some(&w), 1e-2).unwrap();
    let mut duplicated = Esn::new(&cfg).unwrap();
    let mut x2 = x.clone();
    x2.extend_from_slice(&x[5 * PER_WINDOW..6 * PER_WINDOW]);
    let mut y2 = y.clone();
    y2.push(y[5]);
    duplicated.fit_ridge(&x2, &y2, None, 1e-2).unwrap();
    for (a, b) in weighted.params().iter().zip(duplicated.params()) {
        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
    }
}

#[test]
fn gradient_descent_on_the_readout_learns() {
    let cfg = EsnConfig {
        units: 100,
        ..EsnConfig::default()
    };
    let mut esn = Esn::new(&cfg).unwrap();
    let (x, y) = drifting_windows(150, 10);
    let mut grad = vec![0.0; esn.n_params()];
    let batch = Batch {
        x: &x,
        y: &y,
        weight: None,
    };
    let first = esn.loss_grad(&batch, &mut grad);
    let mut last = first;
    for _ in 0..300 {
        last = esn.loss_grad(&batch, &mut grad);
        for (p, g) in esn.params_mut().iter_mut().zip(&grad) {
            *p -= 2.0 * g;
        }
    }
    assert!(last < 0.5 * first, "loss {first} -> {last}");
    assert!(accuracy(&mut esn, &x, &y) > 0.95);
}

#[test]
fn bad_configs_parts_and_data_are_reported() {
    let bad = EsnConfig {
        leak_rate: 0.0,
        ..EsnConfig::default()
    };
    let err = Esn::new(&bad).unwrap_err();
    assert!(matches!(
        err,
        EsnError::BadConfig {
            field: "leak_rate",
            ..
        }
    ));
    assert!(err.to_string().contains("leak_rate"));
    assert!(matches!(
        Esn::new(&EsnConfig {
            units: 0,
            ..EsnConfig::default()
        }),
        Err(EsnError::BadConfig { field: "units", .. })
    ));
    assert!(matches!(
        Esn::new(&EsnConfig {
            connectivity: 1.5,
            ..EsnConfig::default()
        }),
        Err(EsnError::BadConfig {
            field: "connectivity",
            ..
        })
    ));

    let cfg = EsnConfig {
        units: 20,
        ..EsnConfig::default()
    };
    let esn = Esn::new(&cfg).unwrap();
    let ok = Esn::from_parts(cfg.clone(), esn.reservoir().clone(), esn.params().to_vec()).unwrap();
    assert_eq!(ok.params(), esn.params());
    assert_eq!(
        Esn::from_parts(cfg.clone(), esn.reservoir().clone(), vec![0.0; 62]).unwrap_err(),
        EsnError::ParamCount {
            units: 20,
            expected: 63,
            found: 62
        }
    );
    let mut broken = esn.reservoir().clone();
    broken.col[3] = 99;
    assert!(
        matches!(Esn::from_parts(cfg.clone(), broken, esn.params().to_vec()), Err(EsnError::BadReservoir(m)) if m.contains("99"))
    );
    let other = EsnConfig {
        units: 21,
        ..cfg.clone()
    };
    assert!(matches!(
        Esn::from_parts(other, esn.reservoir().clone(), vec![0.0; 66]),
        Err(EsnError::UnitsMismatch {
            expected: 21,
            found: 20
        })
    ));

    let mut esn = esn;
    let (x, y) = drifting_windows(10, 1);
    assert!(matches!(
        esn.fit_ridge(&x[..59], &y, None, 1e-3),
        Err(EsnError::BadData(_))
    ));
    assert!(matches!(
        esn.fit_ridge(&x, &y, Some(&[1.0; 9]), 1e-3),
        Err(EsnError::BadData(_))
    ));
    let mut y_bad = y.clone();
    y_bad[2] = 3;
    assert!(
        matches!(esn.fit_ridge(&x, &y_bad, None, 1e-3), Err(EsnError::BadData(m)) if m.contains("label 2"))
    );
    assert!(matches!(
        esn.fit_ridge(&x, &y, None, -1.0),
        Err(EsnError::Ridge(_))
    ));
    assert!(matches!(
        esn.fit_ridge(&[], &[], None, 1e-3),
        Err(EsnError::Ridge(_))
    ));
}

#[test]
fn memoised_states_give_bit_identical_results_and_misses_are_computed() {
    let cfg = EsnConfig {
        units: 64,
        ..EsnConfig::default()
    };
    let (x, y) = drifting_windows(400, 12);
    let mut plain = Esn::new(&cfg).unwrap();
    let mut cached = Esn::new(&cfg).unwrap();
    // Cache only the first 300 windows (and one twice): the rest must be computed on the fly.
    cached.cache_states(&x[..300 * PER_WINDOW]);
    cached.cache_states(&x[..PER_WINDOW]);
    assert_eq!(cached.cached_windows(), 300);
    let batch = Batch {
        x: &x,
        y: &y,
        weight: None,
    };
    let (mut g1, mut g2) = (vec![0.0; plain.n_params()], vec![0.0; plain.n_params()]);
    let l1 = plain.loss_grad(&batch, &mut g1);
    let l2 = cached.loss_grad(&batch, &mut g2);
    assert_eq!(l1.to_bits(), l2.to_bits());
    assert!(g1.iter().zip(&g2).all(|(a, b)| a.to_bits() == b.to_bits()));
    let (mut p1, mut p2) = (vec![0.0; 1200], vec![0.0; 1200]);
    plain.predict_proba(&x, &mut p1);
    cached.predict_proba(&x, &mut p2);
    assert_eq!(p1, p2);
    plain.fit_ridge(&x, &y, None, 1e-3).unwrap();
    cached.fit_ridge(&x, &y, None, 1e-3).unwrap();
    assert_eq!(plain.params(), cached.params());
}

#[test]
fn configs_and_reservoirs_round_trip_through_ron() {
    let cfg = EsnConfig {
        units: 25,
        leak_rate: 0.7,
        ..EsnConfig::default()
    };
    let text = ron::ser::to_string_pretty(&cfg, ron::ser::PrettyConfig::default()).unwrap();
    assert_eq!(ron::from_str::<EsnConfig>(&text).unwrap(), cfg);
    assert_eq!(
        ron::from_str::<EsnConfig>("(units: 7)").unwrap(),
        EsnConfig {
            units: 7,
            ..EsnConfig::default()
        }
    );
    assert!(
        ron::from_str::<EsnConfig>("(unit: 7)").is_err(),
        "unknown fields are rejected"
    );
    let esn = Esn::new(&cfg).unwrap();
    let saved = ron::to_string(esn.reservoir()).unwrap();
    let reservoir: Reservoir = ron::from_str(&saved).unwrap();
    let mut loaded = Esn::from_parts(cfg, reservoir, esn.params().to_vec()).unwrap();
    let (x, _) = drifting_windows(20, 2);
    let mut original = esn;
    let (mut a, mut b) = (vec![0.0; 60], vec![0.0; 60]);
    original.predict_proba(&x, &mut a);
    loaded.predict_proba(&x, &mut b);
    assert_eq!(a, b);
}

#[test]
fn named_arrays_round_trip_and_name_what_is_wrong() {
    let cfg = EsnConfig {
        units: 30,
        ..EsnConfig::default()
    };
    let mut esn = Esn::new(&cfg).unwrap();
    let arrays = esn.named_arrays();
    let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "w_in",
            "b_res",
            "w_row_ptr",
            "w_col",
            "w_val",
            "w_out",
            "b_out"
        ]
    );
    assert_eq!(arrays[4].shape, vec![30 * cfg.in_degree()]);
    let mut back = Esn::from_named_arrays(cfg.clone(), &arrays).unwrap();
    assert_eq!(back.reservoir(), esn.reservoir());
    assert_eq!(back.params(), esn.params());
    let (x, _) = drifting_windows(10, 4);
    let (mut a, mut b) = (vec![0.0; 30], vec![0.0; 30]);
    esn.predict_proba(&x, &mut a);
    back.predict_proba(&x, &mut b);
    assert_eq!(a, b);

    let mut bad_index = arrays.clone();
    bad_index[3].data[0] = 2.5;
    let msg = Esn::from_named_arrays(cfg.clone(), &bad_index)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("weights.w_col[0] is 2.5, not an index"),
        "{msg}"
    );
    let mut out_of_range = arrays.clone();
    out_of_range[3].data[0] = 30.0;
    assert!(matches!(
        Esn::from_named_arrays(cfg.clone(), &out_of_range),
        Err(EsnError::BadReservoir(_))
    ));
    let mut missing = arrays.clone();
    missing.retain(|a| a.name != "b_res");
    assert_eq!(
        Esn::from_named_arrays(cfg.clone(), &missing)
            .unwrap_err()
            .to_string(),
        "ESN weights.b_res is missing"
    );
    let other = EsnConfig { units: 31, ..cfg };
    assert!(
        Esn::from_named_arrays(other, &arrays)
            .unwrap_err()
            .to_string()
            .contains("weights.w_row_ptr has 31 entries, expected 32")
    );
}
