//! The profile report as Markdown (tables generated from the report; nothing typed in).

use super::report::{CountSummary, ProfileReport};
use crate::format::{count, grouped, percent};
use std::fmt::Write;

/// Picks one count of a summary.
type Count = fn(&CountSummary) -> u64;

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// Renders `r` as a Markdown document.
pub fn render(r: &ProfileReport) -> String {
    let mut md = String::new();
    let n = r.windows.max(1) as f64;
    let _ = writeln!(md, "# spikelane profile\n");
    let _ = writeln!(
        md,
        "Model `{}`, windows `{}` (split `{}`, {} windows); arithmetic: {}.\n",
        r.meta.model_file, r.meta.windows_file, r.meta.split, r.windows, r.arithmetic
    );
    let e = &r.encoder;
    let _ = writeln!(md, "## Encoder\n");
    let _ = writeln!(
        md,
        "`{}` ({}): {} {} inputs for {} features, {} engine steps per window. Cost in events: {} (at most {} per sample and feature). Fits the trained model: {}.\n",
        e.name,
        e.config,
        e.inputs,
        e.input_kind,
        e.features,
        e.steps_per_window,
        e.cost_formula,
        e.max_events_per_sample_feature,
        if e.fits_trained_model { "yes" } else { "no" }
    );
    let a = &r.accuracy;
    let _ = writeln!(md, "## Accuracy\n");
    let _ = writeln!(
        md,
        "Event executor {} (balanced {}), dense executor {} (balanced {}); the executors agree on {} of the windows. {}.\n",
        opt(a.event, 4),
        opt(a.balanced_event, 4),
        opt(a.dense, 4),
        opt(a.balanced_dense, 4),
        percent(a.executors_agree),
        a.note
    );
    let _ = writeln!(md, "## Operations (mean per window; totals over the set)\n");
    let _ = writeln!(
        md,
        "| count | event / window | dense / window | event total | dense total |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|");
    let rows: [(&str, Count); 10] = [
        ("input events", |c| c.input_events),
        ("events", |c| c.events),
        ("dense synaptic ops", |c| c.dense_synops),
        ("effective MACs", |c| c.effective_macs),
        ("effective ACs", |c| c.effective_acs),
        ("neuron-steps", |c| c.neuron_steps),
        ("membrane updates", |c| c.membrane_updates),
        ("crossing predictions", |c| c.prediction_evals),
        ("spikes", |c| c.spikes),
        ("queue operations", |c| c.queue_ops),
    ];
    let (ev, de) = (&r.totals.event, &r.totals.dense);
    for (name, f) in rows {
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} |",
            grouped(f(ev) as f64 / n, 2),
            grouped(f(de) as f64 / n, 2),
            count(f(ev)),
            count(f(de))
        );
    }
    let _ = writeln!(
        md,
        "| activation sparsity | {:.4} | {:.4} | | |\n",
        ev.activation_sparsity, de.activation_sparsity
    );
    let w = &r.per_window;
    let _ = writeln!(
        md,
        "Per window (event executor): events {}–{}, effective MACs {}–{}, spikes {}–{}.\n",
        w.min.events,
        w.max.events,
        w.min.effective_macs,
        w.max.effective_macs,
        w.min.spikes,
        w.max.spikes
    );
    let _ = writeln!(
        md,
        "## Per layer (mean per window, event / dense executor)\n"
    );
    let _ = writeln!(
        md,
        "| layer | dense synops | eff. MACs | eff. ACs | membrane updates | spikes | events | queue ops | activation sparsity |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for l in &r.layers {
        let pair = |a: u64, b: u64| format!("{:.2} / {:.2}", a as f64 / n, b as f64 / n);
        let _ = writeln!(
            md,
            "| {} | {:.0} | {} | {} | {} | {} | {:.2} | {:.2} | {} |",
            l.name,
            l.event.dense_synops as f64 / n,
            pair(l.event.effective_macs, l.dense.effective_macs),
            pair(l.event.effective_acs, l.dense.effective_acs),
            pair(l.event.membrane_updates, l.dense.membrane_updates),
            pair(l.event.spikes, l.dense.spikes),
            l.event.events as f64 / n,
            l.event.queue_ops as f64 / n,
            opt(l.activation_sparsity, 4)
        );
    }
    let _ = writeln!(md, "\n## Energy (pJ per window)\n");
    let _ = writeln!(
        md,
        "| preset | event-driven | dense | dense, zero-skip | ANN-equivalent | ESN | LSTM | event / dense | event / ANN |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for p in &r.energy {
        let e = &p.per_window_pj;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} |",
            p.preset,
            grouped(e.event, 2),
            grouped(e.dense, 2),
            grouped(e.dense_zero_skip, 2),
            grouped(e.ann, 2),
            e.esn.map_or("–".into(), |v| grouped(v, 1)),
            e.lstm.map_or("–".into(), |v| grouped(v, 1)),
            p.event_over_dense,
            p.event_over_ann
        );
    }
    let _ = writeln!(
        md,
        "\n## Energy with data movement (pJ per window: compute + memory)\n"
    );
    let _ = writeln!(
        md,
        "| preset | event-driven | dense | ANN-equivalent | ANN 45 nm fp32 | ANN 45 nm int8 | event / dense | event / ANN fp32 | event / ANN int8 |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let split = |s: &super::report::Split| {
        format!(
            "{} ({} + {})",
            grouped(s.total_pj, 1),
            grouped(s.compute_pj, 1),
            grouped(s.memory_pj, 1)
        )
    };
    for p in &r.energy {
        let d = &p.deployment;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} |",
            p.preset,
            split(&d.event),
            split(&d.dense),
            split(&d.ann),
            split(&d.ann_fp32),
            split(&d.ann_int8),
            d.event_over_dense,
            d.event_over_ann_fp32,
            d.event_over_ann_int8
        );
    }
    for p in &r.energy {
        let _ = writeln!(md, "\n### {} per layer (pJ per window)\n", p.preset);
        let _ = writeln!(md, "Source: {}\n", p.costs.source);
        let _ = writeln!(
            md,
            "| layer | event | dense | ANN | event: MACs | ACs | updates | idle | queue |"
        );
        let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
        for l in &p.layers {
            let b = &l.event_breakdown;
            let _ = writeln!(
                md,
                "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                l.name,
                l.event_pj / n,
                l.dense_pj / n,
                l.ann_pj / n,
                b.mac_pj / n,
                b.ac_pj / n,
                b.update_pj / n,
                b.idle_pj / n,
                b.queue_pj / n
            );
        }
        let _ = writeln!(
            md,
            "\nData movement ({}):\n\n| layer | event: parameters | state | routing | dense memory | ANN memory |",
            p.costs.memory.source
        );
        let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|");
        for l in &p.layers {
            let m = &l.event_memory;
            let _ = writeln!(
                md,
                "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                l.name,
                m.param_pj / n,
                m.state_pj / n,
                m.route_pj / n,
                l.dense_memory.total() / n,
                l.ann_memory.total() / n
            );
        }
    }
    let _ = writeln!(md, "\n## Baselines (analytic MACs per window)\n");
    let _ = writeln!(md, "| model | MACs | formula |");
    let _ = writeln!(md, "|---|---:|---|");
    for b in &r.baselines {
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            b.model,
            count(b.macs_per_window),
            b.formula
        );
    }
    let _ = writeln!(md, "\n## Verdict\n");
    for v in &r.verdict {
        let _ = writeln!(md, "- {v}");
    }
    md
}
