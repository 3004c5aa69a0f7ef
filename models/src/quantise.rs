//! Post-training quantisation of the SNN for the engine's exact integer mode (issue 17).
//!
//! A quantised model is an ordinary SNN whose numbers all lie on integer grids, plus a
//! [`Quantisation`] record in its model file holding the integers:
//!
//! - weights `w1`, `w2`: `bits`-bit signed integers `q ∈ [−(2^(bits−1) − 1), 2^(bits−1) − 1]`
//!   with one power-of-two scale per layer, `w = q · 2^−shift`; `shift` is the largest with
//!   `max |w| · 2^shift ≤ 2^(bits−1) − 1` (at most `frac_bits`), so the largest weight uses the
//!   whole range; `q = round(w · 2^shift)`, ties away from zero;
//! - inputs (the normalised features): `bits`-bit integers with one scale `2^−input_shift`,
//!   chosen so that `±input_range` standard deviations fit (default 8); values beyond saturate;
//! - biases `b1`, `b2`, β and θ: 32-bit integers on the membrane grid `2^−frac_bits`;
//! - membrane and currents: the engine's [`Fixed`] with `frac_bits` fractional bits (default
//!   16, i.e. Q15.16 in an `i32`, saturating at `±2^15`), products accumulated exactly in `i64`
//!   and rounded once per current (exact while `shift + input_shift ≤ frac_bits`, which
//!   [`quantise`] checks), `β u` rounded to nearest.
//!
//! Run on [`Fixed`] (`QuantisedSnn`), every step is integer arithmetic, so the dense and event
//! executors agree bit for bit. The readout `fc2` is applied by the engine in f32 to the spike
//! rates `count / T` (its weights and bias on their grids): an integer chip would compute
//! `Σ q_w2 · count` and get the same class.

use crate::classifier::Classifier;
use crate::snn::{N_PARAMS, Snn};
use serde::{Deserialize, Serialize};
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_engine::{BuildError, DenseExecutor, Fixed, softmax};

/// Default fractional bits of the membrane fixed point.
pub const DEFAULT_FRAC_BITS: u32 = 16;
/// Default input range, in standard deviations of the normalised features.
pub const DEFAULT_INPUT_RANGE: f32 = 8.0;

/// One integer array: `value = data[i] · 2^−shift`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntArray {
    pub name: String,
    pub shift: i32,
    pub data: Vec<i64>,
}

/// The integers of a quantised SNN (module docs for the grids).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quantisation {
    /// Bits of the weights and inputs.
    pub bits: u32,
    /// Fractional bits of the membrane, currents, biases, β and θ.
    pub frac_bits: u32,
    /// Inputs are `bits`-bit integers times `2^−input_shift`.
    pub input_shift: i32,
    /// `w1`, `b1`, `w2`, `b2` (and `beta` with a learnable β) as integers.
    pub arrays: Vec<IntArray>,
    /// β and θ on the membrane grid (`· 2^−frac_bits`).
    pub beta: i64,
    pub threshold: i64,
    /// The float model it was made from (file name and FNV-1a-64 of its bytes).
    pub from: String,
}

/// What the engine needs to run a quantised model: its arithmetic and its input grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegerMode {
    pub bits: u32,
    pub frac_bits: u32,
    pub input_shift: i32,
}

/// Why a model cannot be quantised or a quantisation record is inconsistent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuantError {
    #[error("--bits {0}: weights and inputs take 2 to 16 bits")]
    Bits(u32),
    #[error("frac_bits {0}: the membrane takes 1 to 24 fractional bits")]
    FracBits(u32),
    #[error("input range {0}: expected a finite number of standard deviations > 0")]
    InputRange(f32),
    #[error(
        "{layer}: shift {shift} + input shift {input} exceeds {frac} fractional bits, so currents would be rounded"
    )]
    Inexact {
        layer: String,
        shift: i32,
        input: i32,
        frac: u32,
    },
    #[error("quantisation.{0}")]
    Record(String),
}

/// Largest integer magnitude of `bits` signed bits (symmetric range).
fn q_max(bits: u32) -> i64 {
    (1i64 << (bits - 1)) - 1
}

