//! Train / validation / test splits (DESIGN §2.4).
//!
//! - `vehicle` (default): vehicles (source, vehicle id: all pieces of one id together, so no
//!   vehicle is in two splits) are sorted, shuffled with the seed, and cut by the fractions.
//! - `recording`: the same over sources (highD recordings); needs at least as many sources as
//!   splits with a positive fraction.
//! - `time`: per source, the frame span is cut by the fractions and each trajectory goes to the
//!   part holding its midpoint (earliest traffic trains, latest tests; no trajectory straddles).
//! - `random` — *the paper's protocol*: windows are shuffled and cut regardless of vehicle, so
//!   overlapping windows of one vehicle land in different splits (optimistic; for reproduction).
//! - `none`: everything in `test` (to evaluate on a separate recording).
//!
//! Counts are `⌊n f_i⌋` plus the remainder by largest fractional part, and every split with a
//! positive fraction gets at least one item when there are enough. Default fractions 0.7 / 0.15 /
//! 0.15, seed 42.

use crate::lanechange::LaneChange;
use crate::track::Trajectory;
use crate::{Split, Window};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt;
use std::str::FromStr;

/// How windows are assigned to splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SplitKind {
    Vehicle,
    Recording,
    Time,
    /// Random windows: the paper's protocol (leaks vehicles across splits).
    RandomWindowsPaperProtocol,
    None,
}

impl SplitKind {
    /// The command-line names.
    pub const NAMES: [&'static str; 5] = ["vehicle", "recording", "time", "random", "none"];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            SplitKind::Vehicle => "vehicle",
            SplitKind::Recording => "recording",
            SplitKind::Time => "time",
            SplitKind::RandomWindowsPaperProtocol => "random",
            SplitKind::None => "none",
        }
    }
}

impl fmt::Display for SplitKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SplitKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "vehicle" => Ok(SplitKind::Vehicle),
            "recording" => Ok(SplitKind::Recording),
            "time" => Ok(SplitKind::Time),
            "random" => Ok(SplitKind::RandomWindowsPaperProtocol),
            "none" => Ok(SplitKind::None),
            _ => Err(format!("expected one of {}", SplitKind::NAMES.join(", "))),
        }
    }
}

/// The split method, fractions (train, val, test) and seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SplitConfig {
    pub kind: SplitKind,
    pub fractions: [f64; 3],
    pub seed: u64,
}

impl Default for SplitConfig {
    fn default() -> Self {
        SplitConfig {
            kind: SplitKind::Vehicle,
            fractions: [0.7, 0.15, 0.15],
            seed: 42,
        }
    }
}

/// Why a split cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplitError {
    #[error("split fractions must be finite, non-negative and sum to a positive number, got {0:?}")]
    BadFractions([f64; 3]),
    #[error("`recording` split needs at least {needed} recordings, got {got}")]
    TooFewRecordings { needed: usize, got: usize },
}

/// Item counts per split for `n` items: floors, then the remainder by largest fractional part;
/// a split with positive fraction gets at least one item when `n` allows.
pub fn cut_counts(n: usize, fractions: [f64; 3]) -> [usize; 3] {
    let total: f64 = fractions.iter().sum();
    let exact: Vec<f64> = fractions.iter().map(|f| f / total * n as f64).collect();
    let mut counts = [0usize; 3];
    for i in 0..3 {
        counts[i] = exact[i].floor() as usize;
    }
    let mut order: Vec<usize> = (0..3).collect();
    order.sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())));
    let mut left = n - counts.iter().sum::<usize>();
    for &i in order.iter().cycle() {
        if left == 0 {
            break;
        }
        if fractions[i] > 0.0 {
            counts[i] += 1;
            left -= 1;
        }
    }
    for i in 0..3 {
        if fractions[i] > 0.0 && counts[i] == 0 {
            let richest = (0..3).max_by_key(|&j| counts[j]).unwrap_or(0);
            if counts[richest] > 1 {
                counts[richest] -= 1;
                counts[i] += 1;
            }
        }
    }
    counts
}

fn split_of_rank(rank: usize, counts: [usize; 3]) -> Split {
    if rank < counts[0] {
        Split::Train
    } else if rank < counts[0] + counts[1] {
        Split::Val
    } else {
        Split::Test
    }
}

/// Assigns a split to each of `keys` (sorted, then shuffled with `seed`, then cut).
fn shuffle_cut<K: Ord + Clone>(keys: BTreeSet<K>, cfg: &SplitConfig) -> BTreeMap<K, Split> {
    let mut keys: Vec<K> = keys.into_iter().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    keys.shuffle(&mut rng);
    let counts = cut_counts(keys.len(), cfg.fractions);
    keys.into_iter()
        .enumerate()
        .map(|(rank, k)| (k, split_of_rank(rank, counts)))
        .collect()
}

