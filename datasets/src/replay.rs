//! Replaying recordings frame by frame, as a streaming predictor receives them: every vehicle's
//! [`FrameState`] in frame order (vehicles of one frame in the order of their trajectories).
//! The states are those of the offline extraction (same readers, same causal
//! [`crate::features::FeatureTracker`]), so windows built from a replay match the extracted ones.
//!
//! ```no_run
//! use spikelane_datasets::{ExtractConfig, replay};
//! let trajectories = replay::ngsim_trajectories("us101-0750.csv".as_ref(), &ExtractConfig::default()).unwrap();
//! for f in replay::FrameOrder::new(&trajectories) {
//!     println!("{} {} dy={:.2}", f.frame, f.trajectory.vehicle, f.state.dy());
//! }
//! ```

use crate::extract::ExtractConfig;
use crate::features::FrameState;
use crate::track::Trajectory;
use crate::{DataError, highd, ngsim};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::path::{Path, PathBuf};

/// One vehicle at one frame.
#[derive(Debug, Clone, Copy)]
pub struct ReplayFrame<'a> {
    pub frame: i64,
    pub trajectory: &'a Trajectory,
    /// Index of the trajectory in the replayed slice.
    pub trajectory_index: usize,
    /// Index of the state within the trajectory (`0` = its first frame).
    pub index: usize,
    pub state: FrameState,
}

/// Iterates the states of `trajectories` in frame order: a k-way merge, `O(log k)` per state.
pub struct FrameOrder<'a> {
    trajectories: &'a [Trajectory],
    /// (frame, trajectory index, state index), smallest first.
    heap: BinaryHeap<Reverse<(i64, usize, usize)>>,
}

impl<'a> FrameOrder<'a> {
    /// The replay of `trajectories` (of one source: their frame numbers share a clock).
    pub fn new(trajectories: &'a [Trajectory]) -> Self {
        let heap = trajectories
            .iter()
            .enumerate()
            .filter(|(_, t)| !t.frames.is_empty())
            .map(|(i, t)| Reverse((t.first_frame(), i, 0)))
            .collect();
        FrameOrder { trajectories, heap }
    }
}

impl<'a> Iterator for FrameOrder<'a> {
    type Item = ReplayFrame<'a>;

    fn next(&mut self) -> Option<ReplayFrame<'a>> {
        let Reverse((frame, t, i)) = self.heap.pop()?;
        let trajectory = &self.trajectories[t];
        if i + 1 < trajectory.frames.len() {
            self.heap.push(Reverse((frame + 1, t, i + 1)));
        }
        Some(ReplayFrame {
            frame,
            trajectory,
            trajectory_index: t,
            index: i,
            state: trajectory.frames[i],
        })
    }
}

/// The trajectories of an NGSIM file, read as [`crate::extract::extract_ngsim`] reads it.
pub fn ngsim_trajectories(path: &Path, cfg: &ExtractConfig) -> Result<Vec<Trajectory>, DataError> {
    cfg.validate()?;
    let opts = cfg.ngsim_options();
    let lanes = ngsim::lanes(path, &opts)?;
    let mut out = Vec::new();
    ngsim::read(path, &opts, &lanes, &mut |t| out.push(t))?;
    Ok(out)
}

/// The trajectories of each highD recording named by `inputs` (see [`highd::recordings`]).
pub fn highd_trajectories(inputs: &[PathBuf]) -> Result<Vec<Vec<Trajectory>>, DataError> {
    highd::recordings(inputs)?
        .iter()
        .map(|rec| {
            let mut out = Vec::new();
            highd::read(rec, &mut |t| out.push(t))?;
            Ok(out)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::Observation;
    use crate::track::TrajectoryAssembler;

    #[test]
    fn states_come_in_frame_order_and_all_of_them() {
        let mut asm = TrajectoryAssembler::new("s", 10.0, 3);
        let mut ts = Vec::new();
        for (id, first, n) in [(1u64, 5i64, 4usize), (2, 3, 3), (3, 6, 1)] {
            for f in first..first + n as i64 {
                let o = Observation {
                    frame: f,
                    lat: id as f64,
                    lane: 0,
                    lane_centre: 0.0,
                    lon: None,
                    vx: Some(1.0),
                    ax: Some(0.0),
                    vy: Some(0.0),
                    ay: Some(0.0),
                };
                asm.push(id, &o, &mut |t| ts.push(t)).unwrap();
            }
        }
        asm.finish(&mut |t| ts.push(t));
        let order: Vec<(i64, String)> = FrameOrder::new(&ts)
            .map(|f| (f.frame, f.trajectory.vehicle.clone()))
            .collect();
        assert_eq!(order.len(), 8);
        assert!(order.windows(2).all(|w| w[0].0 <= w[1].0));
        let at6: Vec<&str> = order
            .iter()
            .filter(|(f, _)| *f == 6)
            .map(|(_, v)| v.as_str())
            .collect();
        assert_eq!(at6.len(), 2);
        assert!(at6.contains(&"1") && at6.contains(&"3"));
    }
}
