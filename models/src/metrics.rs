//! Classification metrics (DESIGN §3.3) of 3-class probabilities against true labels.
//!
//! Conventions (stable, documented JSON keys; `null` = undefined):
//! - `predicted class` = argmax of the probabilities, ties to the lowest class index.
//! - `confusion[true][predicted]`: counts, rows are the true class.
//! - `accuracy` = correct / n on the natural distribution.
//! - per class (`per_class[c]`): `support` (true windows), `predicted` (windows predicted as c),
//!   `precision` = tp / predicted (`null` when nothing was predicted as c),
//!   `recall` = tp / support (`null` when the class is absent), `f1` = 2 P R / (P + R) with an
//!   undefined P or R counted as 0 (0 when P + R = 0; `null` when the class is neither present nor
//!   predicted), `auc` = one-vs-rest ROC AUC (`null` when the class is absent or is the only one).
//! - `balanced_accuracy` = mean recall over the classes present (scikit-learn's definition).
//! - `macro_f1` = mean F1 over the classes present or predicted (scikit-learn's label set).
//! - `macro_auc` = mean of the defined per-class AUCs (`null` when none is): an absent class is
//!   excluded from the mean rather than counted as 0 or 0.5.
//!
//! ROC curves are tie-aware: windows with equal scores enter the curve together (one diagonal
//! segment), so the AUC equals the Mann–Whitney statistic with ties counted ½.

use serde::Serialize;
use spikelane_datasets::{Label, N_CLASSES};

/// The predicted class of one probability row (or logit vector): argmax, ties to the lowest
/// index. It is the engine's, so that metrics, the trainer and the engine check decide classes
/// exactly as `RunRecord::predicted_class` does (see [`crate::numeric`]).
pub use spikelane_engine::argmax;

/// Metrics of one class.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassMetrics {
    pub label: &'static str,
    pub support: usize,
    pub predicted: usize,
    pub precision: Option<f64>,
    pub recall: Option<f64>,
    pub f1: Option<f64>,
    pub auc: Option<f64>,
}

/// The metric set of DESIGN §3.3 over one set of windows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    pub n: usize,
    pub accuracy: f64,
    pub balanced_accuracy: f64,
    pub macro_f1: f64,
    pub macro_auc: Option<f64>,
    pub per_class: Vec<ClassMetrics>,
    pub confusion: [[usize; N_CLASSES]; N_CLASSES],
}

/// A one-vs-rest ROC curve: points `(fpr[k], tpr[k])` from (0, 0) to (1, 1); `thresholds[k]` is
/// the score at or above which windows count as positive to reach point k (+∞ for the first).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RocCurve {
    pub fpr: Vec<f64>,
    pub tpr: Vec<f64>,
    pub thresholds: Vec<f64>,
}

impl RocCurve {
    /// Area under the curve by the trapezoidal rule.
    pub fn auc(&self) -> f64 {
        self.fpr
            .windows(2)
            .zip(self.tpr.windows(2))
            .map(|(f, t)| (f[1] - f[0]) * (t[0] + t[1]) * 0.5)
            .sum()
    }
}