/// What the splitter needs to know of a trajectory.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrajectoryInfo {
    pub source: String,
    pub vehicle_id: u64,
    pub vehicle: String,
    pub first_frame: i64,
    pub last_frame: i64,
}

impl From<&Trajectory> for TrajectoryInfo {
    fn from(t: &Trajectory) -> Self {
        TrajectoryInfo {
            source: t.source.clone(),
            vehicle_id: t.vehicle_id,
            vehicle: t.vehicle.clone(),
            first_frame: t.first_frame(),
            last_frame: t.last_frame(),
        }
    }
}

/// Sets the split of every window and lane change (see the module docs).
pub fn assign(
    cfg: &SplitConfig,
    trajectories: &[TrajectoryInfo],
    windows: &mut [Window],
    changes: &mut [LaneChange],
) -> Result<(), SplitError> {
    if cfg.fractions.iter().any(|f| !f.is_finite() || *f < 0.0)
        || cfg.fractions.iter().sum::<f64>() <= 0.0
    {
        return Err(SplitError::BadFractions(cfg.fractions));
    }
    let by_trajectory: HashMap<(&str, &str), Split> = match cfg.kind {
        SplitKind::None => {
            windows.iter_mut().for_each(|w| w.split = Split::Test);
            changes.iter_mut().for_each(|c| c.split = Some(Split::Test));
            return Ok(());
        }
        SplitKind::RandomWindowsPaperProtocol => {
            let mut order: Vec<usize> = (0..windows.len()).collect();
            let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
            order.shuffle(&mut rng);
            let counts = cut_counts(windows.len(), cfg.fractions);
            for (rank, i) in order.into_iter().enumerate() {
                windows[i].split = split_of_rank(rank, counts);
            }
            changes.iter_mut().for_each(|c| c.split = None);
            return Ok(());
        }
        SplitKind::Vehicle => {
            let keys = trajectories
                .iter()
                .map(|t| (t.source.clone(), t.vehicle_id))
                .collect();
            let of = shuffle_cut(keys, cfg);
            trajectories
                .iter()
                .map(|t| {
                    let s = of[&(t.source.clone(), t.vehicle_id)];
                    ((t.source.as_str(), t.vehicle.as_str()), s)
                })
                .collect()
        }
        SplitKind::Recording => {
            let keys: BTreeSet<String> = trajectories.iter().map(|t| t.source.clone()).collect();
            let needed = cfg.fractions.iter().filter(|f| **f > 0.0).count();
            if keys.len() < needed {
                return Err(SplitError::TooFewRecordings {
                    needed,
                    got: keys.len(),
                });
            }
            let of = shuffle_cut(keys, cfg);
            trajectories
                .iter()
                .map(|t| ((t.source.as_str(), t.vehicle.as_str()), of[&t.source]))
                .collect()
        }
        SplitKind::Time => {
            let mut span: HashMap<&str, (i64, i64)> = HashMap::new();
            for t in trajectories {
                let e = span
                    .entry(&t.source)
                    .or_insert((t.first_frame, t.last_frame));
                e.0 = e.0.min(t.first_frame);
                e.1 = e.1.max(t.last_frame);
            }
            let total: f64 = cfg.fractions.iter().sum();
            let train_end = cfg.fractions[0] / total;
            let val_end = (cfg.fractions[0] + cfg.fractions[1]) / total;
            trajectories
                .iter()
                .map(|t| {
                    let (lo, hi) = span[t.source.as_str()];
                    let mid = 0.5 * (t.first_frame + t.last_frame) as f64;
                    let u = if hi > lo {
                        (mid - lo as f64) / (hi - lo) as f64
                    } else {
                        0.0
                    };
                    let s = if u < train_end {
                        Split::Train
                    } else if u < val_end {
                        Split::Val
                    } else {
                        Split::Test
                    };
                    ((t.source.as_str(), t.vehicle.as_str()), s)
                })
                .collect()
        }
    };
    for w in windows.iter_mut() {
        w.split = by_trajectory
            .get(&(w.source.as_str(), w.vehicle.as_str()))
            .copied()
            .unwrap_or(Split::Test);
    }
    for c in changes.iter_mut() {
        c.split = by_trajectory
            .get(&(c.source.as_str(), c.vehicle.as_str()))
            .copied();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Label, N_FEATURES, WINDOW_STEPS};

    fn info(source: &str, id: u64, piece: u32, first: i64) -> TrajectoryInfo {
        TrajectoryInfo {
            source: source.into(),
            vehicle_id: id,
            vehicle: if piece == 1 {
                id.to_string()
            } else {
                format!("{id}-{piece}")
            },
            first_frame: first,
            last_frame: first + 99,
        }
    }

    fn window(t: &TrajectoryInfo, end: i64) -> Window {
        Window {
            split: Split::Train,
            source: t.source.clone(),
            vehicle: t.vehicle.clone(),
            end_frame: end,
            label: Label::Keep,
            x: [[0.0; N_FEATURES]; WINDOW_STEPS],
        }
    }

    fn fixture() -> (Vec<TrajectoryInfo>, Vec<Window>) {
        let mut infos = Vec::new();
        for s in ["01", "02", "03", "04"] {
            for id in 0..25 {
                infos.push(info(s, id, 1, id as i64 * 40));
                if id % 5 == 0 {
                    infos.push(info(s, id, 2, 5000));
                }
            }
        }
        let windows = infos
            .iter()
            .flat_map(|t| (0..4).map(move |k| window(t, t.first_frame + 20 + k)))
            .collect();
        (infos, windows)
    }

    #[test]
    fn counts_respect_fractions() {
        assert_eq!(cut_counts(100, [0.7, 0.15, 0.15]), [70, 15, 15]);
        assert_eq!(cut_counts(10, [0.7, 0.15, 0.15]), [7, 2, 1]);
        assert_eq!(cut_counts(3, [0.7, 0.15, 0.15]), [1, 1, 1]);
        assert_eq!(cut_counts(0, [0.7, 0.15, 0.15]), [0, 0, 0]);
        assert_eq!(cut_counts(5, [1.0, 0.0, 0.0]), [5, 0, 0]);
    }

    #[test]
    fn vehicle_split_keeps_each_vehicle_in_one_split_and_is_seeded() {
        let (infos, mut w) = fixture();
        let cfg = SplitConfig::default();
        assign(&cfg, &infos, &mut w, &mut []).unwrap();
        let mut of: HashMap<(String, String), Split> = HashMap::new();
        for win in &w {
            let base = win.vehicle.split('-').next().unwrap().to_string();
            let prev = of.insert((win.source.clone(), base), win.split);
            assert!(prev.is_none() || prev == Some(win.split));
        }
        let train = of.values().filter(|s| **s == Split::Train).count();
        assert_eq!((of.len(), train), (100, 70));
        let (_, mut again) = fixture();
        assign(&cfg, &infos, &mut again, &mut []).unwrap();
        assert_eq!(w, again);
        let (_, mut other) = fixture();
        assign(&SplitConfig { seed: 7, ..cfg }, &infos, &mut other, &mut []).unwrap();
        assert_ne!(w, other);
    }

    #[test]
    fn recording_split_groups_sources() {
        let (infos, mut w) = fixture();
        let cfg = SplitConfig {
            kind: SplitKind::Recording,
            ..SplitConfig::default()
        };
        assign(&cfg, &infos, &mut w, &mut []).unwrap();
        let per_source: BTreeMap<&str, BTreeSet<Split>> =
            w.iter().fold(BTreeMap::new(), |mut m, win| {
                m.entry(win.source.as_str()).or_default().insert(win.split);
                m
            });
        assert!(per_source.values().all(|s| s.len() == 1));
        let used: BTreeSet<Split> = per_source.values().flatten().copied().collect();
        assert_eq!(used.len(), 3);
        let one = &infos[..3];
        let err = assign(&cfg, one, &mut [], &mut []).unwrap_err();
        assert_eq!(err, SplitError::TooFewRecordings { needed: 3, got: 1 });
    }

    #[test]
    fn time_split_orders_by_midpoint() {
        let (infos, mut w) = fixture();
        let cfg = SplitConfig {
            kind: SplitKind::Time,
            ..SplitConfig::default()
        };
        assign(&cfg, &infos, &mut w, &mut []).unwrap();
        // Span per source is [0, 5099]; midpoints of the first pieces are id·40 + 49.5.
        let s = |id: u64| {
            w.iter()
                .find(|x| x.source == "01" && x.vehicle == id.to_string())
                .unwrap()
                .split
        };
        assert_eq!(s(0), Split::Train);
        assert_eq!(s(24), Split::Train);
        let late = w.iter().find(|x| x.vehicle == "5-2").unwrap();
        assert_eq!(late.split, Split::Test);
    }

    #[test]
    fn random_and_none() {
        let (infos, mut w) = fixture();
        let cfg = SplitConfig {
            kind: SplitKind::RandomWindowsPaperProtocol,
            ..SplitConfig::default()
        };
        assign(&cfg, &infos, &mut w, &mut []).unwrap();
        let n = w.len();
        let train = w.iter().filter(|x| x.split == Split::Train).count();
        assert_eq!(train, cut_counts(n, cfg.fractions)[0]);
        let cfg = SplitConfig {
            kind: SplitKind::None,
            ..SplitConfig::default()
        };
        assign(&cfg, &infos, &mut w, &mut []).unwrap();
        assert!(w.iter().all(|x| x.split == Split::Test));
        assert!("random".parse::<SplitKind>().is_ok());
        assert!("bogus".parse::<SplitKind>().is_err());
    }
}
