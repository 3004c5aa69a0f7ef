//! The report's verdict: sentences generated from the report's own figures, saying where the
//! energy goes and whether event-driven execution saves energy for this model.

use super::report::ProfileReport;
use crate::format::grouped;

fn pct(part: f64, whole: f64) -> f64 {
    if whole > 0.0 {
        100.0 * part / whole
    } else {
        0.0
    }
}

/// The verdict of `r`; `samples` is the number of samples per window. The hidden-layer
/// sentence assumes the paper's shape (one population feeding the readout) and is only said then.
pub fn verdict(r: &ProfileReport, samples: u64) -> Vec<String> {
    let mut out = Vec::new();
    let n = r.windows.max(1) as f64;
    let (Some(first), Some(readout)) = (r.layers.first(), r.layers.last()) else {
        return out;
    };
    let direct_values = samples * r.encoder.features as u64;
    let e = &r.totals.event;
    out.push(format!(
        "Input ({} encoding): {:.1} input events per window ({:.1} % of the {} values a direct encoding sends); the first layer '{}' performed {:.1} effective MACs and {:.1} effective ACs per window, against {:.0} dense synaptic operations.",
        r.encoder.name,
        e.input_events as f64 / n,
        pct(e.input_events as f64 / n, direct_values as f64),
        direct_values,
        first.name,
        first.event.effective_macs as f64 / n,
        first.event.effective_acs as f64 / n,
        first.event.dense_synops as f64 / n,
    ));
    if r.layers.len() == 2 {
        out.push(format!(
        "Hidden layer: {:.2} spikes per window, activation sparsity {:.1} %. Its spikes feed only the readout '{}', computed once per window on spike rates: {:.1} effective MACs per window of {:.0} dense, so hidden-layer sparsity can save at most {:.0} MACs per window, against the first layer's {:.1}.",
        first.event.spikes as f64 / n,
        100.0 * first.activation_sparsity.unwrap_or(1.0),
        readout.name,
        readout.event.effective_macs as f64 / n,
        readout.event.dense_synops as f64 / n,
        readout.event.dense_synops as f64 / n,
        (first.event.effective_macs + first.event.effective_acs) as f64 / n,
    ));
    }
    for p in &r.energy {
        let w = &p.per_window_pj;
        let baselines = match (w.esn, w.lstm) {
            (Some(esn), Some(lstm)) => format!(
                "; the ESN needs {} pJ ({:.1}×) and the LSTM {} pJ ({:.1}×)",
                grouped(esn, 1),
                esn / w.event,
                grouped(lstm, 1),
                lstm / w.event
            ),
            _ => String::new(),
        };
        out.push(format!(
            "{}: the event-driven run costs {} pJ per window, {:.2}× the dense clock-driven run of the same SNN ({} pJ; {} pJ with zero-skipping) and {:.2}× its ANN-equivalent ({} pJ){}.",
            p.preset,
            grouped(w.event, 1),
            p.event_over_dense,
            grouped(w.dense, 1),
            grouped(w.dense_zero_skip, 1),
            p.event_over_ann,
            grouped(w.ann, 1),
            baselines
        ));
        let total: f64 = p.layers.iter().map(|l| l.event_pj).sum();
        if let (Some(l0), Some(lr)) = (p.layers.first(), p.layers.last()) {
            let b = &l0.event_breakdown;
            out.push(format!(
                "{}, where the event-driven energy goes: first layer '{}': synapses {:.1} % (MACs on real-valued inputs {:.1} %, ACs on spikes {:.1} %), its membrane updates and crossing predictions {:.1} %, idle neuron-steps {:.1} %, queue operations {:.1} %; readout '{}' {:.1} %.",
                p.preset,
                l0.name,
                pct(b.mac_pj + b.ac_pj, total),
                pct(b.mac_pj, total),
                pct(b.ac_pj, total),
                pct(b.update_pj, total),
                pct(b.idle_pj, total),
                pct(b.queue_pj, total),
                lr.name,
                pct(lr.event_pj, total),
            ));
        }
        let overhead = overhead_per_window(r, p);
        let conclusion = if p.event_over_dense < 1.0 {
            format!(
                "{}: event-driven execution saves {:.1} % of the dense run's energy for this model (its own bookkeeping, crossing predictions and queue operations, costs {:.1} pJ per window)",
                p.preset,
                100.0 * (1.0 - p.event_over_dense),
                overhead
            )
        } else {
            format!(
                "{}: event-driven execution does not save energy for this model: it costs {:.1} % more than the dense run, because its own bookkeeping (crossing predictions and queue operations, {:.1} pJ per window) outweighs the work it skips",
                p.preset,
                100.0 * (p.event_over_dense - 1.0),
                overhead
            )
        };
        let versus_ann = if p.event_over_ann < 1.0 {
            format!(
                "and {:.1} % less than the ANN-equivalent",
                100.0 * (1.0 - p.event_over_ann)
            )
        } else {
            format!(
                "and it costs {:.1} % more than the ANN-equivalent, which charges no neuron updates",
                100.0 * (p.event_over_ann - 1.0)
            )
        };
        out.push(format!("{conclusion}, {versus_ann}."));
        out.push(deployment_sentence(p));
    }
    out
}

/// The verdict with data movement under `p`: where the event-driven energy goes and how it
/// compares with the dense run and the ANN-equivalent at 45 nm fp32 and int8.
fn deployment_sentence(p: &super::report::PresetEnergy) -> String {
    let d = &p.deployment;
    let memory: (f64, f64, f64) = p.layers.iter().fold((0.0, 0.0, 0.0), |a, l| {
        let m = &l.event_memory;
        (a.0 + m.param_pj, a.1 + m.state_pj, a.2 + m.route_pj)
    });
    let all = memory.0 + memory.1 + memory.2;
    let compare = |ratio: f64, what: &str| {
        if ratio < 1.0 {
            format!("{:.1} % less than {what}", 100.0 * (1.0 - ratio))
        } else {
            format!("{:.1} % more than {what}", 100.0 * (ratio - 1.0))
        }
    };
    format!(
        "{} with data movement: the event-driven run costs {} pJ per window ({} compute, {} memory: {:.1} % of it parameter reads, {:.1} % state accesses, {:.1} % event routing), {} ({} pJ), {} ({} pJ) and {} ({} pJ).",
        p.preset,
        grouped(d.event.total_pj, 1),
        grouped(d.event.compute_pj, 1),
        grouped(d.event.memory_pj, 1),
        pct(memory.0, all),
        pct(memory.1, all),
        pct(memory.2, all),
        compare(d.event_over_dense, "the dense run of the same SNN"),
        grouped(d.dense.total_pj, 1),
        compare(d.event_over_ann_fp32, "the ANN-equivalent at 45 nm fp32"),
        grouped(d.ann_fp32.total_pj, 1),
        compare(d.event_over_ann_int8, "at 45 nm int8"),
        grouped(d.ann_int8.total_pj, 1),
    )
}

/// Energy per window of the event executor's own work under `p`: crossing predictions and
/// queue operations.
fn overhead_per_window(r: &ProfileReport, p: &super::report::PresetEnergy) -> f64 {
    let e = &r.totals.event;
    let n = r.windows.max(1) as f64;
    (e.prediction_evals as f64 * p.costs.neuron_update_pj
        + e.queue_ops as f64 * p.costs.queue_op_pj)
        / n
}
