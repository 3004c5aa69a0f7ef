//! Macro AUC per time-to-crossing bin (`eval --json` key `auc_by_ttc`).
//!
//! A left/right window's time to crossing is `(t_c − end_frame) / rate` of the lane change it
//! is labelled with. Bin `[a, b)` scores the intention windows whose time to crossing lies in it
//! together with every keep window (the negatives a deployed predictor meets), by the macro AUC
//! of [`crate::metrics`] (one-vs-rest, mean over the classes present). Row `keep` is the
//! one-vs-rest AUC of class keep over all windows, row `all` the macro AUC of all windows.

use crate::metrics::{Metrics, class_roc};
use serde::Serialize;
use spikelane_datasets::N_CLASSES;

/// The bins (s before `t_c`): name, lower bound (inclusive), upper bound (exclusive).
pub const TTC_BINS: [(&str, f64, f64); 5] = [
    ("0-1", 0.0, 1.0),
    ("1-2", 1.0, 2.0),
    ("2-3", 2.0, 3.0),
    ("3-5", 3.0, 5.0),
    ("5+", 5.0, f64::INFINITY),
];

/// One row of `auc_by_ttc`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TtcAuc {
    pub bin: String,
    /// Windows of the row: intention windows of the bin (`keep`, `all`: their windows).
    pub n: usize,
    /// Keep windows scored with them.
    pub n_keep: usize,
    pub macro_auc: Option<f64>,
}

/// The rows for labels `y`, probabilities `probs[i * 3 + c]` and each window's time to
/// crossing (`None` for keep windows).
pub fn auc_by_ttc(y: &[u8], probs: &[f32], ttc_s: &[Option<f64>]) -> Vec<TtcAuc> {
    let n_keep = y.iter().filter(|&&l| l == 0).count();
    let mut rows: Vec<TtcAuc> = TTC_BINS
        .iter()
        .map(|&(name, lo, hi)| {
            let pick: Vec<usize> = (0..y.len())
                .filter(|&i| y[i] == 0 || ttc_s[i].is_some_and(|t| t >= lo && t < hi))
                .collect();
            let sy: Vec<u8> = pick.iter().map(|&i| y[i]).collect();
            let sp: Vec<f32> = pick
                .iter()
                .flat_map(|&i| probs[i * N_CLASSES..(i + 1) * N_CLASSES].iter().copied())
                .collect();
            TtcAuc {
                bin: name.into(),
                n: pick.len() - n_keep,
                n_keep,
                macro_auc: Metrics::compute(&sy, &sp).and_then(|m| m.macro_auc),
            }
        })
        .collect();
    rows.push(TtcAuc {
        bin: "keep".into(),
        n: n_keep,
        n_keep,
        macro_auc: class_roc(y, probs, 0).map(|r| r.auc()),
    });
    rows.push(TtcAuc {
        bin: "all".into(),
        n: y.len(),
        n_keep,
        macro_auc: Metrics::compute(y, probs).and_then(|m| m.macro_auc),
    });
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_score_their_windows_against_every_keep_window() {
        // Keep windows with p_left 0.1 and 0.3; left windows 0.5 s (p_left 0.2) and 2.5 s
        // (p_left 0.9) before t_c. Bin 0-1: left AUC = P(0.2 > keep) = ½ (beats 0.1, not 0.3);
        // keep's AUC there: p_keep 0.9, 0.7 vs 0.8 → ½ too; macro ½ (right is absent).
        // Bin 2-3: both AUCs 1. Bin 1-2: only keep windows, no AUC.
        let y = [0u8, 0, 1, 1];
        let probs = [
            0.9, 0.1, 0.0, //
            0.7, 0.3, 0.0, //
            0.8, 0.2, 0.0, //
            0.1, 0.9, 0.0,
        ];
        let ttc = [None, None, Some(0.5), Some(2.5)];
        let rows = auc_by_ttc(&y, &probs, &ttc);
        let get = |b: &str| rows.iter().find(|r| r.bin == b).unwrap();
        assert_eq!(get("0-1").macro_auc, Some(0.5));
        assert_eq!((get("0-1").n, get("0-1").n_keep), (1, 2));
        assert_eq!(get("2-3").macro_auc, Some(1.0));
        assert_eq!(get("1-2").macro_auc, None);
        assert_eq!(get("1-2").n, 0);
        // keep vs rest over all: p_keep 0.9, 0.7 vs 0.8, 0.1 → 3 of 4 pairs.
        assert_eq!(get("keep").macro_auc, Some(0.75));
        assert_eq!(get("all").n, 4);
    }
}
