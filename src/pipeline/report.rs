//! The report stage: `REPORT.md` of a study, the paper's Table I (parameters, memory, training time, accuracy)
//! beside the honest metrics (balanced accuracy, macro F1, macro AUC, per-class recall), the
//! data, the configuration and the figures. Every number is taken from the [`StudyResult`];
//! none is typed in.

use super::Recordings;
use super::alarms::AlarmReport;
use super::study::{DataSource, ModelResult, StudyResult};
use crate::format::{count, duration_ns, human};
use spikelane_datasets::{Label, Split};
use std::fmt::Write;

/// `Some(x)` formatted with `digits` decimals, `None` as `-`.
fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |v| format!("{v:.digits$}"))
}

fn mib(bytes: Option<u64>) -> String {
    bytes.map_or("-".into(), |b| format!("{:.1}", b as f64 / 1048576.0))
}

/// The accuracy–energy front: per preset, every compared model's balanced accuracy and macro
/// AUC against pJ per window (compute + data movement), and the cheapest within 1 point of the
/// best.
fn front_section(md: &mut String, r: &StudyResult) {
    let _ = writeln!(md, "## Accuracy against energy (test split)\n");
    let _ = writeln!(
        md,
        "pJ per window: compute + data movement (`spikelane_engine::memory`). The SNNs are measured on the engine (the sparse-trained one under send-on-delta with its training threshold, the 8-bit one in fixed point); the ANN-equivalents' energies are analytic and their accuracy is not measured (no ANN is trained); the ESN's and LSTM's energies are their MACs plus one parameter read per MAC (their state traffic is not charged: a lower bound). ★ marks the Pareto front.\n"
    );
    for f in &r.front {
        let _ = writeln!(md, "### {}\n", f.preset);
        let _ = writeln!(
            md,
            "| model | balanced acc. | macro AUC | pJ per window | front |"
        );
        let _ = writeln!(md, "|---|---:|---:|---:|:---:|");
        for p in &f.points {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} |",
                p.model,
                opt(p.balanced_accuracy, 4),
                opt(p.macro_auc, 4),
                human(p.pj_per_window),
                if p.pareto { "★" } else { "" }
            );
        }
        let _ = writeln!(
            md,
            "\nCheapest within 1 point of the best balanced accuracy: {}.\n",
            f.cheapest_within_one_point.as_deref().unwrap_or("-")
        );
    }
}

