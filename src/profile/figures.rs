//! SVG figures of a profile: energy per window of every compared execution (one chart per
//! preset, log scale) and the event-driven energy per layer and kind of operation.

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
    let mut bars = vec![
        bar("SNN event", e.event),
        bar("SNN dense", e.dense),
        bar("SNN zero-skip", e.dense_zero_skip),
        bar("ANN-equiv.", e.ann),
    ];
    bars.extend(e.esn.map(|v| bar("ESN", v)));
    bars.extend(e.lstm.map(|v| bar("LSTM", v)));
    BarChart {
        title: format!("Energy per window, {} ({encoder} encoding)", p.preset),
        y_label: "pJ per window (log)".into(),
        bars,
        log_y: true,
    }
}

fn layer_chart(p: &PresetEnergy, windows: usize) -> BarChart {
    let n = windows.max(1) as f64;
    let mut bars = Vec::new();
    for l in &p.layers {
        let b = &l.event_breakdown;
        for (kind, v) in [
            ("MAC", b.mac_pj),
            ("AC", b.ac_pj),
            ("update", b.update_pj),
            ("idle", b.idle_pj),
            ("queue", b.queue_pj),
        ] {
            if v > 0.0 {
                bars.push(bar(&format!("{} {kind}", l.name), v / n));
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
