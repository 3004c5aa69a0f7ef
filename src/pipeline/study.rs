//! The whole study in one call (what `spikelane run` does), every stage chained in memory:
//! data (the embedded synthetic highway or the recordings given), windows, the SNN, ESN and
//! LSTM trained by the same trainer on the same windows, their test metrics on the natural
//! distribution, the SNN profiled on the engine and streamed over the recordings, and the
//! figures.
//!
//! Every stage logs through `tracing`; every file is written atomically into a directory that
//! replaces the output directory whole once the run completes ([`crate::output::RunDir`]).
//! The files are outputs: the trained SNN goes to the profile and the stream in memory, and
//! the profile's figures are drawn once.

use super::alarms::{self, AlarmJob, AlarmReport, LaneChanges};
use super::evaluate::evaluate;
use super::extract::{self, ExtractJob, WindowsFile};
use super::profile::{self, EncoderSpec, ProfileJob, ProfileOutput};
use super::quantise;
use super::stream::{self, StreamJob, StreamModel, StreamSource};
use super::train::{self, ModelSpec, Splits, TrainJob, Trained};
use super::{Format, Recordings, sample_case, synth};
use crate::plot::{self, Bar, BarChart, LineChart, Series};
use crate::profile::front::{FrontPoint, PresetFront};
use crate::profile::report::ReportMeta;
use crate::stream::signal::Stop;
use crate::stream::sink::LiveOut;
use crate::stream::summary::StreamSummary;
use anyhow::Context;
use serde::Serialize;
use spikelane_datasets::extract::{self as datasets_extract, ExtractConfig, Extraction};
use spikelane_datasets::synth::SynthConfig;
use spikelane_datasets::{Split, replay};
use spikelane_engine::EnergyPreset;
use spikelane_models::alarm::{CurvePoint, Target};
use spikelane_models::metrics::RocCurve;
use spikelane_models::model_file::{Sparsity, fnv1a64_hex};
use spikelane_models::quantise::{DEFAULT_FRAC_BITS, DEFAULT_INPUT_RANGE};
use spikelane_models::trainer::{EpochRecord, StopReason};
use spikelane_models::{EsnConfig, LstmConfig, Metrics, ModelFile, SnnConfig, TrainConfig};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Where the windows come from.
#[derive(Debug, Clone, Serialize)]
pub enum DataSource {
    /// The embedded synthetic highway, generated with this configuration.
    Synthetic(SynthConfig),
    /// Real recordings.
    Recordings(Recordings),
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
    /// The sparse-trained SNN of the accuracy–energy front (its `train_delta` is also the
    /// send-on-delta threshold it is profiled with).
    pub sparse: Sparsity,
    pub esn: EsnConfig,
    pub lstm: LstmConfig,
    pub out: PathBuf,
    /// How alarms are decided and scored ([`super::alarms`]).
    pub alarms: AlarmJob,
    /// Every model's policy is calibrated on the validation split to at most this many false
    /// alarms per vehicle-hour; the SNN's is stored in `snn.ron` and streamed.
    pub target_fa: f64,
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
    /// Its alarm figures on the test split, with its policy calibrated on val.
    pub alarms: Option<AlarmReport>,
    #[serde(skip)]
    pub epochs: Vec<EpochRecord>,
    /// Its probabilities on the test split (`[i * 3 + c]`), for the sample-case figures.
    #[serde(skip)]
    pub test_probs: Vec<f32>,
    #[serde(skip)]
    pub roc: Vec<Option<RocCurve>>,
}

/// Windows per class (keep, left, right) and lane changes per direction, per split.
#[derive(Debug, Clone, Serialize)]
pub struct DataSummary {
    pub windows: usize,
    pub lane_changes: usize,
    pub summary: datasets_extract::Summary,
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
    pub profile: ProfileOutput,
    /// Per energy preset, accuracy against pJ per window of every compared model
    /// ([`crate::profile::front`]; figures `front-<preset>.svg`).
    pub front: Vec<PresetFront>,
    /// The paper's sample-case figures: one left and one right change of the test split.
    pub sample_cases: Vec<SampleCaseFigure>,
    pub seconds: f64,
}