/// The Markdown report of `r`.
pub fn render(r: &StudyResult) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# spikelane study report\n");
    let source = match &r.config.data {
        DataSource::Synthetic(s) => format!(
            "the embedded synthetic highway ({} recording(s) of {} min, seed {})",
            s.recordings, s.minutes, s.seed
        ),
        DataSource::Recordings(Recordings { format, inputs }) => format!(
            "{format} recordings: {}",
            inputs
                .iter()
                .map(|p| format!("`{}`", p.display()))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let _ = writeln!(
        md,
        "Data: {source}. {} windows, {} lane changes; the study took {:.1} s.\n",
        count(r.data.windows as u64),
        count(r.data.lane_changes as u64),
        r.seconds
    );
    data_table(&mut md, r);
    table_one(&mut md, &r.models);
    honest_table(&mut md, &r.models);
    alarms_section(&mut md, r);
    energy_section(&mut md, r);
    front_section(&mut md, r);
    stream_section(&mut md, r);
    let _ = writeln!(md, "## Figures\n");
    // The sample case and the alarm curves are already shown in their sections.
    let shown = r.stream.as_ref().map(|s| s.figure.as_str());
    let listed = |f: &&String| {
        Some(f.as_str()) != shown
            && f.as_str() != "alarm_curve.svg"
            && !f.starts_with("sample_case_")
    };
    for f in r.figures.iter().filter(listed) {
        let _ = writeln!(md, "![{f}]({f})");
    }
    let _ = writeln!(md, "\n## Configuration\n");
    let _ = writeln!(
        md,
        "Trainer: at most {} epochs (LSTM {}), patience {}, batch {}, learning rate {}, \
         balance {:?}, seed {}. Split: {:?}, seed {}. Horizon {} s, step {} s.",
        r.config.train.epochs,
        r.config.lstm_epochs,
        r.config.train.patience,
        r.config.train.batch,
        r.config.train.lr,
        r.config.train.balance,
        r.config.train.seed,
        r.config.extract.split.kind,
        r.config.extract.split.seed,
        r.config.extract.window.horizon_s,
        r.config.extract.window.step_s,
    );
    let _ = writeln!(
        md,
        "\nThe full configuration is in `summary.json` (key `config`); running the same \
         command again gives the same windows and the same models."
    );
    md
}

/// The profile of the trained SNN (the same text as `profile/profile.md`), its headings one
/// level down so that it nests under this report's section.
fn energy_section(md: &mut String, r: &StudyResult) {
    let _ = writeln!(
        md,
        "## Operations and energy: the SNN on the engine
"
    );
    let _ = writeln!(
        md,
        "The trained SNN (`{}`) run on the engine's event-driven and dense executors over the \
         test split, direct encoding, every energy preset. The same profile is in \
         `profile/profile.md` and `profile/profile.json`.\n",
        r.snn_model
    );
    let profile = crate::profile::markdown::render(&r.profile.report);
    for line in profile.lines().skip_while(|l| l.starts_with("# ")) {
        if line.starts_with('#') {
            let _ = writeln!(md, "#{line}");
        } else {
            let _ = writeln!(md, "{line}");
        }
    }
    let _ = writeln!(md);
}

fn stream_section(md: &mut String, r: &StudyResult) {
    let _ = writeln!(md, "## Streaming: real-time intention prediction\n");
    let Some(st) = &r.stream else {
        let _ = writeln!(
            md,
            "No test-split vehicle changes lane: nothing streamed.\n"
        );
        return;
    };
    let s = &st.summary;
    let _ = writeln!(
        md,
        "The trained SNN streamed over the recordings on the engine ({} mode, direct encoding, \
         one update per vehicle and step, `stream.jsonl`): {} updates of {} vehicles, {} \
         updates/s end to end (reading, updating, writing JSON), update latency p50 {}, p99 {}, \
         max {}.",
        s.mode,
        count(s.counts.updates),
        count(s.counts.vehicles),
        count(s.updates_per_second.round() as u64),
        duration_ns(s.latency.p50_ns),
        duration_ns(s.latency.p99_ns),
        duration_ns(s.latency.max_ns)
    );
    let o = &s.ops_per_update;
    let _ = writeln!(
        md,
        "\nPer update (mean / p99): {:.1} / {} MACs, {:.1} / {} ACs, {:.1} / {} membrane \
         updates, {:.1} / {} events.\n",
        o.macs.mean,
        o.macs.p99,
        o.acs.mean,
        o.acs.p99,
        o.membrane_updates.mean,
        o.membrane_updates.p99,
        o.events.mean,
        o.events.p99
    );
    let _ = writeln!(
        md,
        "| energy preset | pJ per update, mean | p99 |\n|---|---:|---:|"
    );
    for (name, e) in &s.energy_pj_per_update {
        let _ = writeln!(md, "| {name} | {:.1} | {:.1} |", e.mean, e.p99);
    }
    if let Some(g) = &s.ground_truth {
        let _ = writeln!(
            md,
            "\nAgainst the lane changes of the {} test-split vehicles (held out from training, \
             `test_vehicles.csv`): {} of {} anticipated by a prediction stable for {} updates, \
             mean {} s, median {} s before the vehicle enters the new lane; {} false alarms in \
             {:.2} vehicle-hours: {} per vehicle-hour{}.",
            count(g.vehicles as u64),
            count(g.anticipated as u64),
            count(g.lane_changes as u64),
            g.params.stable_updates,
            opt(g.mean_anticipation_s, 2),
            opt(g.median_anticipation_s, 2),
            count(g.false_alarms),
            g.vehicle_hours,
            opt(g.false_alarms_per_vehicle_hour, 1),
            g.false_alarms_per_vehicle_hour.filter(|r| *r > 0.0).map_or(
                String::new(),
                |r| format!(", one every {} s of a vehicle's driving", human(3600.0 / r))
            )
        );
    }
    if let Some(p) = s.alarms.as_ref().and_then(|a| a.policy.as_ref()) {
        let t = &p.scored;
        let _ = writeln!(
            md,
            "\nWith the SNN's calibrated alarm policy (the updates' `label`), scored over the \
             updates whose window the extraction labels (as the Alarms section scores the \
             windows, and with the same result): {} of {} lane changes anticipated ≥ {} s \
             before the crossing (mean lead {} s), {} false alarms per vehicle-hour.",
            t.anticipated,
            t.lane_changes,
            r.config.alarms.lead_s,
            opt(t.mean_lead_s, 2),
            opt(t.fa_per_hour, 1)
        );
    }
    let _ = writeln!(
        md,
        "\nSample case, test vehicle `{}` (its lane changes' initiation `t_s` and crossing `t_c` \
         marked): ![{}]({})\n",
        st.vehicle, st.figure, st.figure
    );
}

/// Anticipation against false alarms per model: AUC by time to crossing, anticipation at
/// ≤ 1, 5, 10 false alarms per vehicle-hour, the calibrated policies, the curves.
fn alarms_section(md: &mut String, r: &StudyResult) {
    let _ = writeln!(
        md,
        "## Alarms: anticipation against false alarms (test split)\n"
    );
    let _ = writeln!(
        md,
        "Each model's probabilities, per test vehicle in time order, through the alarm policy \
         (per direction: on at `p ≥ on` for {} updates, off below `on − {}`). A lane change is \
         anticipated when the alarm of its direction is on at least {} s before the crossing \
         (within `[t_s − H, t_c)`); a false alarm is a rise outside every change of that \
         direction's `[t_s − H, t_c + {} s]`. The policy is calibrated on the validation split \
         to at most {} false alarms per vehicle-hour.\n",
        r.config.alarms.min_updates,
        r.config.alarms.hysteresis,
        r.config.alarms.lead_s,
        r.config.alarms.grace_s,
        r.config.target_fa
    );
    let with: Vec<(&ModelResult, &AlarmReport)> = r
        .models
        .iter()
        .filter_map(|m| Some((m, m.alarms.as_ref()?)))
        .collect();
    let Some((_, first)) = with.first() else {
        let _ = writeln!(md, "No test window: no alarm figures.\n");
        return;
    };
    let bins: Vec<&str> = first
        .auc_by_ttc
        .iter()
        .flatten()
        .map(|b| b.bin.as_str())
        .collect();
    let _ = writeln!(
        md,
        "Macro AUC by time to crossing of the window's end (each bin with every keep window; \
         `keep`: class keep one-vs-rest; `all`: the split):\n"
    );
    let _ = writeln!(md, "| model | {} |", bins.join(" | "));
    let _ = writeln!(md, "|---|{}", "---:|".repeat(bins.len()));
    for (m, a) in &with {
        let cells: Vec<String> = a
            .auc_by_ttc
            .iter()
            .flatten()
            .map(|b| format!("{} (n {})", opt(b.macro_auc, 3), b.n))
            .collect();
        let _ = writeln!(md, "| {} | {} |", m.kind, cells.join(" | "));
    }
    let _ = writeln!(
        md,
        "\nAnticipated share, mean and median lead at ≤ N false alarms per vehicle-hour (the \
         curve's best point within the bound, threshold chosen on the test split):\n"
    );
    let heads: Vec<String> = first
        .at_fa
        .iter()
        .map(|a| format!("≤ {} FA/veh-h", a.fa_per_hour))
        .collect();
    let _ = writeln!(md, "| model | {} |", heads.join(" | "));
    let _ = writeln!(md, "|---|{}", "---:|".repeat(heads.len()));
    for (m, a) in &with {
        let cells: Vec<String> = a
            .at_fa
            .iter()
            .map(|p| {
                format!(
                    "{} ({} / {} s, θ {})",
                    opt(p.anticipated_share, 3),
                    opt(p.mean_lead_s, 2),
                    opt(p.median_lead_s, 2),
                    opt(p.threshold, 3)
                )
            })
            .collect();
        let _ = writeln!(md, "| {} | {} |", m.kind, cells.join(" | "));
    }
    let _ = writeln!(
        md,
        "\nThe calibrated policies (chosen on val, scored on test):\n\n| model | on left | on \
         right | val FA/veh-h | test FA/veh-h | test anticipated | mean lead s |\n\
         |---|---:|---:|---:|---:|---:|---:|"
    );
    for (m, a) in &with {
        let Some(p) = &a.policy else { continue };
        let (c, t) = (&p.calibrated, &p.scored);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} of {} | {} |",
            m.kind,
            c.policy.on[0],
            c.policy.on[1],
            opt(c.fa_per_hour, 1),
            opt(t.fa_per_hour, 1),
            t.anticipated,
            t.lane_changes,
            opt(t.mean_lead_s, 2)
        );
    }
    let _ = writeln!(md, "\n![alarm_curve.svg](alarm_curve.svg)\n");
    for c in &r.sample_cases {
        let _ = writeln!(
            md,
            "Sample case, {} change of test vehicle `{}` (recording `{}`): the probability of the \
             true direction from each model (SNN blue, LSTM red, ESN yellow), the horizon band \
             `[t_s − H, t_c)` shaded, and the top-down scene of the same interval. \
             ![{}]({})\n",
            c.direction.name(),
            c.vehicle,
            c.source,
            c.figure,
            c.figure
        );
    }
    let _ = writeln!(
        md,
        "The curves (symmetric on level θ; false alarms per vehicle-hour / anticipated share):\n"
    );
    let kinds: Vec<&str> = with.iter().map(|(m, _)| m.kind.as_str()).collect();
    let _ = writeln!(md, "| θ | {} |", kinds.join(" | "));
    let _ = writeln!(md, "|---:|{}", "---:|".repeat(kinds.len()));
    for (i, p) in first.alarm_curve.iter().enumerate() {
        let cells: Vec<String> = with
            .iter()
            .map(|(_, a)| {
                let q = &a.alarm_curve[i];
                format!(
                    "{} / {}",
                    opt(q.fa_per_hour, 1),
                    opt(q.anticipated_share, 3)
                )
            })
            .collect();
        let _ = writeln!(md, "| {} | {} |", p.threshold, cells.join(" | "));
    }
    let _ = writeln!(md);
}

