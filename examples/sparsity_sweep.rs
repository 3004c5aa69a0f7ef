//! Sparsity sweep: accuracy against events and energy as the send-on-delta threshold grows.
//!
//! ```text
//! cargo run --release --example sparsity_sweep -- WINDOWS.csv MODEL.ron [OUT_DIR] [SPLIT]
//! cargo run --release --example sparsity_sweep            # small in-process pipeline
//! ```
//! With no arguments it runs a small pipeline in memory first, stage by stage
//! ([`spikelane::pipeline`]): 10 minutes of synthetic highway (as `spikelane synth --minutes 10
//! --seed 1`), windows (as `spikelane extract --stride 5`), an SNN (as `spikelane train --model
//! snn --epochs 60 --patience 10 --balance weights --seed 1`). It then profiles the test split
//! under every threshold of
//! [`DEFAULT_THRESHOLDS`](spikelane::profile::sweep::DEFAULT_THRESHOLDS) on both executors and
//! writes `sweep.json`, `sweep-events.svg`, `sweep-energy.svg` (Pareto curves) and the direct
//! profile (`profile.md`, `profile.json`, figures) into OUT_DIR (default `sparsity-sweep`).

use anyhow::Context;
use clap::ValueEnum;
use spikelane::cli::values::SubsetArg;
use spikelane::pipeline::extract::{self, ExtractJob};
use spikelane::pipeline::profile::{self, EncoderSpec, ProfileInputs, ProfileJob, load_network};
use spikelane::pipeline::train::{self, ModelSpec, Splits, TrainJob};
use spikelane::pipeline::{Format, Recordings, Subset, synth};
use spikelane::profile::report::ReportMeta;
use spikelane::profile::sweep::DEFAULT_THRESHOLDS;
use spikelane_datasets::extract::ExtractConfig;
use spikelane_datasets::synth::SynthConfig;
use spikelane_datasets::{Split, Window, read_windows_csv};
use spikelane_engine::{EnergyPreset, Network};
use spikelane_models::model_file::Sparsity;
use spikelane_models::{Balance, Normalisation, SnnConfig, TrainConfig};
use std::path::{Path, PathBuf};

/// The small pipeline: windows of 10 minutes of synthetic highway and an SNN trained on them.
fn small_pipeline(scratch: &Path) -> anyhow::Result<(Vec<Window>, Normalisation, Network)> {
    let dir = scratch.join("synth");
    let synth_cfg = SynthConfig {
        minutes: 10.0,
        seed: 1,
        ..SynthConfig::default()
    };
    synth::synthesize(&synth_cfg, &dir)?;
    let mut config = ExtractConfig::default();
    config.window.stride = 5;
    let windows = extract::extract(&ExtractJob {
        recordings: Recordings {
            format: Format::Highd,
            inputs: vec![dir],
        },
        config,
    })?
    .extraction
    .windows;
    let splits = Splits::new(&windows)?;
    let job = TrainJob {
        model: ModelSpec::Snn(SnnConfig::default()),
        train: TrainConfig {
            epochs: 60,
            patience: 10,
            seed: 1,
            balance: Balance::Weights,
            ..TrainConfig::default()
        },
        sparsity: Sparsity::default(),
    };
    let trained = train::train(&job, &splits)?;
    let snn = trained.model.snn().context("an SNN job trains an SNN")?;
    let network = snn.to_network()?;
    Ok((windows, splits.norm, network))
}

fn main() -> anyhow::Result<()> {
    spikelane::logging::init();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scratch = tempfile::tempdir()?;
    let (windows_name, model_name, (windows, norm, network), integer) = match args.as_slice() {
        [w, m, ..] => {
            let (norm, network, integer) = load_network(m.as_ref())?;
            let windows = read_windows_csv(w.as_ref())?;
            (w.clone(), m.clone(), (windows, norm, network), integer)
        }
        [] => (
            "synthetic (10 min, seed 1, stride 5)".to_string(),
            "SNN trained in memory".to_string(),
            small_pipeline(scratch.path())?,
            None,
        ),
        _ => anyhow::bail!("usage: sparsity_sweep [WINDOWS.csv MODEL.ron [OUT_DIR] [SPLIT]]"),
    };
    let out = args
        .get(2)
        .cloned()
        .unwrap_or_else(|| "sparsity-sweep".into());
    let split: Subset = match args.get(3) {
        Some(name) => SubsetArg::from_str(name, false)
            .map_err(anyhow::Error::msg)?
            .into(),
        None => Subset::Split(Split::Test),
    };
    let set = split.select(&windows, &norm);
    let output = profile::profile(
        &ProfileJob {
            encoder: EncoderSpec::Direct,
            presets: EnergyPreset::builtins(),
            sweep: Some(DEFAULT_THRESHOLDS.to_vec()),
            per_window: false,
        },
        ProfileInputs {
            network: &network,
            windows: &set,
            meta: &ReportMeta {
                model_file: model_name,
                windows_file: windows_name.clone(),
                split: split.name().into(),
            },
            integer,
        },
    )?;
    profile::write(&PathBuf::from(&out), &output)?;
    let points = output.sweep.unwrap_or_default();
    let presets: Vec<&str> = points
        .first()
        .map(|p| p.energy_pj.iter().map(|e| e.preset.as_str()).collect())
        .unwrap_or_default();
    println!(
        "{} windows ({} split of {})",
        output.report.windows,
        split.name(),
        windows_name
    );
    print!("| δ | accuracy | balanced accuracy | input events | events |");
    for p in &presets {
        print!(" pJ ({p}) | event/dense ({p}) |");
    }
    println!(" Pareto |");
    println!("|{}", "---|".repeat(6 + 2 * presets.len()));
    for p in &points {
        print!(
            "| {} | {:.4} | {:.4} | {:.2} | {:.2} |",
            p.threshold,
            p.accuracy,
            p.balanced_accuracy,
            p.input_events_per_window,
            p.events_per_window
        );
        for (e, r) in p.energy_pj.iter().zip(&p.event_over_dense) {
            print!(" {:.1} | {:.3} |", e.value, r.value);
        }
        println!(" {} |", if p.pareto { "yes" } else { "" });
    }
    println!("wrote {out}/sweep.json, sweep-events.svg, sweep-energy.svg, profile.md");
    Ok(())
}
