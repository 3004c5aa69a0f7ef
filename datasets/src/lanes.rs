//! Lane geometry in the driver's lateral coordinate `lat` (m, increasing to the driver's left),
//! and lane inference from a histogram of lateral positions (NGSIM without `Lane_ID`).
//!
//! A [`LaneLayout`] is a set of lanes, each an interval `[right edge, left edge)` of `lat` with a
//! centre; index 0 is the driver's leftmost lane. A position outside every lane is *off the
//! lanes* ([`LaneLayout::locate`] returns `None`): readers split the trajectory there and count
//! the frame (shoulders, ramps and auxiliary lanes not in the layout).

use serde::{Deserialize, Serialize};

/// One lane: its edges and centre in the `lat` coordinate (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lane {
    /// Right edge (smaller `lat`).
    pub right: f64,
    /// Left edge (larger `lat`).
    pub left: f64,
    /// Centre used for `dy = lat − centre`.
    pub centre: f64,
}

/// The lanes of one driving direction, leftmost first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneLayout {
    pub lanes: Vec<Lane>,
}

impl LaneLayout {
    /// Lanes between consecutive markings (any order), centre midway between its markings.
    /// Needs at least two markings.
    pub fn from_markings(markings_lat: &[f64]) -> Option<LaneLayout> {
        let mut m: Vec<f64> = markings_lat.to_vec();
        m.sort_by(|a, b| b.total_cmp(a));
        m.dedup();
        if m.len() < 2 {
            return None;
        }
        let lanes = m
            .windows(2)
            .map(|w| Lane {
                left: w[0],
                right: w[1],
                centre: 0.5 * (w[0] + w[1]),
            })
            .collect();
        Some(LaneLayout { lanes })
    }

    /// Lanes around the given centres (any order): inner edges midway between neighbouring
    /// centres, outer edges half the neighbouring spacing beyond the outermost centres.
    /// Needs at least two distinct centres.
    pub fn from_centres(centres_lat: &[f64]) -> Option<LaneLayout> {
        let mut c: Vec<f64> = centres_lat.to_vec();
        c.sort_by(|a, b| b.total_cmp(a));
        c.dedup();
        if c.len() < 2 {
            return None;
        }
        let n = c.len();
        let lanes = (0..n)
            .map(|i| {
                let left = if i == 0 {
                    c[0] + 0.5 * (c[0] - c[1])
                } else {
                    0.5 * (c[i - 1] + c[i])
                };
                let right = if i == n - 1 {
                    c[n - 1] - 0.5 * (c[n - 2] - c[n - 1])
                } else {
                    0.5 * (c[i] + c[i + 1])
                };
                Lane {
                    left,
                    right,
                    centre: c[i],
                }
            })
            .collect();
        Some(LaneLayout { lanes })
    }

    /// The lane containing `lat` (index, lane), or `None` off the lanes.
    pub fn locate(&self, lat: f64) -> Option<(u16, Lane)> {
        self.lanes
            .iter()
            .position(|l| lat >= l.right && lat < l.left)
            .map(|i| (i as u16, self.lanes[i]))
    }

    /// The lane centres, leftmost first.
    pub fn centres(&self) -> Vec<f64> {
        self.lanes.iter().map(|l| l.centre).collect()
    }
}

/// Parameters of lane-centre inference from lateral positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LaneInference {
    /// Histogram bin width (same unit as the positions).
    pub bin: f64,
    /// Standard deviation of the Gaussian smoothing of the histogram (same unit).
    pub smoothing: f64,
    /// Peaks closer than this are merged into the higher one (same unit).
    pub min_separation: f64,
    /// A peak must reach this fraction of the highest peak.
    pub min_relative_height: f64,
}

impl LaneInference {
    /// Defaults for positions in feet (NGSIM `Local_X`): 0.5 ft bins, 1 ft smoothing, peaks at
    /// least 6 ft apart (half a 12 ft lane) and at least 10 % of the highest peak.
    pub const NGSIM_FEET: LaneInference = LaneInference {
        bin: 0.5,
        smoothing: 1.0,
        min_separation: 6.0,
        min_relative_height: 0.10,
    };
}

/// A streaming histogram of positions with fixed-width bins (memory: one counter per bin of the
/// observed range).
#[derive(Debug, Clone, Default)]
pub struct PositionHistogram {
    bin: f64,
    first_bin: i64,
    counts: Vec<u64>,
}

impl PositionHistogram {
    /// An empty histogram with bins of width `bin`.
    pub fn new(bin: f64) -> Self {
        PositionHistogram {
            bin,
            first_bin: 0,
            counts: Vec::new(),
        }
    }

