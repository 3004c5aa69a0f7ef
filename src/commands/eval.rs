//! `spikelane eval`: evaluates a model file on one split of a windows CSV (default `test`),
//! normalising with the statistics stored in the model file. An imported network (a network
//! file from `spikelane import`, or a `.nir` graph directly) is run on the raw window features
//! on the engine's dense executor (class scores: the mean over the window's steps of the
//! graph's Output); its `model` summary is `kind, source, n_params, weight_bytes, file_bytes,
//! populations` (it has no training record), and `--engine-check` does not apply to it.
//! A quantised model (`spikelane quantise`) runs on the engine's dense executor in its integer
//! mode (inputs on its input grid, fixed-point membrane), not on the float forward pass.
//!
//! The metrics are those of [`spikelane_models::metrics`], on the natural distribution of the
//! split; balanced accuracy and macro F1 / AUC are the class-balanced figures. With `--json`
//! stdout gets one JSON object with the keys `model_file`, `kind`, `windows_file`, `split`,
//! `metrics` ([`spikelane_models::Metrics`]), `model` ([`spikelane_models::ModelSummary`]) and,
//! with `--engine-check`, `engine` ([`spikelane_models::engine_check::EngineAgreement`]);
//! a split without windows is an error. With the windows' sidecar (its lane changes), the
//! alarm figures of [`crate::pipeline::alarms`]: `alarm_curve`, `at_fa`, `auc_by_ttc`, and
//! `policy` for a model with a calibrated policy (`--alarm-plot` draws the curve). `--predictions` writes one
//! row per window: `split,source,vehicle,end_frame,label,p_keep,p_left,p_right`.

use crate::cli::values::SubsetArg;
use crate::interchange::{Loaded, NetworkFile, load, predict};
use crate::pipeline::Subset;
use crate::pipeline::alarms::{self, AlarmJob, AlarmReport, LaneChanges};
use crate::pipeline::evaluate::{Evaluation, evaluate};
use crate::pipeline::extract::WindowsFile;
use anyhow::{Context, bail};
use serde::Serialize;
use spikelane_datasets::{N_CLASSES, read_windows_csv};
use spikelane_models::alarm::Calibrated;
use spikelane_models::dataset::write_predictions_csv;
use spikelane_models::engine_check::{EngineAgreement, compare_with_engine};
use spikelane_models::{Metrics, ModelSummary, Normalisation};
use std::path::PathBuf;

/// Flags of `spikelane eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON).
    #[arg(long)]
    pub model: PathBuf,
    /// Windows CSV.
    #[arg(long)]
    pub windows: PathBuf,
    /// Which windows to evaluate.
    #[arg(long, value_enum, default_value_t = SubsetArg::Test)]
    pub split: SubsetArg,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write per-window probabilities to this CSV.
    #[arg(long)]
    pub predictions: Option<PathBuf>,
    /// SNN only: also run every window on the engine's dense and event executors and report
    /// how they agree with the trainer's forward pass (key `engine`).
    #[arg(long)]
    pub engine_check: bool,
    /// Draw the anticipation–false-alarm curve into this SVG (needs the windows' sidecar).
    #[arg(long)]
    pub alarm_plot: Option<PathBuf>,
}

/// The JSON summary of `spikelane eval`.
#[derive(Debug, Serialize)]
struct EvalSummary {
    model_file: String,
    kind: String,
    windows_file: String,
    split: String,
    metrics: Metrics,
    model: ModelInfo,
    #[serde(skip_serializing_if = "Option::is_none")]
    engine: Option<EngineAgreement>,
    /// `alarm_curve`, `at_fa`, `auc_by_ttc` and `policy`: absent without the windows' sidecar.
    #[serde(flatten)]
    alarms: Option<AlarmReport>,
}

/// What `model` describes: a trained model, or an imported network.
#[derive(Debug, Serialize)]
#[serde(untagged)]
enum ModelInfo {
    Trained(ModelSummary),
    Imported(NetworkSummary),
}

/// The size of an imported network.
#[derive(Debug, Serialize)]
struct NetworkSummary {
    kind: String,
    /// The `.nir` file it comes from.
    source: String,
    n_params: usize,
    weight_bytes: usize,
    file_bytes: Option<u64>,
    /// `name (size)` per population, in execution order.
    populations: Vec<String>,
}

