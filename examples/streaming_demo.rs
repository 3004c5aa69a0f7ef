//! Streaming intention prediction as a library: replay the US-101 test slice frame by frame
//! through a [`Streamer`] (the SNN on the engine, per-vehicle state) and print the updates of
//! one lane-changing vehicle with their operations and energy, then the latency and the mean
//! operations and energy per update.
//!
//! `cargo run --release --example streaming_demo [MODEL.ron]` — without a model file, an
//! untrained SNN with seeded weights is used (the numbers are then not meaningful predictions,
//! but the mechanics are the same).

use spikelane::stream::{StreamConfig, Streamer, UpdateStats};
use spikelane_datasets::lanechange::{self, LaneChangeParams};
use spikelane_datasets::replay::{FrameOrder, ngsim_trajectories};
use spikelane_datasets::{ExtractConfig, extract_ngsim};
use spikelane_engine::EnergyPreset;
use spikelane_models::{Normalisation, Snn, SnnConfig};
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let data =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv");
    let cfg = ExtractConfig::default();
    let (snn, norm, step_s) = match std::env::args().nth(1) {
        Some(path) => {
            let path: &std::path::Path = path.as_ref();
            let file = spikelane_models::ModelFile::load(path)?;
            let step: f64 = file.step_seconds.to_string().parse()?;
            (file.snn(path)?, file.normalisation, step)
        }
        None => {
            let windows = extract_ngsim(std::slice::from_ref(&data), &cfg)?.windows;
            let norm = Normalisation::fit(&windows).unwrap_or_else(Normalisation::identity);
            (Snn::new(SnnConfig::default(), 1), norm, 0.1)
        }
    };
    let trajectories = ngsim_trajectories(&data, &cfg)?;
    // Show the first vehicle that changes lanes.
    let shown = trajectories.iter().find_map(|t| {
        let e = lanechange::detect(t, &LaneChangeParams::default());
        e.changes.first().map(|c| (t.vehicle.clone(), c.clone()))
    });
    let mut stream: Streamer<String> =
        Streamer::new(&snn.to_network()?, norm, &StreamConfig::new(10.0, step_s))?;
    let preset = EnergyPreset::builtin("cmos45-fp32")?;
    let mut stats = UpdateStats::new([preset.name.as_str()]);
    for f in FrameOrder::new(&trajectories) {
        stream.push_state(&f.trajectory.vehicle, &f.state, |u| {
            let pj = preset.update_energy_pj(&u.counts);
            stats.record_n(&u.counts, &[pj], 1);
            if let Some((v, c)) = &shown
                && v == u.vehicle
                && u.frame % 5 == 0
            {
                println!(
                    "t = {:6.1} s  vehicle {v}  p(keep, left, right) = {:.3?}  -> {:<5}  \
                     ({} MACs, {} neuron updates, {pj:.0} pJ; t_c = {:.1} s, {})",
                    u.time_s,
                    u.probs,
                    u.label.name(),
                    u.counts.macs,
                    u.counts.membrane_updates,
                    c.cross_frame as f64 / 10.0,
                    c.direction.name()
                );
            }
        });
    }
    let c = stream.counts();
    let l = stream.latency().summary();
    let o = stats.ops();
    println!(
        "{} updates of {} vehicles; latency p50 {} ns, p99 {} ns, max {} ns; per update {:.1} \
         MACs, {:.1} membrane updates, {:.0} pJ ({}) on average",
        c.updates,
        c.vehicles,
        l.p50_ns,
        l.p99_ns,
        l.max_ns,
        o.macs.mean,
        o.membrane_updates.mean,
        stats.energy_pj()[&preset.name].mean,
        preset.name
    );
    Ok(())
}
