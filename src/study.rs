//! The whole study in one call (what `spikelane run` does): data (the embedded synthetic highway
//! or the recordings given), windows, the SNN, ESN and LSTM trained by the same trainer on the
//! same windows, their test metrics on the natural distribution, and the figures.
//!
//! Every stage logs through `tracing`; every file is written atomically, so an interrupted run
//! leaves only complete files behind. Peak memory per model is the process's peak resident set
//! during that model's training: `VmHWM` is reset through `/proc/self/clear_refs` before each
//! model (Linux), so it includes the windows held in memory but not earlier models' peaks.

use crate::plot::{self, Bar, BarChart, LineChart, Series};
use crate::stream::summary::StreamSummary;
use anyhow::Context;
use serde::Serialize;
use spikelane_datasets::extract::{self, ExtractConfig, ExtractMeta, Extraction};
use spikelane_datasets::synth::{self, SynthConfig};
use spikelane_datasets::{Split, Window};
use spikelane_models::metrics::{RocCurve, class_roc};
use spikelane_models::model_file::{Provenance, SplitCounts, fnv1a64_hex};
use spikelane_models::trainer::{EpochRecord, StopReason, peak_rss_bytes};
use spikelane_models::{
    Balance, Classifier, Dataset, Esn, EsnConfig, Lstm, LstmConfig, Metrics, ModelFile,
    Normalisation, Snn, SnnConfig, TrainConfig, train,
};
use std::path::{Path, PathBuf};

/// Where the windows come from.
#[derive(Debug, Clone, Serialize)]
pub enum DataSource {
    /// The embedded synthetic highway, generated with this configuration.
    Synthetic(SynthConfig),
    /// Real recordings: format (`highd` or `ngsim`) and paths.
    Recordings {
        format: String,
        inputs: Vec<PathBuf>,
    },
}

/// Everything that decides the outcome of a study; recorded in `summary.json` so that the run
/// can be repeated.
#[derive(Debug, Clone, Serialize)]
pub struct StudyConfig {
    pub data: DataSource,
    pub extract: ExtractConfig,
    /// Trainer settings of the SNN and the ESN (its seed also seeds the weights).
    pub train: TrainConfig,
    /// Maximum epochs of the LSTM (the others use `train.epochs`).
    pub lstm_epochs: usize,
    pub snn: SnnConfig,
    pub esn: EsnConfig,
    pub lstm: LstmConfig,
    pub out: PathBuf,
}

/// Seconds per epoch: median, minimum, maximum.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EpochSeconds {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl EpochSeconds {
    /// Median, min and max of the epochs' wall-clock seconds; `None` without epochs.
    pub fn of(epochs: &[EpochRecord]) -> Option<EpochSeconds> {
        let mut s: Vec<f64> = epochs.iter().map(|e| e.seconds).collect();
        if s.is_empty() {
            return None;
        }
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            (s[n / 2 - 1] + s[n / 2]) / 2.0
        };
        Some(EpochSeconds {
            median,
            min: s[0],
            max: s[n - 1],
        })
    }
}

/// One model's training and test results.
#[derive(Debug, Clone, Serialize)]
pub struct ModelResult {
    pub kind: String,
    pub n_params: usize,
    /// Bytes of the parameters as f32.
    pub weight_bytes: usize,
    /// Peak resident memory of the process during this model's training (bytes).
    pub peak_training_rss_bytes: Option<u64>,
    pub training_seconds: f64,
    pub epoch_seconds: Option<EpochSeconds>,
    pub epochs_run: usize,
    /// The best epoch (its weights are the ones evaluated).
    pub epochs_to_converge: usize,
    pub stop: StopReason,
    /// Test metrics on the natural class distribution.
    pub test: Option<Metrics>,
    #[serde(skip)]
    pub epochs: Vec<EpochRecord>,
    #[serde(skip)]
    pub roc: Vec<Option<RocCurve>>,
}

/// Windows per class (keep, left, right) and lane changes per direction, per split.
#[derive(Debug, Clone, Serialize)]
pub struct DataSummary {
    pub windows: usize,
    pub lane_changes: usize,
    pub summary: extract::Summary,
    pub windows_csv: PathBuf,
}

