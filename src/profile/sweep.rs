//! The sparsity sweep: send-on-delta with a range of thresholds (the same `δ` for every
//! normalised feature), each run on both executors over the whole set, giving accuracy against
//! events and energy. A point is on the Pareto front when no other point has at most its events
//! and at least its balanced accuracy, one of them strictly (balanced, because a model that
//! stops seeing lane changes still scores the keep share on the natural distribution).

use super::run::{Arithmetic, RunFailure, WindowSet, run_encoder_in};
use crate::plot::{LineChart, Series, render_line_chart};
use serde::Serialize;
use spikelane_encoders::SendOnDelta;
use spikelane_engine::{EnergyPreset, EnergyReport, Network};

/// Default thresholds, normalised units.
pub const DEFAULT_THRESHOLDS: [f32; 10] = [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0];

/// One threshold's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct SweepPoint {
    pub threshold: f32,
    /// Event executor, against the labels (natural distribution).
    pub accuracy: f64,
    /// Event executor, mean recall over the classes present.
    pub balanced_accuracy: f64,
    pub input_events_per_window: f64,
    /// Input events, spikes and crossings per window.
    pub events_per_window: f64,
    /// Per preset (in the order given): event-driven energy per window, pJ.
    pub energy_pj: Vec<PresetValue>,
    /// Per preset: event-driven over dense energy.
    pub event_over_dense: Vec<PresetValue>,
    pub pareto: bool,
}

/// A value under one preset.
#[derive(Clone, Debug, Serialize)]
pub struct PresetValue {
    pub preset: String,
    pub value: f64,
}

/// Runs send-on-delta at every threshold, in `arithmetic`.
pub fn sweep(
    network: &Network,
    thresholds: &[f32],
    set: &WindowSet,
    presets: &[EnergyPreset],
    arithmetic: Arithmetic,
) -> Result<Vec<SweepPoint>, RunFailure> {
    let mut points = Vec::with_capacity(thresholds.len());
    for &threshold in thresholds {
        let encoder = SendOnDelta::uniform(threshold)?;
        let run = run_encoder_in(network, &encoder, set, arithmetic)?;
        let n = set.len() as f64;
        let mut energy_pj = Vec::new();
        let mut event_over_dense = Vec::new();
        for p in presets {
            let event = EnergyReport::new(&run.event, p).total_event_pj;
            let dense = EnergyReport::new(&run.dense, p).total_dense_pj;
            energy_pj.push(PresetValue {
                preset: p.name.clone(),
                value: event / n,
            });
            event_over_dense.push(PresetValue {
                preset: p.name.clone(),
                value: event / dense,
            });
        }
        points.push(SweepPoint {
            threshold,
            accuracy: run.accuracy_event(set.y),
            balanced_accuracy: run.balanced_accuracy_event(set.y),
            input_events_per_window: run.event.input_events as f64 / n,
            events_per_window: run.event.events() as f64 / n,
            energy_pj,
            event_over_dense,
            pareto: false,
        });
    }
    mark_pareto(&mut points);
    Ok(points)
}

/// The verdict of a sweep: the sparsest threshold whose balanced accuracy stays within
/// `tolerance` of the smallest threshold's, and what it saves (first preset).
pub fn verdict(points: &[SweepPoint], tolerance: f64) -> Option<String> {
    let base = points
        .iter()
        .min_by(|a, b| a.threshold.total_cmp(&b.threshold))?;
    let best = points
        .iter()
        .filter(|p| p.balanced_accuracy >= base.balanced_accuracy - tolerance)
        .min_by(|a, b| a.events_per_window.total_cmp(&b.events_per_window))?;
    let (e0, e1) = (base.energy_pj.first()?, best.energy_pj.first()?);
    Some(format!(
        "Sweep: send-on-delta at δ = {} keeps the balanced accuracy within {tolerance} of δ = {} ({:.4} against {:.4}) with {:.2} input events per window instead of {:.2} ({:.2} events in all instead of {:.2}); under {} its event-driven energy is {:.1} pJ per window instead of {:.1} ({:.3}× the dense run).",
        best.threshold,
        base.threshold,
        best.balanced_accuracy,
        base.balanced_accuracy,
        best.input_events_per_window,
        base.input_events_per_window,
        best.events_per_window,
        base.events_per_window,
        e1.preset,
        e1.value,
        e0.value,
        best.event_over_dense.first().map_or(f64::NAN, |v| v.value),
    ))
}

