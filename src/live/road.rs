//! The road a replay's vehicles drive on, from their own states: the page draws it.
//!
//! Every state carries its lane's centre (`lane_centre`, the driver's frame, left positive).
//! The distinct centres, sorted, are split into *roadways* where two neighbours are more than
//! 1.5 lane widths apart (highD's two directions, with the median between them); a lane's
//! width is the smallest spacing of neighbouring centres (3.75 m when a roadway has one lane),
//! the markings lie half-way between centres and half a width outside the outer ones. A
//! roadway's extent along the road is the range of its vehicles' longitudinal positions.

use serde::Serialize;
use spikelane_datasets::track::Trajectory;

/// Lane width assumed when no two centres are seen (m).
const DEFAULT_WIDTH: f64 = 3.75;

/// One roadway (one direction of travel, driver's frame).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Roadway {
    /// Lane centres (m, left positive), ascending.
    pub centres: Vec<f64>,
    /// Lane markings (m), ascending: the outer two are the roadway's edges.
    pub markings: Vec<f64>,
    /// Smallest and largest longitudinal position of its vehicles (m); `None` when no state
    /// gives one.
    pub lon: Option<[f64; 2]>,
}

/// The roadways of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Road {
    pub roadways: Vec<Roadway>,
}

impl Road {
    /// The road `trajectories` drive on (see the module docs).
    pub fn of(trajectories: &[Trajectory]) -> Road {
        let mut centres: Vec<f64> = trajectories
            .iter()
            .flat_map(|t| {
                t.frames
                    .iter()
                    .map(|s| (s.lane_centre * 100.0).round() / 100.0)
            })
            .collect();
        centres.sort_by(f64::total_cmp);
        centres.dedup();
        let spacing = centres
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let width = if spacing.is_finite() {
            spacing
        } else {
            DEFAULT_WIDTH
        };
        let mut groups: Vec<Vec<f64>> = Vec::new();
        for c in centres {
            match groups.last_mut() {
                Some(g) if c - g[g.len() - 1] <= 1.5 * width => g.push(c),
                _ => groups.push(vec![c]),
            }
        }
        let roadways = groups
            .into_iter()
            .map(|centres| {
                let (lo, hi) = (
                    centres[0] - width / 2.0,
                    centres[centres.len() - 1] + width / 2.0,
                );
                let mut markings = vec![lo];
                markings.extend(centres.windows(2).map(|w| (w[0] + w[1]) / 2.0));
                markings.push(hi);
                let lon = trajectories
                    .iter()
                    .flat_map(|t| &t.frames)
                    .filter(|s| s.lane_centre >= lo && s.lane_centre <= hi)
                    .filter_map(|s| s.lon)
                    .fold(None, |r: Option<[f64; 2]>, x| {
                        Some(r.map_or([x, x], |[a, b]| [a.min(x), b.max(x)]))
                    });
                Roadway {
                    centres,
                    markings,
                    lon,
                }
            })
            .collect();
        Road { roadways }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spikelane_datasets::features::FrameState;

    fn at(lane_centre: f64, lon: f64) -> FrameState {
        FrameState {
            frame: 0,
            lat: lane_centre,
            lane: 0,
            lane_centre,
            lon: Some(lon),
            vx: 30.0,
            ax: 0.0,
            vy: 0.0,
            ay: 0.0,
            warm: true,
        }
    }

    #[test]
    fn two_directions_make_two_roadways() {
        let frames = vec![
            at(10.0, -5.0),
            at(13.75, 20.0),
            at(17.5, 3.0),
            at(-25.0, 100.0),
            at(-28.75, 400.0),
        ];
        let t = Trajectory {
            source: "s".into(),
            vehicle_id: 1,
            vehicle: "1".into(),
            frame_rate: 25.0,
            frames,
        };
        let road = Road::of(&[t]);
        assert_eq!(road.roadways.len(), 2);
        let (lower, upper) = (&road.roadways[0], &road.roadways[1]);
        assert_eq!(lower.centres, vec![-28.75, -25.0]);
        assert_eq!(lower.markings, vec![-30.625, -26.875, -23.125]);
        assert_eq!(lower.lon, Some([100.0, 400.0]));
        assert_eq!(upper.markings.len(), 4);
        assert_eq!(upper.lon, Some([-5.0, 20.0]));
    }
}