/// `round(x · 2^shift)`, ties away from zero.
fn to_int(x: f32, shift: i32) -> i64 {
    (f64::from(x) * 2f64.powi(shift)).round() as i64
}

fn from_int(q: i64, shift: i32) -> f32 {
    (q as f64 * 2f64.powi(-shift)) as f32
}

/// The largest shift `≤ limit` with `max |w| · 2^shift ≤ q_max`.
fn layer_shift(w: &[f32], q_max: i64, limit: i32) -> i32 {
    let m = w.iter().fold(0f64, |m, &x| m.max(f64::from(x).abs()));
    if m == 0.0 {
        return limit;
    }
    ((q_max as f64 / m).log2().floor() as i32).min(limit)
}

impl IntegerMode {
    /// The engine arithmetic of this mode.
    pub fn fixed(&self) -> Fixed {
        Fixed::new(self.frac_bits).expect("frac_bits checked at quantisation and load")
    }

    /// A normalised input on the input grid: `clamp(round(x · 2^s), ±q_max) · 2^−s`.
    pub fn input(&self, x: f32) -> f32 {
        let q = q_max(self.bits);
        from_int(to_int(x, self.input_shift).clamp(-q, q), self.input_shift)
    }
}

impl Quantisation {
    /// The engine mode of this record.
    pub fn mode(&self) -> IntegerMode {
        IntegerMode {
            bits: self.bits,
            frac_bits: self.frac_bits,
            input_shift: self.input_shift,
        }
    }

    /// Checks the record against the model's numbers: every array present once, integers in
    /// range, and every float value of `snn` exactly its integer times its scale.
    pub fn check(&self, snn: &Snn) -> Result<(), QuantError> {
        let bad = |m: String| Err(QuantError::Record(m));
        if !(2..=16).contains(&self.bits) {
            return bad(format!("bits is {}, expected 2 to 16", self.bits));
        }
        if !(1..=24).contains(&self.frac_bits) {
            return bad(format!("frac_bits is {}, expected 1 to 24", self.frac_bits));
        }
        let frac = self.frac_bits as i32;
        let mut want: Vec<(&str, &[f32], bool)> = vec![
            ("w1", snn.w1(), true),
            ("b1", snn.b1(), false),
            ("w2", snn.w2(), true),
            ("b2", snn.b2(), false),
        ];
        let beta = &snn.params()[N_PARAMS..];
        if snn.config().learn_beta {
            want.push(("beta", beta, false));
        }
        if self.arrays.len() != want.len() {
            return bad(format!(
                "arrays holds {} arrays, expected {}",
                self.arrays.len(),
                want.len()
            ));
        }
        for ((name, values, weight), a) in want.into_iter().zip(&self.arrays) {
            if a.name != name {
                return bad(format!("arrays: found {:?} where {name:?} belongs", a.name));
            }
            if a.shift > frac || (!weight && a.shift != frac) {
                return bad(format!(
                    "arrays.{name}.shift is {}, expected {}",
                    a.shift,
                    if weight {
                        "at most frac_bits"
                    } else {
                        "frac_bits"
                    }
                ));
            }
            if weight && a.shift + self.input_shift > frac {
                return bad(format!(
                    "arrays.{name}.shift {} + input_shift {} exceeds frac_bits {frac}",
                    a.shift, self.input_shift
                ));
            }
            let range = if weight {
                q_max(self.bits)
            } else {
                i64::from(i32::MAX)
            };
            if a.data.len() != values.len() {
                return bad(format!(
                    "arrays.{name} holds {} values, the model {}",
                    a.data.len(),
                    values.len()
                ));
            }
            for (i, (&q, &v)) in a.data.iter().zip(values).enumerate() {
                if q.abs() > range {
                    return bad(format!("arrays.{name}[{i}] = {q} is outside ±{range}"));
                }
                if from_int(q, a.shift) != v {
                    return bad(format!(
                        "arrays.{name}[{i}] = {q}·2^-{} is not the model's {v}",
                        a.shift
                    ));
                }
            }
        }
        let grid = |q: i64| from_int(q, frac);
        if !snn.config().learn_beta && grid(self.beta) != snn.config().beta {
            return bad(format!("beta {} is not the model's β", self.beta));
        }
        if grid(self.threshold) != snn.config().threshold {
            return bad(format!("threshold {} is not the model's θ", self.threshold));
        }
        Ok(())
    }
}