/// A sample-case figure ([`super::sample_case`]).
#[derive(Debug, Serialize)]
pub struct SampleCaseFigure {
    pub direction: spikelane_datasets::Label,
    pub source: String,
    pub vehicle: String,
    /// Relative to the output directory.
    pub figure: String,
}

/// Draws the sample case of the first left and the first right lane change of the test split
/// that can be drawn (its vehicle's positions known), `sample_case_{left,right}.svg`.
fn draw_sample_cases(
    cfg: &StudyConfig,
    work: &Path,
    recordings: &Recordings,
    x: &Extraction,
    splits: &Splits,
    models: &[ModelResult],
) -> anyhow::Result<Vec<SampleCaseFigure>> {
    let trajectories: Vec<spikelane_datasets::track::Trajectory> = match recordings.format {
        Format::Highd => replay::highd_trajectories(&recordings.inputs)?
            .into_iter()
            .flatten()
            .collect(),
        Format::Ngsim => {
            let mut all = Vec::new();
            for path in &recordings.inputs {
                all.extend(replay::ngsim_trajectories(path, &cfg.extract)?);
            }
            all
        }
    };
    let probs: Vec<(String, &[f32])> = models
        .iter()
        .map(|m| (m.kind.clone(), m.test_probs.as_slice()))
        .collect();
    let mut out = Vec::new();
    for direction in [
        spikelane_datasets::Label::Left,
        spikelane_datasets::Label::Right,
    ] {
        let case = x
            .lane_changes
            .iter()
            .filter(|c| c.split == Some(Split::Test) && c.direction == direction)
            .find_map(|c| {
                let horizon = cfg.extract.window.horizon_s;
                let case = sample_case::build(
                    c,
                    horizon,
                    &x.windows,
                    &splits.test,
                    &probs,
                    &trajectories,
                )?;
                (case.curves.iter().any(|(_, p)| !p.is_empty())).then_some(case)
            });
        let Some(case) = case else {
            tracing::warn!(
                "no {} lane change of the test split to draw",
                direction.name()
            );
            continue;
        };
        let figure = format!("sample_case_{}.svg", direction.name());
        plot::write_svg(&work.join(&figure), &sample_case::render(&case)?)?;
        out.push(SampleCaseFigure {
            direction,
            source: case.source,
            vehicle: case.vehicle,
            figure,
        });
    }
    Ok(out)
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

/// Runs the study of `cfg`, writing windows, models, figures, the profile and the stream into
/// `work` (the directory that becomes `cfg.out` once the run completes, see
/// [`crate::output::RunDir`]); every path the results record is under `cfg.out`.
pub fn run_study(cfg: &StudyConfig, work: &Path) -> anyhow::Result<StudyResult> {
    let started = std::time::Instant::now();
    let recorded = |p: &Path| {
        p.strip_prefix(work)
            .map_or_else(|_| p.to_path_buf(), |r| cfg.out.join(r))
    };
    let recordings = match &cfg.data {
        DataSource::Synthetic(synth_cfg) => {
            let dir = work.join("data");
            synth::synthesize(synth_cfg, &dir)?;
            Recordings {
                format: Format::Highd,
                inputs: vec![dir],
            }
        }
        DataSource::Recordings(r) => r.clone(),
    };
    let mut extracted = extract::extract(&ExtractJob {
        recordings: recordings.clone(),
        config: cfg.extract.clone(),
    })?;
    extracted.meta.inputs = recordings
        .inputs
        .iter()
        .map(|p| recorded(p).display().to_string())
        .collect();
    let csv = work.join("windows.csv");
    let record = extract::write(&csv, &extracted)?;
    let windows_file = WindowsFile {
        path: recorded(&csv),
        ..WindowsFile::new(&csv, Some(record))?
    };
    let x = &extracted.extraction;
    tracing::info!(
        "{} windows, {} lane changes -> {}",
        x.windows.len(),
        x.lane_changes.len(),
        csv.display()
    );
    let splits = Splits::new(&x.windows)?;

    let snn_job = TrainJob {
        model: ModelSpec::Snn(cfg.snn),
        train: cfg.train,
        sparsity: Sparsity::default(),
    };
    let mut snn = train::train(&snn_job, &splits)?;
    let snn_model = "snn.ron".to_string();
    let snn_path = work.join(&snn_model);
    let step_s = windows_file.step_s(None)?;
    let changes = LaneChanges::from_extraction(x, &extracted.meta);
    let scoring = Scoring {
        job: &cfg.alarms,
        changes: &changes,
        windows: &x.windows,
        target: Target::FaPerHour(cfg.target_fa),
    };
    let mut models = vec![test_result(&mut snn, &splits, &scoring)?];
    let snn_policy = models[0]
        .alarms
        .as_ref()
        .and_then(|a| a.policy.as_ref())
        .map(|p| p.calibrated.clone());
    let mut snn_file = snn.model_file(
        &snn_job,
        &splits.norm,
        step_s,
        &x.windows,
        &windows_file,
        "run",
    );
    snn_file.policy = snn_policy.clone();
    snn_file.save(&snn_path)?;
    for job in [
        TrainJob {
            model: ModelSpec::Esn {
                config: cfg.esn.clone(),
                ridge: false,
            },
            train: cfg.train,
            sparsity: Sparsity::default(),
        },
        TrainJob {
            model: ModelSpec::Lstm(cfg.lstm.clone()),
            train: TrainConfig {
                epochs: cfg.lstm_epochs,
                ..cfg.train
            },
            sparsity: Sparsity::default(),
        },
    ] {
        models.push(test_result(
            &mut train::train(&job, &splits)?,
            &splits,
            &scoring,
        )?);
    }
    let snn = snn.model.snn().context("the SNN job trains an SNN")?;

    let mut figures = write_figures(work, &models)?;
    let curves: Vec<(String, &[CurvePoint])> = models
        .iter()
        .filter_map(|m| Some((m.kind.clone(), m.alarms.as_ref()?.alarm_curve.as_slice())))
        .collect();
    let title = "Anticipation (≥ 1 s) against false alarms, test split";
    plot::write_svg(
        &work.join("alarm_curve.svg"),
        &alarms::curve_svg(title, &curves)?,
    )?;
    figures.push("alarm_curve.svg".into());
    let network = snn
        .to_network()
        .context("the trained SNN cannot run on the engine")?;
    let profile = profile::profile(
        &ProfileJob {
            encoder: EncoderSpec::Direct,
            presets: EnergyPreset::builtins(),
            sweep: None,
            per_window: false,
        },
        profile::ProfileInputs {
            network: &network,
            windows: &splits.test,
            meta: &ReportMeta {
                model_file: recorded(&snn_path).display().to_string(),
                windows_file: windows_file.path.display().to_string(),
                split: Split::Test.name().into(),
            },
            integer: None,
        },
    )?;
    figures.extend(
        profile::write(&work.join("profile"), &profile)?
            .into_iter()
            .map(|name| format!("profile/{name}")),
    );
    let front = accuracy_energy_front(
        cfg,
        &Compared {
            snn_path: &snn_path,
            snn_file: &snn_file,
            windows: &x.windows,
            windows_file: &windows_file,
            step_s,
            models: &models,
            profile: &profile,
        },
        &splits,
        work,
    )?;
    for f in &front {
        let name = format!("front-{}.svg", f.preset);
        plot::write_svg(&work.join(&name), &f.figure()?)?;
        figures.push(name);
    }
    let model = StreamModel {
        network: &network,
        norm: &splits.norm,
        step_s,
        integer: None,
        policy: snn_policy.as_ref(),
    };
    let stream = match sample_vehicle(x) {
        Some(vehicle) => Some(stream_snn(cfg, work, &recordings, model, x, vehicle)?),
        None => None,
    };
    if let Some(s) = &stream {
        figures.push(s.figure.clone());
    }
    let sample_cases = draw_sample_cases(cfg, work, &recordings, x, &splits, &models)?;
    figures.extend(sample_cases.iter().map(|c| c.figure.clone()));
    Ok(StudyResult {
        config: cfg.clone(),
        stream,
        sample_cases,
        data: DataSummary {
            windows: x.windows.len(),
            lane_changes: x.lane_changes.len(),
            summary: x.summary(),
            windows_csv: windows_file.path.clone(),
        },
        models,
        figures,
        snn_model,
        profile,
        front,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// What the front compares against: the paper's SNN (trained, saved, profiled) and the
/// baselines' results.
struct Compared<'a> {
    snn_path: &'a Path,
    /// The paper's SNN's model file, as saved at `snn_path`.
    snn_file: &'a ModelFile,
    /// The windows the models were trained on, their file and step (the provenance).
    windows: &'a [spikelane_datasets::Window],
    windows_file: &'a WindowsFile,
    step_s: f64,
    models: &'a [ModelResult],
    profile: &'a ProfileOutput,
}

/// The accuracy–energy front (issue 17): besides the paper's SNN, its ESN and LSTM, trains
/// the sparse SNN of `cfg.sparse` (saved as `snn-sparse.ron`, profiled under send-on-delta
/// with its `train_delta`) and quantises the SNN to 8 bits (`snn-q8.ron`, profiled in fixed
/// point); energies are compute + data movement per window on the test split.
fn accuracy_energy_front(
    cfg: &StudyConfig,
    c: &Compared,
    splits: &Splits,
    work: &Path,
) -> anyhow::Result<Vec<PresetFront>> {
    let presets = EnergyPreset::builtins();
    let profile_of = |network: &spikelane_engine::Network,
                      encoder: EncoderSpec,
                      integer,
                      name: &str|
     -> anyhow::Result<ProfileOutput> {
        profile::profile(
            &ProfileJob {
                encoder,
                presets: presets.clone(),
                sweep: None,
                per_window: false,
            },
            profile::ProfileInputs {
                network,
                windows: &splits.test,
                meta: &ReportMeta {
                    model_file: name.into(),
                    windows_file: "windows.csv".into(),
                    split: Split::Test.name().into(),
                },
                integer,
            },
        )
    };
    // The sparse-trained SNN, evaluated on what it runs on: the held signal of its encoder.
    let sparse_job = TrainJob {
        model: ModelSpec::Snn(cfg.snn),
        train: cfg.train,
        sparsity: cfg.sparse,
    };
    let mut sparse = train::train(&sparse_job, splits)?;
    let sparse_snn = sparse
        .model
        .snn()
        .context("an SNN job trains an SNN")?
        .clone();
    let (encoder, test) = match cfg.sparse.train_delta {
        Some(d) => (EncoderSpec::Delta(d), train::held_dataset(&splits.test, d)?),
        None => (EncoderSpec::Direct, splits.test.clone()),
    };
    let sparse_metrics = evaluate(sparse.model.storable_mut(), &test).metrics;
    let sparse_profile = profile_of(&sparse_snn.to_network()?, encoder, None, "snn-sparse.ron")?;
    sparse
        .model_file(
            &sparse_job,
            &splits.norm,
            c.step_s,
            c.windows,
            c.windows_file,
            "run",
        )
        .save(&work.join("snn-sparse.ron"))?;
    // The 8-bit SNN (the source named by the hash of the saved file's bytes).
    let hash = fnv1a64_hex(c.snn_file.to_ron().as_bytes());
    let q_file = quantise::quantise_file(
        c.snn_file,
        c.snn_path,
        &hash,
        quantise::QuantiseJob {
            bits: 8,
            frac_bits: DEFAULT_FRAC_BITS,
            input_range: DEFAULT_INPUT_RANGE,
        },
    )?;
    q_file.save(&work.join("snn-q8.ron"))?;
    let mut q = q_file
        .integer_model(c.snn_path)?
        .context("a quantised file runs in fixed point")?;
    let mut probs = vec![0f32; splits.test.len() * spikelane_datasets::N_CLASSES];
    q.predict_proba(&splits.test.x, &mut probs);
    let q_metrics = Metrics::compute(&splits.test.y, &probs);
    let q_snn = q_file.snn(c.snn_path)?;
    let q_mode = q_file.quantisation.as_ref().map(|r| r.mode());
    let q_profile = profile_of(
        &q_snn.to_network()?,
        EncoderSpec::Direct,
        q_mode,
        "snn-q8.ron",
    )?;

    let metrics =
        |m: Option<&Metrics>| (m.map(|m| m.balanced_accuracy), m.and_then(|m| m.macro_auc));
    let test_of = |kind: &str| {
        c.models
            .iter()
            .find(|m| m.kind == kind)
            .and_then(|m| m.test.as_ref())
    };
    let baseline = |model: &str| c.profile.report.baselines.iter().find(|b| b.model == model);
    let sparse_name = format!(
        "SNN sparse-trained (λ = {}, δ = {})",
        cfg.sparse.spike_penalty,
        cfg.sparse
            .train_delta
            .map_or("direct".into(), |d| d.to_string())
    );
    Ok(presets
        .iter()
        .enumerate()
        .map(|(i, preset)| {
            let event = |p: &ProfileOutput| p.report.energy[i].deployment.event.total_pj;
            let d = &c.profile.report.energy[i].deployment;
            let point = |model: &str, (acc, auc): (Option<f64>, Option<f64>), pj: f64| FrontPoint {
                model: model.into(),
                balanced_accuracy: acc,
                macro_auc: auc,
                pj_per_window: pj,
                pareto: false,
            };
            let mut points = vec![
                point(
                    "SNN (paper, direct)",
                    metrics(test_of("snn")),
                    event(c.profile),
                ),
                point(
                    &sparse_name,
                    metrics(sparse_metrics.as_ref()),
                    event(&sparse_profile),
                ),
                point("SNN int8", metrics(q_metrics.as_ref()), event(&q_profile)),
                point(
                    "ANN-equivalent fp32 (45 nm)",
                    (None, None),
                    d.ann_fp32.total_pj,
                ),
                point(
                    "ANN-equivalent int8 (45 nm)",
                    (None, None),
                    d.ann_int8.total_pj,
                ),
            ];
            for (kind, name) in [("esn", "ESN"), ("lstm", "LSTM")] {
                if let Some(b) = baseline(kind) {
                    points.push(point(name, metrics(test_of(kind)), b.energy_pj(preset)));
                }
            }
            PresetFront::new(&preset.name, points)
        })
        .collect())
}

/// What alarm scoring needs: the job, the lane changes, the windows and the calibration target.
struct Scoring<'a> {
    job: &'a AlarmJob,
    changes: &'a LaneChanges,
    windows: &'a [spikelane_datasets::Window],
    target: Target,
}

/// `trained`'s training figures, its metrics on the test split, and its alarm figures there
/// with its policy calibrated on the validation split.
fn test_result(
    trained: &mut Trained,
    splits: &Splits,
    scoring: &Scoring<'_>,
) -> anyhow::Result<ModelResult> {
    let model = trained.model.storable_mut();
    let n_params = model.n_params();
    let eval = evaluate(model, &splits.test);
    let val = evaluate(model, &splits.val);
    let Scoring {
        job,
        changes,
        windows,
        target,
    } = *scoring;
    let policy = alarms::calibrate(job, changes, windows, &splits.val, &val.probs, target)?;
    let alarms = (!splits.test.is_empty())
        .then(|| {
            alarms::report(
                job,
                changes,
                windows,
                &splits.test,
                &eval.probs,
                Some(&policy),
            )
        })
        .transpose()?;
    let report = &trained.report;
    tracing::info!(
        "{}: test accuracy {}",
        trained.kind,
        eval.metrics
            .as_ref()
            .map_or("-".into(), |m| format!("{:.4}", m.accuracy))
    );
    Ok(ModelResult {
        kind: trained.kind.to_string(),
        n_params,
        weight_bytes: 4 * n_params,
        peak_training_rss_bytes: trained.peak_rss_bytes,
        training_seconds: report.seconds,
        epoch_seconds: EpochSeconds::of(&report.epochs),
        epochs_run: report.epochs.len(),
        epochs_to_converge: report.best_epoch,
        stop: report.stop.clone(),
        roc: eval.roc(&splits.test),
        test: eval.metrics,
        test_probs: eval.probs,
        alarms,
        epochs: report.epochs.clone(),
    })
}

/// The first test-split vehicle that changes lane (the sample case of the report).
fn sample_vehicle(x: &Extraction) -> Option<String> {
    x.lane_changes
        .iter()
        .find(|c| c.split == Some(Split::Test))
        .map(|c| c.vehicle.clone())
}

/// The `source,vehicle` pairs of the test split's windows (the vehicles held out from
/// training), sorted.
fn test_vehicles(x: &Extraction) -> Vec<(String, String)> {
    let mut pairs: Vec<(String, String)> = x
        .windows
        .iter()
        .filter(|w| w.split == Split::Test)
        .map(|w| (w.source.clone(), w.vehicle.clone()))
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// Streams the recordings through the trained SNN (windowed mode, the stream command's
/// defaults), plotting `vehicle` and scoring the test split's vehicles, which it also lists in
/// `work/test_vehicles.csv`; the updates go to `work/stream.jsonl`.
fn stream_snn(
    cfg: &StudyConfig,
    work: &Path,
    recordings: &Recordings,
    model: StreamModel<'_>,
    x: &Extraction,
    vehicle: String,
) -> anyhow::Result<StreamResult> {
    let pairs = test_vehicles(x);
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(["source", "vehicle"])?;
    for (source, vehicle) in &pairs {
        csv.write_record([source, vehicle])?;
    }
    crate::output::write_text(
        &work.join("test_vehicles.csv"),
        &String::from_utf8(csv.into_inner()?)?,
    )?;
    let scored: HashSet<(String, String)> = pairs.into_iter().collect();
    tracing::info!("streaming the recordings through the SNN (sample vehicle {vehicle})");
    // Written as it goes into the run's work directory (swapped in whole when the run ends).
    let path = work.join("stream.jsonl");
    let file =
        std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
    let mut out = LiveOut::new(Box::new(file));
    let streamed = stream::stream(
        &StreamJob {
            plot: Some(vehicle.clone()),
            ..StreamJob::default()
        },
        model,
        StreamSource::Recordings {
            recordings,
            extract: &cfg.extract,
            scored: Some(&scored),
            watch: None,
        },
        &mut out,
        &Stop::new(),
    )?;
    drop(out);
    let figure = format!("sample_{vehicle}.svg");
    if let Some(plot) = &streamed.plot {
        plot.write(&work.join(&figure))?;
    }
    Ok(StreamResult {
        vehicle,
        figure,
        summary: streamed.summary,
    })
}

/// How far a drawn ROC curve may stray from the computed one (rates; 0.4 px of the plot).
const ROC_TOLERANCE: f64 = 5e-4;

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
        x_integer: true,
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
                    r.as_ref().map(|r| {
                        let points: Vec<(f64, f64)> =
                            r.fpr.iter().copied().zip(r.tpr.iter().copied()).collect();
                        Series {
                            name: format!("{name} (AUC {:.3})", r.auc()),
                            points: plot::thin(&points, ROC_TOLERANCE),
                        }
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
