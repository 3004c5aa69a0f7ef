//! The panel's figures. From the update records as they are written: updates per second and
//! synaptic operations per second (SOPs: the records' effective MACs + ACs) over the last
//! interval, and the mean energy per update of one energy preset, event-driven (the records'
//! `energy_pj`) against dense (the same update run clock-driven without zero-skipping:
//! [`dense_update_pj`]). From the stream (replays): the p99 update latency and the false alarms
//! so far. From the hub: clients and dropped events.

use crate::stream::Mode;
use serde::Serialize;
use spikelane_datasets::WINDOW_STEPS;
use spikelane_engine::{DenseExecutor, EnergyPreset, EnergyReport, Float, Network};
use spikelane_serve::HubStats;
use std::time::{Duration, Instant};

/// How often the figures are published.
pub const INTERVAL: Duration = Duration::from_millis(250);

/// The figures as the `stats` event carries them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figures {
    /// Updates so far.
    pub updates: u64,
    pub updates_per_s: f64,
    pub sops_per_s: f64,
    /// p99 of the update latency (ns) of the recording being replayed; `None` on stdin.
    pub latency_p99_ns: Option<u64>,
    pub energy_preset: String,
    /// Mean energy per update so far (pJ), event-driven and dense.
    pub energy_pj_per_update: EventDense,
    /// False alarms so far over the scored vehicles; `None` without ground truth.
    pub false_alarms: Option<u64>,
    /// Vehicles on the road at the last frame (replays).
    pub vehicles: usize,
    pub clients: u64,
    pub dropped: u64,
}

/// A figure event-driven and dense.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EventDense {
    pub event: f64,
    pub dense: f64,
}

/// Running figures (see the module docs).
#[derive(Debug)]
pub struct Panel {
    preset: String,
    dense_pj: f64,
    updates: u64,
    sops: u64,
    energy_pj: f64,
    /// Start of the interval, and the updates and SOPs then.
    since: (Instant, u64, u64),
    pub latency_p99_ns: Option<u64>,
    pub false_alarms: Option<u64>,
}

impl Panel {
    /// Figures in `preset`'s energy, whose dense update costs `dense_pj`.
    pub fn new(preset: &str, dense_pj: f64) -> Panel {
        Panel {
            preset: preset.to_string(),
            dense_pj,
            updates: 0,
            sops: 0,
            energy_pj: 0.0,
            since: (Instant::now(), 0, 0),
            latency_p99_ns: None,
            false_alarms: None,
        }
    }

    /// The preset whose energy the panel shows.
    pub fn preset(&self) -> &str {
        &self.preset
    }

    /// One update of `sops` synaptic operations and `energy_pj` (the panel's preset).
    pub fn record(&mut self, sops: u64, energy_pj: f64) {
        self.updates += 1;
        self.sops += sops;
        self.energy_pj += energy_pj;
    }

    /// Whether an interval has passed since the last [`Panel::figures`].
    pub fn due(&self) -> bool {
        self.since.0.elapsed() >= INTERVAL
    }

    /// The figures now; starts the next interval.
    pub fn figures(&mut self, vehicles: usize, hub: HubStats) -> Figures {
        let now = Instant::now();
        let dt = (now - self.since.0).as_secs_f64().max(1e-9);
        let per_s = |now: u64, then: u64| (now - then) as f64 / dt;
        let f = Figures {
            updates: self.updates,
            updates_per_s: per_s(self.updates, self.since.1),
            sops_per_s: per_s(self.sops, self.since.2),
            latency_p99_ns: self.latency_p99_ns,
            energy_preset: self.preset.clone(),
            energy_pj_per_update: EventDense {
                event: self.energy_pj / self.updates.max(1) as f64,
                dense: self.dense_pj,
            },
            false_alarms: self.false_alarms,
            vehicles,
            clients: hub.clients,
            dropped: hub.dropped,
        };
        self.since = (now, self.updates, self.sops);
        f
    }
}

/// The energy (pJ, `preset`) of one update run on the engine's dense executor, clock-driven
/// with no zero-skipping: windowed, the 12 steps of its window and a readout; continuous, one
/// step and a readout. Dense counts do not depend on the data, so a window of zeros is run.
pub fn dense_update_pj(
    network: &Network,
    mode: Mode,
    preset: &EnergyPreset,
) -> anyhow::Result<f64> {
    let steps = match mode {
        Mode::Windowed => WINDOW_STEPS,
        Mode::Continuous => 1,
    };
    let mut dense = DenseExecutor::new(network, Float)?;
    let zeros = vec![0.0; steps * network.input_width()];
    let record = dense.run_frames(steps as u32, &zeros)?;
    Ok(EnergyReport::new(&record.counts, preset).total_dense_pj)
}

#[cfg(test)]
mod tests {
    use super::*;
    use spikelane_models::{Snn, SnnConfig};

    /// The paper's 5-24-3 windowed: 12 steps of 5 x 24 MACs, a 24 x 3 readout, 12 x 24
    /// neuron updates.
    #[test]
    fn a_dense_update_costs_its_whole_window() {
        let network = Snn::new(SnnConfig::default(), 1).to_network().unwrap();
        let p = EnergyPreset::builtin("cmos45-fp32").unwrap();
        let want = (12.0 * 120.0 + 72.0) * p.mac_pj + 288.0 * p.neuron_update_pj;
        let got = dense_update_pj(&network, Mode::Windowed, &p).unwrap();
        assert!((got - want).abs() < 1e-6 * want, "{got} vs {want}");
        let one = dense_update_pj(&network, Mode::Continuous, &p).unwrap();
        assert!((one - ((120.0 + 72.0) * p.mac_pj + 24.0 * p.neuron_update_pj)).abs() < 1e-6);
    }

    #[test]
    fn rates_are_over_the_interval() {
        let mut panel = Panel::new("x", 10.0);
        panel.record(100, 2.0);
        panel.record(50, 4.0);
        let f = panel.figures(3, HubStats::default());
        assert_eq!(f.updates, 2);
        assert_eq!(
            f.energy_pj_per_update,
            EventDense {
                event: 3.0,
                dense: 10.0
            }
        );
        assert!(f.updates_per_s > 0.0 && (f.sops_per_s / f.updates_per_s - 75.0).abs() < 1e-9);
        let g = panel.figures(3, HubStats::default());
        assert_eq!((g.updates, g.updates_per_s, g.sops_per_s), (2, 0.0, 0.0));
    }
}
