//! Sparsity sweep: accuracy against events and energy as the send-on-delta threshold grows.
//!
//! ```text
//! cargo run --release --example sparsity_sweep -- WINDOWS.csv MODEL.ron [OUT_DIR] [SPLIT]
//! cargo run --release --example sparsity_sweep            # small in-process pipeline
//! ```
//! With no arguments it runs a small pipeline in a temporary directory first: 10 minutes of
//! synthetic highway (`spikelane synth`), windows (`spikelane extract`, stride 5), an SNN
//! (`spikelane train`, class weights). It then profiles the test split under every threshold of
//! [`DEFAULT_THRESHOLDS`](spikelane::profile::sweep::DEFAULT_THRESHOLDS) on both executors and
//! writes `sweep.json`, `sweep-events.svg`, `sweep-energy.svg` (Pareto curves) and the direct
//! profile (`profile.md`, `profile.json`, figures) into OUT_DIR (default `sparsity-sweep`).

use clap::Parser;
use spikelane::cli::{Cli, Command};
use spikelane::commands::{self, profile};
use std::path::PathBuf;

fn run_cli(args: &[&str]) -> anyhow::Result<()> {
    let cli = Cli::try_parse_from(std::iter::once("spikelane").chain(args.iter().copied()))?;
    commands::run(cli)
}

fn main() -> anyhow::Result<()> {
    spikelane::logging::init();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scratch = tempfile::tempdir()?;
    let (windows, model) = match args.as_slice() {
        [w, m, ..] => (PathBuf::from(w), PathBuf::from(m)),
        [] => {
            let d = scratch.path();
            let (synth, w, m) = (d.join("synth"), d.join("w.csv"), d.join("snn.ron"));
            let s = |p: &PathBuf| p.to_str().unwrap_or_default().to_owned();
            run_cli(&[
                "synth",
                "--out",
                &s(&synth),
                "--minutes",
                "10",
                "--seed",
                "1",
            ])?;
            run_cli(&[
                "extract",
                "--format",
                "highd",
                "--input",
                &s(&synth),
                "--out",
                &s(&w),
                "--stride",
                "5",
            ])?;
            run_cli(&[
                "train",
                "--model",
                "snn",
                "--windows",
                &s(&w),
                "--out",
                &s(&m),
                "--epochs",
                "60",
                "--patience",
                "10",
                "--balance",
                "weights",
                "--seed",
                "1",
                "--json",
            ])?;
            (w, m)
        }
        _ => anyhow::bail!("usage: sparsity_sweep [WINDOWS.csv MODEL.ron [OUT_DIR] [SPLIT]]"),
    };
    let out = args
        .get(2)
        .cloned()
        .unwrap_or_else(|| "sparsity-sweep".into());
    let split = args.get(3).cloned().unwrap_or_else(|| "test".into());
    let cli = Cli::try_parse_from([
        "spikelane",
        "profile",
        "--model",
        model.to_str().unwrap_or_default(),
        "--windows",
        windows.to_str().unwrap_or_default(),
        "--split",
        &split,
        "--sweep",
        "--out",
        &out,
    ])?;
    let Command::Profile(profile_args) = cli.command else {
        unreachable!("parsed a profile command")
    };
    let output = profile::profile(&profile_args)?;
    profile::write_outputs(std::path::Path::new(&out), &output)?;
    let points = output.sweep.unwrap_or_default();
    let presets: Vec<&str> = points
        .first()
        .map(|p| p.energy_pj.iter().map(|e| e.preset.as_str()).collect())
        .unwrap_or_default();
    println!(
        "{} windows ({} split of {})",
        output.report.windows,
        split,
        windows.display()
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