    /// Counts one finite position.
    pub fn add(&mut self, x: f64) {
        let b = (x / self.bin).floor() as i64;
        if self.counts.is_empty() {
            self.first_bin = b;
            self.counts.push(0);
        } else if b < self.first_bin {
            let grow = (self.first_bin - b) as usize;
            self.counts.splice(0..0, std::iter::repeat_n(0, grow));
            self.first_bin = b;
        } else if b >= self.first_bin + self.counts.len() as i64 {
            self.counts.resize((b - self.first_bin + 1) as usize, 0);
        }
        self.counts[(b - self.first_bin) as usize] += 1;
    }

    /// Number of positions counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The centres of the histogram's peaks (ascending), see [`LaneInference`]: the histogram is
    /// smoothed with a Gaussian, local maxima at least `min_relative_height` of the highest are
    /// kept (the higher of two closer than `min_separation`), and each is refined by a parabola
    /// through the peak bin and its neighbours.
    pub fn peaks(&self, p: &LaneInference) -> Vec<f64> {
        let n = self.counts.len();
        if n == 0 {
            return Vec::new();
        }
        let sigma_bins = (p.smoothing / self.bin).max(1e-9);
        let reach = (3.0 * sigma_bins).ceil() as i64;
        let kernel: Vec<f64> = (-reach..=reach)
            .map(|k| (-0.5 * (k as f64 / sigma_bins).powi(2)).exp())
            .collect();
        let smooth: Vec<f64> = (0..n as i64)
            .map(|i| {
                (-reach..=reach)
                    .filter_map(|k| {
                        let j = i + k;
                        (j >= 0 && j < n as i64)
                            .then(|| kernel[(k + reach) as usize] * self.counts[j as usize] as f64)
                    })
                    .sum()
            })
            .collect();
        let highest = smooth.iter().cloned().fold(0.0, f64::max);
        let mut candidates: Vec<(usize, f64)> = (0..n)
            .filter(|&i| {
                let left = if i == 0 { f64::MIN } else { smooth[i - 1] };
                let right = if i + 1 == n { f64::MIN } else { smooth[i + 1] };
                smooth[i] > left
                    && smooth[i] >= right
                    && smooth[i] >= p.min_relative_height * highest
            })
            .map(|i| (i, smooth[i]))
            .collect();
        candidates.sort_by(|a, b| b.1.total_cmp(&a.1));
        let sep_bins = p.min_separation / self.bin;
        let mut kept: Vec<usize> = Vec::new();
        for (i, _) in candidates {
            if kept
                .iter()
                .all(|&k| (k as f64 - i as f64).abs() >= sep_bins)
            {
                kept.push(i);
            }
        }
        kept.sort_unstable();
        kept.into_iter()
            .map(|i| {
                let offset = if i > 0 && i + 1 < n {
                    let (a, b, c) = (smooth[i - 1], smooth[i], smooth[i + 1]);
                    let d = a - 2.0 * b + c;
                    if d < 0.0 { 0.5 * (a - c) / d } else { 0.0 }
                } else {
                    0.0
                };
                (self.first_bin as f64 + i as f64 + 0.5 + offset) * self.bin
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markings_make_lanes_leftmost_first() {
        let l = LaneLayout::from_markings(&[-16.0, -12.0, -8.0]).unwrap();
        assert_eq!(l.lanes.len(), 2);
        assert_eq!(l.lanes[0].centre, -10.0);
        assert_eq!(l.locate(-9.0).unwrap().0, 0);
        assert_eq!(l.locate(-13.0).unwrap().0, 1);
        assert!(l.locate(-7.9).is_none());
        assert!(l.locate(-16.1).is_none());
        assert!(LaneLayout::from_markings(&[1.0]).is_none());
    }

    #[test]
    fn centres_make_midway_edges() {
        let l = LaneLayout::from_centres(&[0.0, -4.0, -7.0]).unwrap();
        assert_eq!(l.lanes[0].left, 2.0);
        assert_eq!(l.lanes[0].right, -2.0);
        assert_eq!(l.lanes[1].right, -5.5);
        assert_eq!(l.lanes[2].right, -8.5);
        assert_eq!(l.locate(-5.6).unwrap().0, 2);
        assert!(l.locate(2.0).is_none());
    }

    #[test]
    fn histogram_finds_three_peaks() {
        let mut h = PositionHistogram::new(0.5);
        // Three lanes centred at 7, 19, 30 ft, triangular spread, one outlier at 60.
        for (c, n) in [(7.0, 300), (19.0, 500), (30.0, 400)] {
            for i in 0..n {
                let u = (i as f64 / n as f64) * 2.0 - 1.0;
                h.add(c + 2.0 * u * u.abs());
            }
        }
        h.add(60.0);
        h.add(-3.0);
        let p = h.peaks(&LaneInference::NGSIM_FEET);
        assert_eq!(p.len(), 3, "{p:?}");
        for (got, want) in p.iter().zip([7.0, 19.0, 30.0]) {
            assert!((got - want).abs() < 0.3, "{p:?}");
        }
        assert_eq!(h.total(), 1202);
    }
}