/// Quantises `snn` post-training (module docs): `bits` for weights and inputs, `frac_bits`
/// for the membrane, inputs saturating beyond `input_range` standard deviations. Returns the
/// model on the grids and its record (`from` names the source model).
pub fn quantise(
    snn: &Snn,
    bits: u32,
    frac_bits: u32,
    input_range: f32,
    from: String,
) -> Result<(Snn, Quantisation), QuantError> {
    if !(2..=16).contains(&bits) {
        return Err(QuantError::Bits(bits));
    }
    if !(1..=24).contains(&frac_bits) {
        return Err(QuantError::FracBits(frac_bits));
    }
    if !(input_range.is_finite() && input_range > 0.0) {
        return Err(QuantError::InputRange(input_range));
    }
    let (qm, frac) = (q_max(bits), frac_bits as i32);
    let input_shift = layer_shift(&[input_range], qm, frac);
    let mut arrays = Vec::new();
    let mut params = Vec::with_capacity(snn.params().len());
    let layers: [(&str, &[f32], bool); 4] = [
        ("w1", snn.w1(), true),
        ("b1", snn.b1(), false),
        ("w2", snn.w2(), true),
        ("b2", snn.b2(), false),
    ];
    for (name, values, weight) in layers {
        let shift = if weight {
            layer_shift(values, qm, frac - input_shift)
        } else {
            frac
        };
        if weight && name == "w1" && shift + input_shift > frac {
            return Err(QuantError::Inexact {
                layer: name.into(),
                shift,
                input: input_shift,
                frac: frac_bits,
            });
        }
        let range = if weight { qm } else { i64::from(i32::MAX) };
        let data: Vec<i64> = values
            .iter()
            .map(|&v| to_int(v, shift).clamp(-range, range))
            .collect();
        params.extend(data.iter().map(|&q| from_int(q, shift)));
        arrays.push(IntArray {
            name: name.into(),
            shift,
            data,
        });
    }
    let mut config = *snn.config();
    if config.learn_beta {
        let q = to_int(snn.beta(), frac);
        params.push(from_int(q, frac));
        arrays.push(IntArray {
            name: "beta".into(),
            shift: frac,
            data: vec![q],
        });
    }
    let beta = to_int(config.beta, frac);
    let threshold = to_int(config.threshold, frac).max(1);
    config.beta = from_int(beta, frac);
    config.threshold = from_int(threshold, frac);
    let q = Snn::from_params(config, params).expect("the same parameter layout");
    let record = Quantisation {
        bits,
        frac_bits,
        input_shift,
        arrays,
        beta,
        threshold,
        from,
    };
    record.check(&q)?;
    Ok((q, record))
}

/// A quantised SNN on the engine's dense executor in its integer mode.
pub struct QuantisedSnn {
    mode: IntegerMode,
    dense: DenseExecutor<Fixed>,
    frame: Vec<f32>,
}

impl QuantisedSnn {
    /// `snn` (on its grids) run in `mode`.
    pub fn new(snn: &Snn, mode: IntegerMode) -> Result<Self, BuildError> {
        let network = snn
            .to_network()
            .map_err(|e| BuildError::FixedPoint(e.to_string()))?;
        Ok(Self {
            mode,
            dense: DenseExecutor::new(&network, mode.fixed())?,
            frame: vec![0.0; WINDOW_STEPS * N_FEATURES],
        })
    }