fn data_table(md: &mut String, r: &StudyResult) {
    let _ = writeln!(md, "## Windows per split\n");
    let _ = writeln!(
        md,
        "| split | keep | left | right | lane changes left | lane changes right |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|");
    for split in Split::ALL {
        let s = r.data.summary.of(split);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            split.name(),
            s.windows[0],
            s.windows[1],
            s.windows[2],
            s.lane_changes_left,
            s.lane_changes_right
        );
    }
    let _ = writeln!(md);
}

fn table_one(md: &mut String, models: &[ModelResult]) {
    let _ = writeln!(md, "## Table I (the paper's columns)\n");
    let _ = writeln!(
        md,
        "| model | parameters | weight bytes | peak training memory (MiB) | training s | s per epoch (median, min-max) | epochs run | best epoch | accuracy |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---|---:|---:|---:|");
    for m in models {
        let per_epoch = m.epoch_seconds.map_or("-".into(), |s| {
            format!("{:.3} ({:.3}-{:.3})", s.median, s.min, s.max)
        });
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.2} | {} | {} | {} | {} |",
            m.kind,
            m.n_params,
            m.weight_bytes,
            mib(m.peak_training_rss_bytes),
            m.training_seconds,
            per_epoch,
            m.epochs_run,
            m.epochs_to_converge,
            opt(m.test.as_ref().map(|t| t.accuracy), 4)
        );
    }
    let _ = writeln!(
        md,
        "\nAccuracy is on the test split's natural class distribution, where `keep` dominates: \
         a model that always says keep scores the keep share. The next table is the honest one.\n"
    );
}

fn honest_table(md: &mut String, models: &[ModelResult]) {
    let _ = writeln!(md, "## Honest metrics (test split)\n");
    let recalls: Vec<String> = Label::NAMES.iter().map(|n| format!("recall {n}")).collect();
    let _ = writeln!(
        md,
        "| model | windows | accuracy | balanced accuracy | macro F1 | macro AUC | {} |",
        recalls.join(" | ")
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for m in models {
        let Some(t) = &m.test else {
            let _ = writeln!(md, "| {} | 0 | - | - | - | - | - | - | - |", m.kind);
            continue;
        };
        let recall: Vec<String> = t.per_class.iter().map(|c| opt(c.recall, 4)).collect();
        let _ = writeln!(
            md,
            "| {} | {} | {:.4} | {:.4} | {:.4} | {} | {} |",
            m.kind,
            t.n,
            t.accuracy,
            t.balanced_accuracy,
            t.macro_f1,
            opt(t.macro_auc, 4),
            recall.join(" | ")
        );
    }
    let _ = writeln!(md);
}
