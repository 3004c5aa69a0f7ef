//! Road geometry: the driver-frame coordinates the simulation uses, the image coordinates highD
//! writes, and highD's lane numbering.
//!
//! Driver frame, per driving direction: `u` is the position of the front bumper along the
//! direction of travel, measured from where the recorded section begins (m); `l` is the lateral
//! position of the vehicle's centre measured leftwards from the roadway's right edge (m). Lane
//! `j` (0 = rightmost) spans `l ∈ [j w, (j + 1) w)`.
//!
//! Image (highD): x along the road, y pointing down. The upper roadway carries direction 1
//! (towards −x), the lower one direction 2 (towards +x). Both have their fast lanes next to the
//! median, so for direction 2 the driver's left is −y and for direction 1 it is +y. Each roadway
//! of `n` lanes has `n + 1` markings; highD numbers the lanes over both roadways by the index of
//! their lower marking in the concatenated list (upper markings first, 1-based): with 3 lanes per
//! direction, the upper lanes are 2, 3, 4 (top to bottom) and the lower lanes 6, 7, 8.
//! Markings are rounded to the files' two decimals, and a vehicle's lane is decided on its
//! centre `y + height/2` as written, in the driver's frame: lane `j` holds `l ∈ [j w, (j+1) w)`,
//! so a centre exactly on a marking belongs to the lane on the driver's left of it.

use super::recording::round2;
use serde::{Deserialize, Serialize};

/// y of the uppermost marking (m): the image's top margin above the upper roadway.
const TOP_MARGIN: f64 = 8.5;
/// The median between the two roadways (m).
const MEDIAN: f64 = 3.5;

/// highD's `drivingDirection`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum DrivingDirection {
    /// 1: the upper roadway, travelling towards −x.
    Upper = 1,
    /// 2: the lower roadway, travelling towards +x.
    Lower = 2,
}

impl DrivingDirection {
    /// Both directions, in highD order.
    pub const BOTH: [DrivingDirection; 2] = [DrivingDirection::Upper, DrivingDirection::Lower];

    /// highD's code, 1 or 2.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// dx/du: −1 for direction 1, +1 for direction 2.
    pub fn x_sign(self) -> f64 {
        match self {
            DrivingDirection::Upper => -1.0,
            DrivingDirection::Lower => 1.0,
        }
    }

    /// dy/dl: +1 for direction 1 (left is down the image), −1 for direction 2.
    pub fn y_sign(self) -> f64 {
        -self.x_sign()
    }
}

/// The two roadways: `lanes` lanes of width `lane_width` each, over a recorded section of
/// `section_length` metres (x from 0 to `section_length`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Geometry {
    pub lanes: usize,
    pub lane_width: f64,
    pub section_length: f64,
}

impl Geometry {
    /// y of marking `k` (0 = top) of the upper roadway, or of the lower one if `lower`.
    fn marking(&self, lower: bool, k: usize) -> f64 {
        let top = if lower {
            TOP_MARGIN + self.lanes as f64 * self.lane_width + MEDIAN
        } else {
            TOP_MARGIN
        };
        round2(top + k as f64 * self.lane_width)
    }

    /// y of the upper roadway's markings, top to bottom.
    pub fn upper_markings(&self) -> Vec<f64> {
        (0..=self.lanes).map(|k| self.marking(false, k)).collect()
    }

    /// y of the lower roadway's markings, top to bottom.
    pub fn lower_markings(&self) -> Vec<f64> {
        (0..=self.lanes).map(|k| self.marking(true, k)).collect()
    }

    /// The lane index (0 = rightmost) containing lateral position `l`, clamped to the roadway.
    pub fn lane_index(&self, l: f64) -> usize {
        ((l / self.lane_width).floor().max(0.0) as usize).min(self.lanes - 1)
    }

    /// The lateral position of the centre of lane `j`.
    pub fn lane_centre(&self, j: usize) -> f64 {
        (j as f64 + 0.5) * self.lane_width
    }

    /// highD's `laneId` of driver-frame lane `j` in direction `dir`.
    pub fn lane_id(&self, dir: DrivingDirection, j: usize) -> u32 {
        let n = self.lanes as u32;
        let j = j as u32;
        match dir {
            DrivingDirection::Upper => 2 + j,
            DrivingDirection::Lower => 2 * n + 2 - j,
        }
    }