    /// Class probabilities of the normalised windows in `x` (layout of
    /// [`crate::Batch::x`]): inputs put on the input grid, run in fixed point, softmax of
    /// the logits.
    pub fn predict_proba(&mut self, x: &[f32], probs: &mut [f32]) {
        let n = WINDOW_STEPS * N_FEATURES;
        for (window, p) in x.chunks_exact(n).zip(probs.chunks_exact_mut(N_CLASSES)) {
            for (f, &v) in self.frame.iter_mut().zip(window) {
                *f = self.mode.input(v);
            }
            let rec = self
                .dense
                .run_frames(WINDOW_STEPS as u32, &self.frame)
                .expect("a window of the network's width");
            p.copy_from_slice(&softmax(&rec.logits));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::snn::SnnConfig;

    #[test]
    fn grids_by_hand() {
        // 127 / 1.3 = 97.7, log2 = 6.61: shift 6, and 1.3 · 64 = 83.2 → 83.
        assert_eq!(layer_shift(&[0.5, -1.3], 127, 16), 6);
        assert_eq!(to_int(-1.3, 6), -83);
        // Capped by the limit; an all-zero layer takes the limit.
        assert_eq!(layer_shift(&[0.001], 127, 10), 10);
        assert_eq!(layer_shift(&[0.0], 127, 9), 9);
        // Inputs, 8 bits, 8 σ: 127 / 8 = 15.9 → shift 3 (steps of 0.125, ±15.875).
        let mode = IntegerMode {
            bits: 8,
            frac_bits: 16,
            input_shift: layer_shift(&[8.0], 127, 16),
        };
        assert_eq!(mode.input_shift, 3);
        assert_eq!(mode.input(0.30), 0.25);
        assert_eq!(mode.input(-0.0625), -0.125); // tie, away from zero
        assert_eq!(mode.input(20.0), 15.875);
        assert_eq!(mode.input(-99.0), -15.875);
    }

    #[test]
    fn quantise_puts_every_number_on_its_grid() {
        let snn = Snn::new(SnnConfig::default(), 4);
        let (q, r) = quantise(&snn, 8, 16, 8.0, "m".into()).unwrap();
        // β = 0.9 → round(0.9 · 65536) = 58982; θ = 1 → 65536.
        assert_eq!((r.beta, r.threshold), (58982, 65536));
        assert_eq!(q.config().beta, 58982.0 / 65536.0);
        let w1 = &r.arrays[0];
        assert!(w1.data.iter().any(|v| v.abs() > 63) && w1.data.iter().all(|v| v.abs() <= 127));
        for (i, (&w, &qw)) in snn.w1().iter().zip(q.w1()).enumerate() {
            assert_eq!(qw, w1.data[i] as f32 / 2f32.powi(w1.shift), "w1[{i}]");
            assert!((w - qw).abs() <= 0.5 / 2f32.powi(w1.shift), "w1[{i}]");
        }
        assert_eq!(r.arrays[1].shift, 16);
        r.check(&q).unwrap();
        // The record does not fit the float model it came from (off-grid weights).
        assert!(r.check(&snn).is_err());
    }

    #[test]
    fn inconsistent_records_are_named() {
        let snn = Snn::new(SnnConfig::default(), 4);
        let (q, r) = quantise(&snn, 8, 16, 8.0, "m".into()).unwrap();
        let mut bad = r.clone();
        bad.arrays[2].data[5] += 1;
        let e = bad.check(&q).unwrap_err().to_string();
        assert!(e.contains("arrays.w2[5]"), "{e}");
        let mut bad = r.clone();
        bad.arrays[0].data[0] = 300;
        assert!(
            bad.check(&q)
                .unwrap_err()
                .to_string()
                .contains("outside ±127")
        );
        let mut bad = r.clone();
        bad.arrays[1].shift = 15;
        assert!(
            bad.check(&q)
                .unwrap_err()
                .to_string()
                .contains("arrays.b1.shift")
        );
        let mut bad = r.clone();
        bad.threshold += 1;
        assert!(bad.check(&q).unwrap_err().to_string().contains("threshold"));
        let mut bad = r;
        bad.arrays.swap(0, 1);
        assert!(
            bad.check(&q)
                .unwrap_err()
                .to_string()
                .contains("where \"w1\"")
        );
        for bits in [1, 17] {
            assert_eq!(
                quantise(&snn, bits, 16, 8.0, String::new()).unwrap_err(),
                QuantError::Bits(bits)
            );
        }
        assert!(quantise(&snn, 8, 0, 8.0, String::new()).is_err());
        assert!(quantise(&snn, 8, 16, f32::NAN, String::new()).is_err());
    }
}