impl NetworkSummary {
    fn of(file: &NetworkFile, file_bytes: Option<u64>) -> Self {
        Self {
            kind: file.kind.clone(),
            source: file.source.clone(),
            n_params: file.n_params(),
            weight_bytes: 4 * file.n_params(),
            file_bytes,
            populations: file
                .network
                .populations()
                .iter()
                .map(|p| format!("{} ({})", p.name, p.size))
                .collect(),
        }
    }
}

/// Runs `spikelane eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    super::check_input("model file", &args.model)?;
    super::check_input("windows file", &args.windows)?;
    for (flag, path) in [
        ("--predictions", &args.predictions),
        ("--alarm-plot", &args.alarm_plot),
    ] {
        if let Some(path) = path {
            crate::output::check_out(flag, path, &[&args.model, &args.windows])?;
        }
    }
    let loaded = load(&args.model)?;
    let windows = read_windows_csv(&args.windows)?;
    let subset = Subset::from(args.split);
    let file_bytes = std::fs::metadata(&args.model).ok().map(|m| m.len());
    let normalisation = match &loaded {
        Loaded::Model(file) => file.normalisation.clone(),
        Loaded::Network(_) => Normalisation::identity(),
    };
    let ds = super::select_split(&args.windows, &windows, &normalisation, subset)?;
    tracing::info!(
        "evaluating {} on {} windows",
        args.model.display(),
        ds.len()
    );
    let (kind, model_info, evaluation, engine) = match &loaded {
        Loaded::Model(file) => {
            let evaluation = match file.integer_model(&args.model)? {
                Some(mut q) => {
                    if args.engine_check {
                        bail!(
                            "--engine-check compares the trainer's float forward pass with the engine; {} is quantised and runs on the engine's integer mode only",
                            args.model.display()
                        );
                    }
                    let mut probs = vec![0f32; ds.len() * N_CLASSES];
                    q.predict_proba(&ds.x, &mut probs);
                    Evaluation {
                        metrics: Metrics::compute(&ds.y, &probs),
                        probs,
                    }
                }
                None => evaluate(&mut *file.model(&args.model)?, &ds),
            };
            let engine = if args.engine_check {
                let snn = file.snn(&args.model)?;
                Some(compare_with_engine(&snn, &ds)?)
            } else {
                None
            };
            let info = ModelInfo::Trained(file.summary(file_bytes));
            (file.kind.clone(), info, evaluation, engine)
        }
        Loaded::Network(file) => {
            if args.engine_check {
                bail!(
                    "--engine-check compares the trainer's forward pass with the engine; {} is an imported network, which runs on the engine only",
                    args.model.display()
                );
            }
            file.check_fits_windows(&args.model)?;
            let probs = predict(&file.network, &ds)?;
            let evaluation = Evaluation {
                metrics: Metrics::compute(&ds.y, &probs),
                probs,
            };
            let info = ModelInfo::Imported(NetworkSummary::of(file, file_bytes));
            (file.kind.clone(), info, evaluation, None)
        }
    };
    if let Some(path) = &args.predictions {
        write_predictions_csv(path, &windows, &ds, &evaluation.probs)
            .with_context(|| format!("writing predictions to {}", path.display()))?;
        tracing::info!("wrote {} predictions to {}", ds.len(), path.display());
    }
    let policy = match &loaded {
        Loaded::Model(file) => file.policy.as_ref(),
        Loaded::Network(_) => None,
    };
    let alarms = alarm_report(&args, &windows, &ds, &evaluation.probs, policy)?;
    if let (Some(path), Some(a)) = (&args.alarm_plot, &alarms) {
        let title = format!(
            "{}: anticipation against false alarms",
            args.model.display()
        );
        let svg = alarms::curve_svg(&title, &[(kind.clone(), &a.alarm_curve)])?;
        crate::plot::write_svg(path, &svg)?;
    }
    let summary = EvalSummary {
        model_file: args.model.display().to_string(),
        kind,
        windows_file: args.windows.display().to_string(),
        split: subset.name().to_string(),
        metrics: evaluation.metrics.context("no windows")?,
        model: model_info,
        engine,
        alarms,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary);
    }
    Ok(())
}