    /// The image y of a vehicle centre at lateral position `l`.
    pub fn centre_y(&self, dir: DrivingDirection, l: f64) -> f64 {
        match dir {
            DrivingDirection::Upper => TOP_MARGIN + l,
            DrivingDirection::Lower => self.marking(true, self.lanes) - l,
        }
    }

    /// The image x of the bounding box's left edge, for a vehicle of `length` whose front bumper
    /// is at `u`.
    pub fn box_left_x(&self, dir: DrivingDirection, u: f64, length: f64) -> f64 {
        match dir {
            DrivingDirection::Upper => self.section_length - u,
            DrivingDirection::Lower => u - length,
        }
    }

    /// The driver-frame lane (0 = rightmost) of a vehicle of direction `dir` whose centre is at
    /// image `y`, from the markings alone; `None` off the roadway. Direction 1: lane `j` spans
    /// `y ∈ [m_j, m_{j+1})` of the upper markings; direction 2: `y ∈ (m_{n−1−j}, m_{n−j}]` of the
    /// lower ones (both: a centre on a marking is in the lane on the driver's left).
    pub fn lane_of_centre_y(&self, dir: DrivingDirection, y: f64) -> Option<usize> {
        let n = self.lanes;
        let m = |k: usize| self.marking(dir == DrivingDirection::Lower, k);
        match dir {
            DrivingDirection::Upper => (0..n).find(|&j| y >= m(j) && y < m(j + 1)),
            DrivingDirection::Lower => (0..n).find(|&j| y > m(n - 1 - j) && y <= m(n - j)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn highway() -> Geometry {
        Geometry {
            lanes: 3,
            lane_width: 3.75,
            section_length: 400.0,
        }
    }

    #[test]
    fn highd_lane_numbering() {
        let g = highway();
        let up: Vec<u32> = (0..3)
            .map(|j| g.lane_id(DrivingDirection::Upper, j))
            .collect();
        let low: Vec<u32> = (0..3)
            .map(|j| g.lane_id(DrivingDirection::Lower, j))
            .collect();
        assert_eq!(up, [2, 3, 4]);
        assert_eq!(low, [8, 7, 6]);
        assert_eq!(g.upper_markings(), [8.5, 12.25, 16.0, 19.75]);
        assert_eq!(g.lower_markings(), [23.25, 27.0, 30.75, 34.5]);
    }

    #[test]
    fn lane_from_markings_agrees_with_driver_frame_lanes() {
        let g = highway();
        for dir in DrivingDirection::BOTH {
            for j in 0..3 {
                let l = g.lane_centre(j);
                assert_eq!(g.lane_of_centre_y(dir, g.centre_y(dir, l)), Some(j));
                // On the marking to its right: still lane j (the driver's left of the marking).
                let on_right_marking = g.centre_y(dir, j as f64 * g.lane_width);
                assert_eq!(
                    g.lane_of_centre_y(dir, on_right_marking),
                    Some(j),
                    "{dir:?} {j}"
                );
            }
            assert_eq!(g.lane_of_centre_y(dir, 5.0), None);
            assert_eq!(g.lane_of_centre_y(dir, 21.0), None);
            assert_eq!(g.lane_of_centre_y(dir, 40.0), None);
        }
        // The leftmost lane's left edge (the median side) is outside the roadway.
        assert_eq!(g.lane_of_centre_y(DrivingDirection::Upper, 19.75), None);
        assert_eq!(g.lane_of_centre_y(DrivingDirection::Lower, 23.25), None);
    }

    #[test]
    fn left_is_towards_the_median() {
        let g = highway();
        let median = 21.5;
        for dir in DrivingDirection::BOTH {
            let right = (g.centre_y(dir, g.lane_centre(0)) - median).abs();
            let left = (g.centre_y(dir, g.lane_centre(2)) - median).abs();
            assert!(left < right, "{dir:?}");
            // y moves towards the median as l grows: y_sign points from right to left.
            let dy = g.centre_y(dir, 1.0) - g.centre_y(dir, 0.0);
            assert_eq!(dy, dir.y_sign());
        }
    }

    #[test]
    fn box_follows_the_direction_of_travel() {
        let g = highway();
        // Direction 2 enters at x = 0, its front is the box's right edge.
        assert_eq!(g.box_left_x(DrivingDirection::Lower, 4.5, 4.5), 0.0);
        // Direction 1 enters at x = 400, its front is the box's left edge.
        assert_eq!(g.box_left_x(DrivingDirection::Upper, 4.5, 4.5), 395.5);
    }
}