/// What a study produced.
#[derive(Debug, Serialize)]
pub struct StudyResult {
    pub config: StudyConfig,
    pub data: DataSummary,
    pub models: Vec<ModelResult>,
    /// Figures written, relative to the output directory.
    pub figures: Vec<String>,
    /// The trained SNN's model file, relative to the output directory.
    pub snn_model: String,
    /// The trained SNN streamed over the recordings (windowed mode): throughput, latency,
    /// anticipation time and false alarms; `None` when no test vehicle changes lane.
    pub stream: Option<StreamResult>,
    /// The SNN run on the engine over the test split (direct encoding, every energy preset);
    /// its files are in `profile/`.
    pub profile: crate::commands::profile::ProfileOutput,
    pub seconds: f64,
}

/// Runs the study of `cfg`, writing windows and figures under `cfg.out`.
pub fn run_study(cfg: &StudyConfig) -> anyhow::Result<StudyResult> {
    let started = std::time::Instant::now();
    std::fs::create_dir_all(&cfg.out).with_context(|| format!("creating {}", cfg.out.display()))?;
    let (extraction, data, recordings) = prepare_data(cfg)?;
    let windows = &extraction.windows;
    let norm = Normalisation::fit(windows.iter().filter(|w| w.split == Split::Train))
        .context("no window in split train")?;
    let sets = Sets::new(windows, &norm);
    anyhow::ensure!(!sets.val.is_empty(), "no window in split val");

    let mut models = Vec::new();
    let mut snn = Snn::new(cfg.snn, cfg.train.seed);
    let snn_result = fit("snn", &mut snn, &sets, &cfg.train)?;
    let snn_model = "snn.ron".to_string();
    save_snn(
        cfg,
        &snn,
        &norm,
        &snn_result,
        &data,
        windows,
        &cfg.out.join(&snn_model),
    )?;
    models.push(snn_result);

    let mut esn = Esn::new(&cfg.esn).context("building the ESN")?;
    esn.cache_states(&sets.train.x);
    esn.cache_states(&sets.val.x);
    models.push(fit("esn", &mut esn, &sets, &cfg.train)?);

    let mut lstm: Lstm = Lstm::new(&cfg.lstm).context("building the LSTM")?;
    let lstm_train = TrainConfig {
        epochs: cfg.lstm_epochs,
        ..cfg.train
    };
    models.push(fit("lstm", &mut lstm, &sets, &lstm_train)?);

    let mut figures = write_figures(&cfg.out, &models)?;
    let profile = profile_snn(cfg, &cfg.out.join(&snn_model), &data.windows_csv)?;
    figures.extend(
        crate::profile::figures::render(&profile.report)?
            .into_iter()
            .map(|(stem, _)| format!("profile/{stem}.svg")),
    );
    let stream = match sample_vehicle(&extraction) {
        Some(vehicle) => {
            let scored = write_test_vehicles(&cfg.out, &extraction)?;
            Some(stream_snn(
                cfg,
                &recordings,
                &cfg.out.join(&snn_model),
                &vehicle,
                &scored,
            )?)
        }
        None => None,
    };
    if let Some(s) = &stream {
        figures.push(s.figure.clone());
    }
    Ok(StudyResult {
        config: cfg.clone(),
        stream,
        data,
        models,
        figures,
        snn_model,
        profile,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The normalised train, val and test sets.
struct Sets {
    train: Dataset,
    val: Dataset,
    test: Dataset,
}

impl Sets {
    fn new(windows: &[Window], norm: &Normalisation) -> Sets {
        Sets {
            train: Dataset::from_windows(windows, Split::Train, norm),
            val: Dataset::from_windows(windows, Split::Val, norm),
            test: Dataset::from_windows(windows, Split::Test, norm),
        }
    }
}

/// Recordings as the readers take them: format and paths.
struct Recordings {
    format: String,
    inputs: Vec<PathBuf>,
}

/// Generates (or reads) the recordings and extracts the windows, written to `out/windows.csv`.
fn prepare_data(cfg: &StudyConfig) -> anyhow::Result<(Extraction, DataSummary, Recordings)> {
    let (format, inputs) = match &cfg.data {
        DataSource::Synthetic(synth_cfg) => {
            let dir = cfg.out.join("data");
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            tracing::info!(
                "generating the synthetic highway ({} recording(s) of {} min, seed {})",
                synth_cfg.recordings,
                synth_cfg.minutes,
                synth_cfg.seed
            );
            for rec in synth::generate(synth_cfg)? {
                synth::write_highd(&dir, &rec)
                    .with_context(|| format!("writing recording {:02}", rec.meta.id))?;
            }
            ("highd".to_string(), vec![dir])
        }
        DataSource::Recordings { format, inputs } => (format.clone(), inputs.clone()),
    };
    let x = crate::commands::extract::extract_with_progress(&format, &inputs, &cfg.extract)?;
    let csv = cfg.out.join("windows.csv");
    let meta = ExtractMeta::new(&format, &inputs, &cfg.extract, &x);
    extract::write_outputs(&csv, &x, &meta).map_err(|e| anyhow::anyhow!("{e}"))?;
    tracing::info!(
        "{} windows, {} lane changes -> {}",
        x.windows.len(),
        x.lane_changes.len(),
        csv.display()
    );
    let data = DataSummary {
        windows: x.windows.len(),
        lane_changes: x.lane_changes.len(),
        summary: x.summary(),
        windows_csv: csv,
    };
    Ok((x, data, Recordings { format, inputs }))
}

/// Writes the trained SNN's model file (so that `spikelane eval`, `profile` and `stream` can
/// use it), with the study's provenance.
fn save_snn(
    cfg: &StudyConfig,
    snn: &Snn,
    norm: &Normalisation,
    result: &ModelResult,
    data: &DataSummary,
    windows: &[Window],
    path: &Path,
) -> anyhow::Result<()> {
    let mut split_counts = SplitCounts::default();
    for w in windows {
        let row = match w.split {
            Split::Train => &mut split_counts.train,
            Split::Val => &mut split_counts.val,
            Split::Test => &mut split_counts.test,
        };
        row[w.label.index()] += 1;
    }
    let provenance = Provenance {
        created_by: format!("spikelane {} run", env!("CARGO_PKG_VERSION")),
        windows_file: data.windows_csv.display().to_string(),
        windows_rows: windows.len(),
        windows_fnv1a64: fnv1a64_hex(
            &std::fs::read(&data.windows_csv)
                .with_context(|| format!("reading {}", data.windows_csv.display()))?,
        ),
        split_counts,
        init_seed: cfg.train.seed,
        train: cfg.train,
        epochs: result.epochs.clone(),
        best_epoch: result.epochs_to_converge,
        stop: result.stop.clone(),
        training_seconds: result.training_seconds,
        peak_rss_bytes: result.peak_training_rss_bytes,
        extract_meta: None,
    };
    let step = cfg.extract.window.step_s as f32;
    ModelFile::new(snn, norm.clone(), step, provenance).save(path)?;
    Ok(())
}

/// `spikelane profile` of the trained SNN on the test windows, written to `out/profile/`.
fn profile_snn(
    cfg: &StudyConfig,
    model: &Path,
    windows_csv: &Path,
) -> anyhow::Result<crate::commands::profile::ProfileOutput> {
    use clap::Parser;
    /// The profile's own flags, so that the study profiles exactly as the command does.
    #[derive(Parser)]
    struct ProfileCli {
        #[command(flatten)]
        args: crate::commands::profile::Args,
    }
    let dir = cfg.out.join("profile");
    let cli = ProfileCli::try_parse_from([
        "profile".as_ref(),
        "--model".as_ref(),
        model.as_os_str(),
        "--windows".as_ref(),
        windows_csv.as_os_str(),
    ])?;
    tracing::info!("profiling the SNN on the engine (event-driven and dense)");
    let output = crate::commands::profile::profile(&cli.args)?;
    crate::commands::profile::write_outputs(&dir, &output)?;
    Ok(output)
}

/// A streamed sample case and the summary of the whole stream.
#[derive(Debug, Serialize)]
pub struct StreamResult {
    /// The plotted vehicle (a test-split vehicle with a lane change).
    pub vehicle: String,
    /// Its probability curves, relative to the output directory.
    pub figure: String,
    pub summary: StreamSummary,
}

/// The first test-split vehicle that changes lane (the sample case of the report).
fn sample_vehicle(x: &Extraction) -> Option<String> {
    x.lane_changes
        .iter()
        .find(|c| c.split == Some(Split::Test))
        .map(|c| c.vehicle.clone())
}

/// Writes `out/test_vehicles.csv`, the `source,vehicle` pairs of the test split's windows (the
/// vehicles held out from training), and returns its path.
fn write_test_vehicles(out: &Path, x: &Extraction) -> anyhow::Result<PathBuf> {
    let mut pairs: Vec<(&str, &str)> = x
        .windows
        .iter()
        .filter(|w| w.split == Split::Test)
        .map(|w| (w.source.as_str(), w.vehicle.as_str()))
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(["source", "vehicle"])?;
    for (source, vehicle) in pairs {
        csv.write_record([source, vehicle])?;
    }
    let path = out.join("test_vehicles.csv");
    crate::output::write_text(&path, &String::from_utf8(csv.into_inner()?)?)?;
    Ok(path)
}

/// `spikelane stream` of the trained SNN over the recordings, plotting `vehicle` and scoring
/// the vehicles listed in `scored` (the test split's); the updates go to `out/stream.jsonl`.
fn stream_snn(
    cfg: &StudyConfig,
    recordings: &Recordings,
    model: &Path,
    vehicle: &str,
    scored: &Path,
) -> anyhow::Result<StreamResult> {
    use clap::Parser;
    /// The stream's own flags, so that the study streams exactly as the command does.
    #[derive(Parser)]
    struct StreamCli {
        #[command(flatten)]
        args: crate::commands::stream::Args,
    }
    let figure = format!("sample_{vehicle}.svg");
    let mut argv: Vec<std::ffi::OsString> = vec![
        "stream".into(),
        "--model".into(),
        model.into(),
        "--format".into(),
        recordings.format.clone().into(),
        "--out".into(),
        cfg.out.join("stream.jsonl").into(),
        "--plot".into(),
        vehicle.into(),
        "--plot-out".into(),
        cfg.out.join(&figure).into(),
        "--score-vehicles".into(),
        scored.into(),
        "--input".into(),
    ];
    argv.extend(recordings.inputs.iter().map(|p| p.clone().into_os_string()));
    let cli = StreamCli::try_parse_from(argv)?;
    tracing::info!("streaming the recordings through the SNN (sample vehicle {vehicle})");
    let summary = crate::commands::stream::stream(&cli.args)?;
    Ok(StreamResult {
        vehicle: vehicle.to_string(),
        figure,
        summary,
    })
}

/// Resets the process's peak resident set (`VmHWM`) so that the next reading is the peak
/// from now on; a no-op where `/proc/self/clear_refs` is not writable.
fn reset_peak_rss() {
    if std::fs::write("/proc/self/clear_refs", "5").is_err() {
        tracing::debug!("cannot reset VmHWM: peak memory includes earlier stages");
    }
}

/// Trains `model` with `config`, then evaluates it on the test split.
fn fit<C: Classifier>(
    kind: &str,
    model: &mut C,
    sets: &Sets,
    config: &TrainConfig,
) -> anyhow::Result<ModelResult> {
    tracing::info!(
        "training {kind} ({} parameters) on {} windows, at most {} epochs",
        model.n_params(),
        sets.train.len(),
        config.epochs
    );
    reset_peak_rss();
    let bar = crate::progress::bar(config.epochs as u64, kind);
    let report = train(model, &sets.train, &sets.val, config, |e| {
        bar.inc(1);
        bar.set_message(format!("{kind} val {:.4}", e.val_loss));
        tracing::debug!(
            "{kind} epoch {}: train {:.5}, val {:.5}, {:.3} s",
            e.epoch,
            e.train_loss,
            e.val_loss,
            e.seconds
        );
    })
    .with_context(|| format!("training {kind}"))?;
    bar.finish_and_clear();
    let peak = peak_rss_bytes();
    let mut probs = vec![0f32; sets.test.len() * 3];
    model.predict_proba(&sets.test.x, &mut probs);
    let test = Metrics::compute(&sets.test.y, &probs);
    let roc = (0..3).map(|c| class_roc(&sets.test.y, &probs, c)).collect();
    tracing::info!(
        "{kind}: {} epochs ({:.1} s), test accuracy {}",
        report.epochs.len(),
        report.seconds,
        test.as_ref()
            .map_or("-".into(), |m| format!("{:.4}", m.accuracy))
    );
    Ok(ModelResult {
        kind: kind.to_string(),
        n_params: model.n_params(),
        weight_bytes: 4 * model.n_params(),
        peak_training_rss_bytes: peak,
        training_seconds: report.seconds,
        epoch_seconds: EpochSeconds::of(&report.epochs),
        epochs_run: report.epochs.len(),
        epochs_to_converge: report.best_epoch,
        stop: report.stop,
        test,
        epochs: report.epochs,
        roc,
    })
}

/// Loss curves, ROC curves and seconds per epoch, as SVG files in `out`.
fn write_figures(out: &Path, models: &[ModelResult]) -> anyhow::Result<Vec<String>> {
    let mut written = Vec::new();
    let mut save = |name: &str, svg: String| -> anyhow::Result<()> {
        plot::write_svg(&out.join(name), &svg)?;
        written.push(name.to_string());
        Ok(())
    };
    let loss = LineChart {
        title: "Training and validation loss".into(),
        x_label: "epoch".into(),
        y_label: "NLL".into(),
        series: models
            .iter()
            .flat_map(|m| {
                let pts = |f: fn(&EpochRecord) -> f64| {
                    m.epochs.iter().map(|e| (e.epoch as f64, f(e))).collect()
                };
                [
                    Series {
                        name: format!("{} train", m.kind),
                        points: pts(|e| e.train_loss),
                    },
                    Series {
                        name: format!("{} val", m.kind),
                        points: pts(|e| e.val_loss),
                    },
                ]
            })
            .collect(),
        ..Default::default()
    };
    save("loss.svg", plot::render_line_chart(&loss)?)?;
    for m in models {
        let roc = LineChart {
            title: format!("{}: one-vs-rest ROC on the test split", m.kind),
            x_label: "false positive rate".into(),
            y_label: "true positive rate".into(),
            series: m
                .roc
                .iter()
                .zip(spikelane_datasets::Label::NAMES)
                .filter_map(|(r, name)| {
                    r.as_ref().map(|r| Series {
                        name: format!("{name} (AUC {:.3})", r.auc()),
                        points: r.fpr.iter().copied().zip(r.tpr.iter().copied()).collect(),
                    })
                })
                .collect(),
            y_range: Some((0.0, 1.0)),
            ..Default::default()
        };
        save(
            &format!("roc_{}.svg", m.kind),
            plot::render_line_chart(&roc)?,
        )?;
    }
    let times = BarChart {
        title: "Training seconds per epoch (median, min-max)".into(),
        y_label: "seconds".into(),
        bars: models
            .iter()
            .filter_map(|m| {
                m.epoch_seconds.map(|s| Bar {
                    label: m.kind.clone(),
                    value: s.median,
                    range: Some((s.min, s.max)),
                })
            })
            .collect(),
        log_y: true,
    };
    save("epoch_seconds.svg", plot::render_bar_chart(&times)?)?;
    Ok(written)
}

/// The balance of the study's training runs by name, for the command line.
pub fn parse_balance(name: &str) -> anyhow::Result<Balance> {
    match name {
        "none" => Ok(Balance::None),
        "undersample" => Ok(Balance::Undersample),
        "weights" => Ok(Balance::Weights),
        other => anyhow::bail!("unknown balance `{other}` (none, undersample, weights)"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn epoch(seconds: f64) -> EpochRecord {
        EpochRecord {
            epoch: 1,
            train_loss: 0.0,
            val_loss: 0.0,
            val_accuracy: 0.0,
            seconds,
        }
    }

    #[test]
    fn epoch_seconds_median_min_max() {
        let odd: Vec<_> = [3.0, 1.0, 2.0].map(epoch).into();
        let s = EpochSeconds::of(&odd).unwrap();
        assert_eq!((s.median, s.min, s.max), (2.0, 1.0, 3.0));
        let even: Vec<_> = [4.0, 1.0, 2.0, 3.0].map(epoch).into();
        assert_eq!(EpochSeconds::of(&even).unwrap().median, 2.5);
        assert!(EpochSeconds::of(&[]).is_none());
    }
}