/// The alarm figures of the evaluated windows, from the lane changes of the windows'
/// sidecar; `None` (with a warning) without one, an error with `--alarm-plot`. The curve uses
/// the hysteresis and minimum duration of the model's policy when it has one.
fn alarm_report(
    args: &Args,
    windows: &[spikelane_datasets::Window],
    ds: &spikelane_models::Dataset,
    probs: &[f32],
    policy: Option<&Calibrated>,
) -> anyhow::Result<Option<AlarmReport>> {
    let sidecar = spikelane_datasets::extract::meta_path(&args.windows);
    let file = WindowsFile::open(&args.windows)?;
    let Some(record) = &file.record else {
        if args.alarm_plot.is_some() {
            bail!(
                "--alarm-plot needs the lane changes of {}, which does not exist",
                sidecar.display()
            );
        }
        tracing::warn!(
            "no sidecar {}: no alarm figures (alarm_curve, at_fa, auc_by_ttc)",
            sidecar.display()
        );
        return Ok(None);
    };
    let changes = LaneChanges::from_meta(&record.meta, &sidecar.display().to_string())?;
    let job = policy.map_or_else(AlarmJob::default, |c| AlarmJob {
        hysteresis: c.hysteresis,
        min_updates: c.policy.min_updates,
        ..AlarmJob::default()
    });
    Ok(Some(alarms::report(
        &job, &changes, windows, ds, probs, policy,
    )?))
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.4}"))
}

fn print_summary(s: &EvalSummary) {
    let m = &s.metrics;
    println!(
        "{} ({}) on {} [{}]: {} windows",
        s.model_file, s.kind, s.windows_file, s.split, m.n
    );
    println!(
        "accuracy {:.4}  balanced accuracy {:.4}  macro F1 {:.4}  macro AUC {}",
        m.accuracy,
        m.balanced_accuracy,
        m.macro_f1,
        fmt_opt(m.macro_auc)
    );
    println!("class   support  precision  recall  F1      AUC");
    for c in &m.per_class {
        println!(
            "{:<7} {:>7}  {:<9}  {:<6}  {:<6}  {}",
            c.label,
            c.support,
            fmt_opt(c.precision),
            fmt_opt(c.recall),
            fmt_opt(c.f1),
            fmt_opt(c.auc)
        );
    }
    println!("confusion (rows true keep/left/right, columns predicted):");
    for row in &m.confusion {
        println!("  {row:?}");
    }
    let bytes = |b: Option<u64>| b.map_or("?".into(), |b| b.to_string());
    match &s.model {
        ModelInfo::Trained(x) => println!(
            "model: {} parameters, {} bytes of weights, {} bytes on disk; trained {:.1} s, {} epochs, best {}",
            x.n_params,
            x.weight_bytes,
            bytes(x.file_bytes),
            x.training_seconds,
            x.epochs_run,
            x.epochs_to_converge
        ),
        ModelInfo::Imported(x) => println!(
            "network imported from {}: {} parameters, {} bytes of weights, {} bytes on disk; populations {}",
            x.source,
            x.n_params,
            x.weight_bytes,
            bytes(x.file_bytes),
            x.populations.join(", ")
        ),
    }
    if let Some(a) = &s.alarms {
        print_alarms(a);
    }
    if let Some(e) = &s.engine {
        println!(
            "engine: dense identical {}/{}, event identical spikes {}/{} ({} threshold ties, \
             {} unexplained), prediction mismatches dense {} event {}",
            e.dense_identical,
            e.windows,
            e.event_identical_spikes,
            e.windows,
            e.event_ties,
            e.event_unexplained,
            e.dense_prediction_mismatches,
            e.event_prediction_mismatches
        );
    }
}

fn print_alarms(a: &AlarmReport) {
    let opt = |v: Option<f64>, d: usize| v.map_or("-".into(), |v| format!("{v:.d$}"));
    println!("alarms (anticipated: ≥ 1 s before the crossing):");
    for p in &a.at_fa {
        println!(
            "  ≤ {} false alarms per vehicle-hour: {} anticipated, lead mean {} s, median {} s \
             (threshold {}, {} per vehicle-hour)",
            p.fa_per_hour,
            opt(p.anticipated_share, 3),
            opt(p.mean_lead_s, 2),
            opt(p.median_lead_s, 2),
            opt(p.threshold, 3),
            opt(p.achieved_fa_per_hour, 1)
        );
    }
    if let Some(p) = &a.policy {
        println!(
            "  the model's policy (on {:?}): {} of {} anticipated, {} false alarms per vehicle-hour",
            p.calibrated.policy.on,
            p.scored.anticipated,
            p.scored.lane_changes,
            opt(p.scored.fa_per_hour, 1)
        );
    }
    if let Some(rows) = &a.auc_by_ttc {
        let cells: Vec<String> = rows
            .iter()
            .map(|r| format!("{} {} (n {})", r.bin, opt(r.macro_auc, 4), r.n))
            .collect();
        println!("  macro AUC by time to crossing: {}", cells.join(", "));
    }
}
