//! The accuracy–energy front of `spikelane run` (issue 17): per energy preset, every compared
//! model's balanced accuracy and macro AUC against its pJ per window (compute + data movement),
//! the Pareto front (no other measured model is at most as costly and at least as accurate, one
//! of them strictly) and the cheapest model within [`WITHIN`] of the best balanced accuracy.
//! A model whose accuracy is not measured (the ANN-equivalents: no ANN is trained) is listed
//! with its energy and takes no part in the front.

use crate::plot::{LineChart, Series, render_line_chart};
use serde::Serialize;

/// Balanced-accuracy distance from the best within which the cheapest model is named (1 point).
pub const WITHIN: f64 = 0.01;

/// One model under one preset.
#[derive(Clone, Debug, Serialize)]
pub struct FrontPoint {
    pub model: String,
    /// `None`: not measured.
    pub balanced_accuracy: Option<f64>,
    pub macro_auc: Option<f64>,
    /// Compute + data movement per window.
    pub pj_per_window: f64,
    pub pareto: bool,
}

/// The front under one preset.
#[derive(Clone, Debug, Serialize)]
pub struct PresetFront {
    pub preset: String,
    pub points: Vec<FrontPoint>,
    /// The cheapest measured model within [`WITHIN`] of the best balanced accuracy.
    pub cheapest_within_one_point: Option<String>,
}

impl PresetFront {
    /// Marks the front of `points` and names the cheapest model near the best.
    pub fn new(preset: &str, mut points: Vec<FrontPoint>) -> Self {
        let measured: Vec<(f64, f64)> = points
            .iter()
            .filter_map(|p| p.balanced_accuracy.map(|a| (p.pj_per_window, a)))
            .collect();
        for p in &mut points {
            p.pareto = p.balanced_accuracy.is_some_and(|a| {
                !measured
                    .iter()
                    .any(|&(e, b)| e <= p.pj_per_window && b >= a && (e < p.pj_per_window || b > a))
            });
        }
        let best = measured
            .iter()
            .map(|m| m.1)
            .fold(f64::NEG_INFINITY, f64::max);
        let cheapest = points
            .iter()
            .filter(|p| p.balanced_accuracy.is_some_and(|a| a >= best - WITHIN))
            .min_by(|a, b| a.pj_per_window.total_cmp(&b.pj_per_window))
            .map(|p| p.model.clone());
        Self {
            preset: preset.into(),
            points,
            cheapest_within_one_point: cheapest,
        }
    }

    /// The figure: balanced accuracy against pJ per window (log scale), the front as a line,
    /// every measured model a labelled point.
    pub fn figure(&self) -> anyhow::Result<String> {
        let mut front: Vec<(f64, f64)> = self
            .points
            .iter()
            .filter(|p| p.pareto)
            .filter_map(|p| p.balanced_accuracy.map(|a| (p.pj_per_window, a)))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        let measured = self.points.iter().filter_map(|p| {
            p.balanced_accuracy
                .map(|a| (p.pj_per_window, a, p.model.clone()))
        });
        let chart = LineChart {
            title: format!("Accuracy against energy ({})", self.preset),
            x_label: "pJ per window, compute + data movement (log)".into(),
            y_label: "balanced accuracy (test)".into(),
            series: vec![Series {
                name: "Pareto front".into(),
                points: front,
            }],
            labels: measured.map(|(e, a, m)| (e, a, format!("• {m}"))).collect(),
            log_x: true,
            ..LineChart::default()
        };
        render_line_chart(&chart)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(model: &str, acc: Option<f64>, pj: f64) -> FrontPoint {
        FrontPoint {
            model: model.into(),
            balanced_accuracy: acc,
            macro_auc: None,
            pj_per_window: pj,
            pareto: false,
        }
    }

    #[test]
    fn front_and_cheapest_by_hand() {
        let f = PresetFront::new(
            "x",
            vec![
                p("a", Some(0.80), 1000.0), // best, on the front
                p("b", Some(0.795), 300.0), // within 1 point, cheaper: on the front, named
                p("c", Some(0.70), 100.0),  // cheapest, too far from the best: on the front
                p("d", Some(0.79), 400.0),  // dominated by b
                p("e", None, 10.0),         // not measured: neither
                p("f", Some(0.80), 2000.0), // ties a's accuracy at a higher cost: dominated
            ],
        );
        let front: Vec<bool> = f.points.iter().map(|p| p.pareto).collect();
        assert_eq!(front, vec![true, true, true, false, false, false]);
        assert_eq!(f.cheapest_within_one_point.as_deref(), Some("b"));
        assert!(f.figure().unwrap().contains("• b"));
    }
}