fn mark_pareto(points: &mut [SweepPoint]) {
    let snapshot: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.events_per_window, p.balanced_accuracy))
        .collect();
    for (i, p) in points.iter_mut().enumerate() {
        let (e, a) = snapshot[i];
        p.pareto = !snapshot
            .iter()
            .enumerate()
            .any(|(j, &(e2, a2))| j != i && e2 <= e && a2 >= a && (e2 < e || a2 > a));
    }
}

/// Accuracy against events per window, and against energy under the first preset; each point
/// of the balanced accuracy is labelled with its threshold δ.
pub fn figures(points: &[SweepPoint], title: &str) -> anyhow::Result<Vec<(String, String)>> {
    let curve = |x: &dyn Fn(&SweepPoint) -> f64, only_front: bool, natural: bool| {
        let mut pts: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| !only_front || p.pareto)
            .map(|p| {
                let y = if natural {
                    p.accuracy
                } else {
                    p.balanced_accuracy
                };
                (x(p), y)
            })
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts
    };
    let chart = |x_label: &str, x: &dyn Fn(&SweepPoint) -> f64| LineChart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: "accuracy (event executor)".into(),
        series: vec![
            Series {
                name: "balanced accuracy, all thresholds".into(),
                points: curve(x, false, false),
            },
            Series {
                name: "Pareto front (balanced accuracy)".into(),
                points: curve(x, true, false),
            },
            Series {
                name: "accuracy (natural distribution)".into(),
                points: curve(x, false, true),
            },
        ],
        labels: points
            .iter()
            .map(|p| (x(p), p.balanced_accuracy, format!("δ = {}", p.threshold)))
            .collect(),
        ..LineChart::default()
    };
    let mut out = vec![(
        "sweep-events".to_string(),
        render_line_chart(&chart("events per window", &|p| p.events_per_window))?,
    )];
    if let Some(first) = points.first().and_then(|p| p.energy_pj.first()) {
        let label = format!("event-driven energy per window, pJ ({})", first.preset);
        out.push((
            "sweep-energy".to_string(),
            render_line_chart(&chart(&label, &|p| p.energy_pj[0].value))?,
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(threshold: f32, events: f64, balanced: f64) -> SweepPoint {
        SweepPoint {
            threshold,
            accuracy: balanced,
            balanced_accuracy: balanced,
            input_events_per_window: events / 2.0,
            events_per_window: events,
            energy_pj: vec![PresetValue {
                preset: "p".into(),
                value: events * 10.0,
            }],
            event_over_dense: vec![PresetValue {
                preset: "p".into(),
                value: events / 100.0,
            }],
            pareto: false,
        }
    }

    #[test]
    fn pareto_front_keeps_the_non_dominated_points() {
        let mut points = vec![
            point(0.0, 100.0, 0.80),
            point(0.1, 80.0, 0.80), // dominates the first (fewer events, same accuracy)
            point(0.5, 60.0, 0.75),
            point(1.0, 70.0, 0.70), // dominated by the third
            point(2.0, 40.0, 0.60),
        ];
        mark_pareto(&mut points);
        let front: Vec<bool> = points.iter().map(|p| p.pareto).collect();
        assert_eq!(front, vec![false, true, true, false, true]);
        let v = verdict(&points, 0.05).unwrap();
        assert!(v.contains("δ = 0.5 keeps"), "{v}");
    }
}
