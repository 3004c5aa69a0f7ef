//! SVG figures of a profile, per preset: the SNN's executions against its ANN-equivalent on a
//! linear scale (their ratios are what matters, e.g. event / dense = 0.96), the SNN against the
//! ESN and LSTM baselines on a log scale (they differ by orders of magnitude), and the
//! event-driven energy per layer and kind of operation; every bar carries its value.

use super::report::{PresetEnergy, ProfileReport};
use crate::plot::{Bar, BarChart, render_bar_chart};

/// `(file stem, svg)` of every figure of `r`.
pub fn render(r: &ProfileReport) -> anyhow::Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    for p in &r.energy {
        out.push((
            format!("energy-{}", p.preset),
            render_bar_chart(&energy_chart(p, &r.encoder.name))?,
        ));
        if let Some(chart) = baseline_chart(p) {
            out.push((format!("baselines-{}", p.preset), render_bar_chart(&chart)?));
        }
        out.push((
            format!("layers-{}", p.preset),
            render_bar_chart(&layer_chart(p, r.windows))?,
        ));
    }
    Ok(out)
}

fn bar(label: &str, value: f64) -> Bar {
    Bar {
        label: label.into(),
        value,
        range: None,
    }
}

fn energy_chart(p: &PresetEnergy, encoder: &str) -> BarChart {
    let e = &p.per_window_pj;
    let of_dense = |v: f64| format!("{:.2}× dense", v / e.dense);
    BarChart {
        title: format!("Energy per window, {} ({encoder} encoding)", p.preset),
        y_label: "pJ per window".into(),
        bars: vec![
            bar(&format!("SNN event ({})", of_dense(e.event)), e.event),
            bar("SNN dense", e.dense),
            bar(
                &format!("zero-skip ({})", of_dense(e.dense_zero_skip)),
                e.dense_zero_skip,
            ),
            bar(&format!("ANN-equiv. ({})", of_dense(e.ann)), e.ann),
        ],
        log_y: false,
    }
}

/// The event-driven SNN against the ESN and LSTM baselines, when the profile has them.
fn baseline_chart(p: &PresetEnergy) -> Option<BarChart> {
    let e = &p.per_window_pj;
    let times = |v: f64| format!("{:.0}× SNN", v / e.event);
    let mut bars = vec![bar("SNN event", e.event)];
    bars.extend(e.esn.map(|v| bar(&format!("ESN ({})", times(v)), v)));
    bars.extend(e.lstm.map(|v| bar(&format!("LSTM ({})", times(v)), v)));
    (bars.len() > 1).then(|| BarChart {
        title: format!("Energy per window against the baselines, {}", p.preset),
        y_label: "pJ per window (log scale)".into(),
        bars,
        log_y: true,
    })
}

fn layer_chart(p: &PresetEnergy, windows: usize) -> BarChart {
    let n = windows.max(1) as f64;
    let mut bars = Vec::new();
    for l in &p.layers {
        let b = &l.event_breakdown;
        // `fc1 → lif`: the synapses' operations are fc1's, the neurons' lif's.
        let (synapses, neurons) = l.name.split_once(" → ").unwrap_or((&l.name, &l.name));
        for (part, kind, v) in [
            (synapses, "MAC", b.mac_pj),
            (synapses, "AC", b.ac_pj),
            (neurons, "update", b.update_pj),
            (neurons, "idle", b.idle_pj),
            (neurons, "queue", b.queue_pj),
        ] {
            if v > 0.0 {
                bars.push(bar(&format!("{part} {kind}"), v / n));
            }
        }
    }
    BarChart {
        title: format!("Event-driven energy by layer and operation, {}", p.preset),
        y_label: "pJ per window".into(),
        bars,
        log_y: false,
    }
}