/// The ROC curve of `scores` for the positives marked in `positive`; `None` unless there is at
/// least one positive and one negative.
pub fn roc_curve(scores: &[f32], positive: &[bool]) -> Option<RocCurve> {
    let n_pos = positive.iter().filter(|&&p| p).count();
    let n_neg = positive.len() - n_pos;
    if n_pos == 0 || n_neg == 0 {
        return None;
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    let mut curve = RocCurve {
        fpr: vec![0.0],
        tpr: vec![0.0],
        thresholds: vec![f64::INFINITY],
    };
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut k = 0;
    while k < order.len() {
        let score = scores[order[k]];
        while k < order.len() && scores[order[k]] == score {
            if positive[order[k]] {
                tp += 1;
            } else {
                fp += 1;
            }
            k += 1;
        }
        curve.fpr.push(fp as f64 / n_neg as f64);
        curve.tpr.push(tp as f64 / n_pos as f64);
        curve.thresholds.push(f64::from(score));
    }
    Some(curve)
}

/// The one-vs-rest ROC curve of class `c` from probabilities `probs[i * 3 + c]`.
pub fn class_roc(y: &[u8], probs: &[f32], c: usize) -> Option<RocCurve> {
    let scores: Vec<f32> = probs.chunks_exact(N_CLASSES).map(|r| r[c]).collect();
    let positive: Vec<bool> = y.iter().map(|&l| usize::from(l) == c).collect();
    roc_curve(&scores, &positive)
}

impl Metrics {
    /// Metrics of probabilities `probs[i * 3 + c]` against labels `y`; `None` when `y` is empty.
    pub fn compute(y: &[u8], probs: &[f32]) -> Option<Metrics> {
        if y.is_empty() {
            return None;
        }
        let mut confusion = [[0usize; N_CLASSES]; N_CLASSES];
        for (&label, row) in y.iter().zip(probs.chunks_exact(N_CLASSES)) {
            confusion[usize::from(label)][argmax(row)] += 1;
        }
        let n = y.len();
        let correct: usize = (0..N_CLASSES).map(|c| confusion[c][c]).sum();
        let per_class: Vec<ClassMetrics> = (0..N_CLASSES)
            .map(|c| {
                let tp = confusion[c][c];
                let support: usize = confusion[c].iter().sum();
                let predicted: usize = (0..N_CLASSES).map(|r| confusion[r][c]).sum();
                let ratio = |num: usize, den: usize| (den > 0).then(|| num as f64 / den as f64);
                let precision = ratio(tp, predicted);
                let recall = ratio(tp, support);
                let f1 = (support + predicted > 0).then(|| {
                    let (p, r) = (precision.unwrap_or(0.0), recall.unwrap_or(0.0));
                    if p + r > 0.0 {
                        2.0 * p * r / (p + r)
                    } else {
                        0.0
                    }
                });
                ClassMetrics {
                    label: Label::NAMES[c],
                    support,
                    predicted,
                    precision,
                    recall,
                    f1,
                    auc: class_roc(y, probs, c).map(|r| r.auc()),
                }
            })
            .collect();
        let recalls: Vec<f64> = per_class.iter().filter_map(|m| m.recall).collect();
        let f1s: Vec<f64> = per_class.iter().filter_map(|m| m.f1).collect();
        let aucs: Vec<f64> = per_class.iter().filter_map(|m| m.auc).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        Some(Metrics {
            n,
            accuracy: correct as f64 / n as f64,
            balanced_accuracy: mean(&recalls),
            macro_f1: mean(&f1s),
            macro_auc: (!aucs.is_empty()).then(|| mean(&aucs)),
            per_class,
            confusion,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn hand_worked_confusion_and_scores() {
        // true:      0 0 0 0 1 1 2 2
        // predicted: 0 0 0 1 1 2 2 0
        let y = [0u8, 0, 0, 0, 1, 1, 2, 2];
        let pred = [0usize, 0, 0, 1, 1, 2, 2, 0];
        let probs: Vec<f32> = pred
            .iter()
            .flat_map(|&p| {
                let mut r = [0.2f32, 0.2, 0.2];
                r[p] = 0.6;
                r
            })
            .collect();
        let m = Metrics::compute(&y, &probs).unwrap();
        assert_eq!(m.confusion, [[3, 1, 0], [0, 1, 1], [1, 0, 1]]);
        assert!(close(m.accuracy, 5.0 / 8.0));
        // Recalls 3/4, 1/2, 1/2; precisions 3/4, 1/2, 1/2; F1s equal the recalls here.
        assert!(close(m.balanced_accuracy, (0.75 + 0.5 + 0.5) / 3.0));
        assert!(close(m.per_class[0].precision.unwrap(), 0.75));
        assert!(close(m.per_class[1].f1.unwrap(), 0.5));
        assert!(close(m.macro_f1, (0.75 + 0.5 + 0.5) / 3.0));
        assert_eq!(m.per_class[2].support, 2);
        assert_eq!(m.per_class[2].predicted, 2);
    }

    #[test]
    fn auc_with_tied_scores_counts_half() {
        // Positives score 0.9, 0.5; negatives 0.5, 0.1. Pairs: (0.9>0.5) 1, (0.9>0.1) 1,
        // (0.5=0.5) ½, (0.5>0.1) 1 → AUC = 3.5 / 4.
        let scores = [0.9f32, 0.5, 0.5, 0.1];
        let positive = [true, true, false, false];
        let roc = roc_curve(&scores, &positive).unwrap();
        assert_eq!(roc.fpr, [0.0, 0.0, 0.5, 1.0]);
        assert_eq!(roc.tpr, [0.0, 0.5, 1.0, 1.0]);
        assert!(close(roc.auc(), 0.875));
        // All scores equal: one diagonal segment, AUC ½.
        let roc = roc_curve(&[0.3; 4], &positive).unwrap();
        assert_eq!(roc.fpr, [0.0, 1.0]);
        assert!(close(roc.auc(), 0.5));
        // Perfect and reversed rankings.
        assert!(close(
            roc_curve(&[0.9, 0.8, 0.2, 0.1], &positive).unwrap().auc(),
            1.0
        ));
        assert!(close(
            roc_curve(&[0.1, 0.2, 0.8, 0.9], &positive).unwrap().auc(),
            0.0
        ));
        assert!(roc_curve(&[0.1, 0.2], &[true, true]).is_none());
    }

    #[test]
    fn absent_class_is_null_and_excluded() {
        // No "right" window; one window wrongly predicted right.
        let y = [0u8, 0, 1, 1];
        let probs = [
            0.7f32, 0.2, 0.1, //
            0.3, 0.2, 0.5, //
            0.2, 0.7, 0.1, //
            0.4, 0.5, 0.1,
        ];
        let m = Metrics::compute(&y, &probs).unwrap();
        let right = &m.per_class[2];
        assert_eq!(right.support, 0);
        assert_eq!(right.predicted, 1);
        assert_eq!(right.recall, None);
        assert_eq!(right.auc, None);
        assert_eq!(right.precision, Some(0.0));
        assert_eq!(right.f1, Some(0.0));
        // Balanced accuracy over keep and left only: (1/2 + 1) / 2.
        assert!(close(m.balanced_accuracy, 0.75));
        // Macro F1 over all three (right was predicted): keep P=1 R=½ → ⅔; left P=1 R=1 → 1.
        assert!(close(m.macro_f1, (2.0 / 3.0 + 1.0 + 0.0) / 3.0));
        // keep AUC: positives 0.7, 0.3 vs negatives 0.2, 0.4 → (1 + 1 + 1 + 0) / 4 = ¾.
        // left AUC: positives 0.7, 0.5 vs negatives 0.2, 0.2 → 1.
        assert!(close(m.per_class[0].auc.unwrap(), 0.75));
        assert!(close(m.per_class[1].auc.unwrap(), 1.0));
        assert!(close(m.macro_auc.unwrap(), 0.875));
        let json = serde_json::to_string(&m).unwrap();
        assert!(json.contains("\"auc\":null"), "{json}");
    }

    #[test]
    fn argmax_ties_go_low_and_empty_is_none() {
        assert_eq!(argmax(&[0.4, 0.4, 0.2]), 0);
        assert_eq!(argmax(&[0.2, 0.4, 0.4]), 1);
        assert!(Metrics::compute(&[], &[]).is_none());
    }
}
