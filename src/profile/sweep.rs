//! The sparsity sweep: send-on-delta with a range of thresholds (the same `δ` for every
//! normalised feature), each run on both executors over the whole set, giving accuracy against
//! events and energy. A point is on the Pareto front when no other point has at most its events
//! and at least its accuracy, one of them strictly.

use super::run::{RunFailure, WindowSet, run_encoder};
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
    /// Event executor, against the labels.
    pub accuracy: f64,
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

/// Runs send-on-delta at every threshold.
pub fn sweep(
    network: &Network,
    thresholds: &[f32],
    set: &WindowSet,
    presets: &[EnergyPreset],
) -> Result<Vec<SweepPoint>, RunFailure> {
    let mut points = Vec::with_capacity(thresholds.len());
    for &threshold in thresholds {
        let encoder = SendOnDelta::uniform(threshold)?;
        let run = run_encoder(network, &encoder, set)?;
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

fn mark_pareto(points: &mut [SweepPoint]) {
    let snapshot: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.events_per_window, p.accuracy))
        .collect();
    for (i, p) in points.iter_mut().enumerate() {
        let (e, a) = snapshot[i];
        p.pareto = !snapshot
            .iter()
            .enumerate()
            .any(|(j, &(e2, a2))| j != i && e2 <= e && a2 >= a && (e2 < e || a2 > a));
    }
}

/// Accuracy against events per window, and against energy under the first preset.
pub fn figures(points: &[SweepPoint], title: &str) -> anyhow::Result<Vec<(String, String)>> {
    let curve = |x: &dyn Fn(&SweepPoint) -> f64, only_front: bool| {
        let mut pts: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| !only_front || p.pareto)
            .map(|p| (x(p), p.accuracy))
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
                name: "send-on-delta thresholds".into(),
                points: curve(x, false),
            },
            Series {
                name: "Pareto front".into(),
                points: curve(x, true),
            },
        ],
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
