//! The traffic simulation of one carriageway (one driving direction), in the driver's frame.
//!
//! Each step of `FRAME_PERIOD` seconds: Poisson arrivals join per-lane entry queues; a queued
//! vehicle enters at the road's start once the gap to the last vehicle in its lane is at least
//! `s0 + v T`; every vehicle gets its IDM acceleration (a vehicle changing lanes occupies both
//! lanes and follows the nearer constraint of the two leaders); MOBIL decides lane changes in a
//! fixed order (each decided change occupies the target lane at once, so two vehicles cannot
//! claim the same gap); vehicles inside the recorded section are sampled; then positions and
//! speeds advance ballistically (`v' = max(0, v + a dt)`, `s' = s + v dt + a dt²/2`, stopping
//! exactly where the speed reaches zero), manoeuvres end, and vehicles past the road's end leave.
//! A vehicle may not start a lane change during one, nor for 2 to 6 s after one.

use super::config::{FRAME_PERIOD, SynthConfig};
use super::geometry::{DrivingDirection, Geometry};
use super::idm::{IdmParams, Leader};
use super::lateral::{LateralState, Manoeuvre, Wander};
use super::mobil::{Accelerations, MobilParams, Side};
use super::recording::{VehicleClass, round2};
use super::tracking::{PositionError, TrackingNoise};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp, Normal};
use std::collections::VecDeque;

/// Seconds after a lane change during which no new one starts: drawn from this range.
const COOLDOWN_SECONDS: (f64, f64) = (2.0, 6.0);
/// Beyond this gap (m) a vehicle enters at its desired speed rather than its leader's.
const FREE_ENTRY_GAP: f64 = 150.0;

/// A driver and its vehicle: dimensions and behaviour, fixed for the whole trip.
#[derive(Debug, Clone)]
pub(crate) struct Driver {
    pub class: VehicleClass,
    pub length: f64,
    pub width: f64,
    pub idm: IdmParams,
    pub mobil: MobilParams,
    /// Lanes `0..lanes_allowed` may be used (trucks keep off the leftmost lane of 3+ lanes).
    pub lanes_allowed: usize,
    pub wander: Wander,
}

/// The uniform ranges (and fixed values) of one vehicle class's parameters.
struct ClassParams {
    length: (f64, f64),
    width: (f64, f64),
    time_headway: (f64, f64),
    max_acceleration: (f64, f64),
    comfortable_deceleration: (f64, f64),
    jam_distance: (f64, f64),
    politeness: (f64, f64),
    threshold: f64,
    safe_deceleration: f64,
}

const CAR: ClassParams = ClassParams {
    length: (3.8, 5.2),
    width: (1.7, 2.1),
    time_headway: (1.0, 1.8),
    max_acceleration: (1.0, 2.0),
    comfortable_deceleration: (1.5, 2.5),
    jam_distance: (1.5, 2.5),
    politeness: (0.1, 0.5),
    threshold: 0.1,
    safe_deceleration: 4.0,
};

const TRUCK: ClassParams = ClassParams {
    length: (10.0, 18.5),
    width: (2.4, 2.6),
    time_headway: (1.5, 2.2),
    max_acceleration: (0.4, 0.8),
    comfortable_deceleration: (1.0, 2.0),
    jam_distance: (2.5, 3.5),
    politeness: (0.2, 0.6),
    threshold: 0.2,
    safe_deceleration: 3.0,
};

/// The keep-right bias of every driver (m/s²).
const KEEP_RIGHT_BIAS: f64 = 0.3;

impl Driver {
    /// Draws a driver of `class`, uniformly within its [`ClassParams`]. Desired speed: cars
    /// `N(33, 3.5)` clipped to 28–40 m/s, trucks uniform in 22–25 m/s; `δ = 4` for all. Wander:
    /// two components of amplitude up to `wander_amplitude`, periods 10–40 s, random phases.
    fn sample(
        rng: &mut ChaCha8Rng,
        class: VehicleClass,
        lanes: usize,
        wander_amplitude: f64,
    ) -> Driver {
        let c = match class {
            VehicleClass::Car => &CAR,
            VehicleClass::Truck => &TRUCK,
        };
        let desired_speed = match class {
            VehicleClass::Car => {
                let n: Normal<f64> = Normal::new(33.0, 3.5).expect("valid normal");
                n.sample(rng).clamp(28.0, 40.0)
            }
            VehicleClass::Truck => rng.random_range(22.0..=25.0),
        };
        let mut u = |(lo, hi): (f64, f64)| rng.random_range(lo..=hi);
        let (length, width) = (u(c.length), u(c.width));
        let idm = IdmParams {
            desired_speed,
            time_headway: u(c.time_headway),
            max_acceleration: u(c.max_acceleration),
            comfortable_deceleration: u(c.comfortable_deceleration),
            jam_distance: u(c.jam_distance),
            exponent: 4.0,
        };
        let mobil = MobilParams {
            politeness: u(c.politeness),
            threshold: c.threshold,
            keep_right_bias: KEEP_RIGHT_BIAS,
            safe_deceleration: c.safe_deceleration,
        };
        let tau = std::f64::consts::TAU;
        let wander = Wander {
            amplitude: [u((0.0, wander_amplitude)), u((0.0, wander_amplitude))],
            angular_frequency: [tau / u((10.0, 40.0)), tau / u((10.0, 40.0))],
            phase: [u((0.0, tau)), u((0.0, tau))],
        };
        let lanes_allowed = if class == VehicleClass::Truck && lanes >= 3 {
            lanes - 1
        } else {
            lanes
        };
        Driver {
            class,
            length,
            width,
            idm,
            mobil,
            lanes_allowed,
            wander,
        }
    }
}

/// What the recorder keeps of a vehicle at one frame: the tracker's estimate, driver frame.
#[derive(Debug, Clone)]
pub(crate) struct Sample {
    pub frame: u32,
    /// Front bumper, from the section's start (m).
    pub u: f64,
    pub v: f64,
    pub a: f64,
    /// Lateral position of the centre from the roadway's right edge, and its derivatives.
    pub lateral: LateralState,
    /// The lane (0 = rightmost) containing the estimated centre.
    pub lane: usize,
    /// Keys (0 = none) of: preceding, following, left preceding, left alongside, left following,
    /// right preceding, right alongside, right following, among vehicles in the section.
    pub neighbours: [u32; 8],
    /// Net gap to the preceding vehicle and its speed.
    pub preceding: Option<Leader>,
}

/// The tracker's estimate of a vehicle's state at one frame.
struct Estimate {
    u: f64,
    v: f64,
    a: f64,
    lateral: LateralState,
    lane: usize,
}

/// One vehicle on the simulated road.
#[derive(Debug, Clone)]
pub(crate) struct Vehicle {
    /// Unique over the recording (odd for direction 1, even for direction 2), never 0.
    pub key: u32,
    pub driver: Driver,
    /// Front bumper from the road's start (m).
    pub s: f64,
    pub v: f64,
    pub a: f64,
    /// The lane it is in, or leaving during a manoeuvre.
    pub lane: usize,
    pub manoeuvre: Option<Manoeuvre>,
    /// Every manoeuvre it started, in order.
    pub manoeuvres: Vec<Manoeuvre>,
    /// No lane change starts before this time (s).
    pub free_after: f64,
    /// Its current tracking error, once it is in the section.
    pub tracking: Option<PositionError>,
    pub samples: Vec<Sample>,
}

impl Vehicle {
    /// Lateral position and derivatives at time `t`.
    fn lateral(&self, t: f64, g: &Geometry) -> LateralState {
        let centre = LateralState {
            position: g.lane_centre(self.lane),
            ..LateralState::default()
        };
        let manoeuvre = self
            .manoeuvre
            .map_or(LateralState::default(), |m| m.offset(t, g.lane_width));
        centre + self.driver.wander.at(t) + manoeuvre
    }

    /// The lanes it occupies: its own and, during a manoeuvre, the target.
    fn lanes(&self) -> impl Iterator<Item = usize> + '_ {
        std::iter::once(self.lane).chain(self.manoeuvre.map(|m| m.to))
    }
}

/// One driving direction's road, vehicles and random stream.
pub(crate) struct Carriageway {
    dir: DrivingDirection,
    geometry: Geometry,
    section_start: f64,
    road_end: f64,
    truck_share: f64,
    wander_amplitude: f64,
    duration_range: (f64, f64),
    arrivals: Exp<f64>,
    rng: ChaCha8Rng,
    noise: TrackingNoise,
    noise_rng: ChaCha8Rng,
    next_arrival: f64,
    next_key: u32,
    arrived: usize,
    queues: Vec<VecDeque<Driver>>,
    active: Vec<Vehicle>,
    /// Vehicles that left the road after being sampled, in the order they left.
    pub finished: Vec<Vehicle>,
    /// Per lane, the indices into `active` of its occupants, front first.
    occupancy: Vec<Vec<usize>>,
    accel: Vec<f64>,
}

impl Carriageway {
    /// An empty road for direction `dir`, drawing the traffic from `rng` and the tracking noise
    /// from `noise_rng`.
    pub fn new(
        cfg: &SynthConfig,
        dir: DrivingDirection,
        mut rng: ChaCha8Rng,
        noise_rng: ChaCha8Rng,
    ) -> Self {
        let lanes = cfg.lanes_per_direction;
        let arrivals = Exp::new(cfg.flow_per_direction / 3600.0).expect("validated positive flow");
        let next_arrival = arrivals.sample(&mut rng);
        Carriageway {
            dir,
            geometry: cfg.geometry(),
            section_start: cfg.upstream_length,
            road_end: cfg.upstream_length + cfg.section_length + cfg.downstream_length,
            truck_share: cfg.truck_share,
            wander_amplitude: cfg.wander_amplitude,
            duration_range: cfg.manoeuvre_duration_range(),
            arrivals,
            rng,
            noise: TrackingNoise::new(cfg),
            noise_rng,
            next_arrival,
            next_key: dir.code() as u32,
            arrived: 0,
            queues: vec![VecDeque::new(); lanes],
            active: Vec::new(),
            finished: Vec::new(),
            occupancy: vec![Vec::new(); lanes],
            accel: Vec::new(),
        }
    }

    /// Vehicles waiting to enter (demand the road could not take yet).
    pub fn queued(&self) -> usize {
        self.queues.iter().map(VecDeque::len).sum()
    }

    /// Vehicles that have arrived so far (entered or queued).
    pub fn arrived(&self) -> usize {
        self.arrived
    }

    /// Ends the simulation: vehicles still on the road that were sampled join `finished`.
    pub fn finish(&mut self) {
        let active = std::mem::take(&mut self.active);
        self.finished
            .extend(active.into_iter().filter(|v| !v.samples.is_empty()));
    }

    /// Advances from time `t` to `t + FRAME_PERIOD`, sampling the section as `frame` if given.
    pub fn step(&mut self, t: f64, frame: Option<u32>) {
        self.arrive(t);
        self.build_occupancy();
        self.enter(t);
        self.compute_accelerations();
        self.decide_lane_changes(t);
        if let Some(f) = frame {
            self.sample_section(t, f);
        }
        self.advance(t + FRAME_PERIOD);
    }

    fn arrive(&mut self, t: f64) {
        let lanes = self.geometry.lanes;
        while self.next_arrival <= t {
            let class = if self.rng.random_bool(self.truck_share) {
                VehicleClass::Truck
            } else {
                VehicleClass::Car
            };
            let driver = Driver::sample(&mut self.rng, class, lanes, self.wander_amplitude);
            // Trucks arrive mostly on the right lane; cars on any lane, the right one (where the
            // trucks are) half as often as each other.
            let lane = match class {
                VehicleClass::Truck if self.rng.random_bool(0.85) => 0,
                VehicleClass::Truck => 1.min(driver.lanes_allowed - 1),
                VehicleClass::Car => {
                    let weight = |j: usize| if j == 0 { 0.5 } else { 1.0 };
                    let total: f64 = (0..lanes).map(weight).sum();
                    let mut pick = self.rng.random_range(0.0..total);
                    (0..lanes)
                        .find(|&j| {
                            pick -= weight(j);
                            pick < 0.0
                        })
                        .unwrap_or(lanes - 1)
                }
            };
            self.queues[lane].push_back(driver);
            self.arrived += 1;
            self.next_arrival += self.arrivals.sample(&mut self.rng);
        }
    }

    /// Whether vehicle `o` is ahead of vehicle `i` (front first; ties by key).
    fn ahead(&self, o: usize, i: usize) -> bool {
        let (a, b) = (&self.active[o], &self.active[i]);
        a.s > b.s || (a.s == b.s && a.key < b.key)
    }

    fn build_occupancy(&mut self) {
        let mut occupancy = std::mem::take(&mut self.occupancy);
        for list in &mut occupancy {
            list.clear();
        }
        for (i, v) in self.active.iter().enumerate() {
            for lane in v.lanes() {
                occupancy[lane].push(i);
            }
        }
        for list in &mut occupancy {
            list.sort_by(|&a, &b| {
                let (va, vb) = (&self.active[a], &self.active[b]);
                vb.s.total_cmp(&va.s).then(va.key.cmp(&vb.key))
            });
        }
        self.occupancy = occupancy;
    }

    /// Queued vehicles enter at `s = 0` where the gap allows it.
    fn enter(&mut self, t: f64) {
        for lane in 0..self.geometry.lanes {
            let Some(driver) = self.queues[lane].front() else {
                continue;
            };
            let last = self.occupancy[lane].last().map(|&i| &self.active[i]);
            let (gap, leader_speed) = last.map_or((f64::INFINITY, f64::INFINITY), |l| {
                (l.s - l.driver.length, l.v)
            });
            let speed = if gap > FREE_ENTRY_GAP {
                driver.idm.desired_speed
            } else {
                driver.idm.desired_speed.min(leader_speed)
            };
            if gap < driver.idm.jam_distance + speed * driver.idm.time_headway {
                continue;
            }
            let driver = self.queues[lane].pop_front().expect("front exists");
            let key = self.next_key;
            self.next_key += 2;
            let free_after = t + self
                .rng
                .random_range(COOLDOWN_SECONDS.0..=COOLDOWN_SECONDS.1);
            self.occupancy[lane].push(self.active.len());
            self.active.push(Vehicle {
                key,
                driver,
                s: 0.0,
                v: speed,
                a: 0.0,
                lane,
                manoeuvre: None,
                manoeuvres: Vec::new(),
                free_after,
                tracking: None,
                samples: Vec::new(),
            });
        }
    }

    /// The leader of `follower` in `leader` (by index), as the IDM sees it.
    fn leader(&self, follower: usize, leader: Option<usize>) -> Option<Leader> {
        leader.map(|l| {
            let (f, l) = (&self.active[follower], &self.active[l]);
            Leader {
                gap: l.s - l.driver.length - f.s,
                speed: l.v,
            }
        })
    }

    /// The IDM acceleration of `follower` behind `leader`.
    fn idm(&self, follower: usize, leader: Option<usize>) -> f64 {
        let f = &self.active[follower];
        f.driver
            .idm
            .acceleration(f.v, self.leader(follower, leader))
    }

    /// Position at which `i` sits (or would sit) in lane `lane`'s occupancy list.
    fn position_in(&self, lane: usize, i: usize) -> usize {
        self.occupancy[lane].partition_point(|&o| self.ahead(o, i))
    }

    /// The occupant of `lane` just ahead of vehicle `i`.
    fn leader_in(&self, lane: usize, i: usize) -> Option<usize> {
        let pos = self.position_in(lane, i);
        pos.checked_sub(1).map(|p| self.occupancy[lane][p])
    }

    fn compute_accelerations(&mut self) {
        let accel: Vec<f64> = (0..self.active.len())
            .map(|i| {
                self.active[i]
                    .lanes()
                    .map(|lane| self.idm(i, self.leader_in(lane, i)))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        for (v, &a) in self.active.iter_mut().zip(&accel) {
            v.a = a;
        }
        self.accel = accel;
    }

    /// MOBIL's margin for vehicle `i` moving to the adjacent `target` lane, if the change is safe.
    fn mobil_margin(&self, i: usize, target: usize, side: Side) -> Option<f64> {
        let c = &self.active[i];
        let list = &self.occupancy[target];
        let pos = self.position_in(target, i);
        let lead = pos.checked_sub(1).map(|p| list[p]);
        let follow = list.get(pos).copied();
        if let Some(l) = self.leader(i, lead)
            && l.gap <= 0.0
        {
            return None;
        }
        if let Some(f) = follow
            && self.leader(f, Some(i)).is_some_and(|l| l.gap <= 0.0)
        {
            return None;
        }
        let own = &self.occupancy[c.lane];
        let own_pos = self.position_in(c.lane, i);
        let old_lead = own_pos.checked_sub(1).map(|p| own[p]);
        let old_follow = own.get(own_pos + 1).copied();
        let acc = Accelerations {
            changer: (self.accel[i], self.idm(i, lead)),
            new_follower: follow.map_or((0.0, 0.0), |f| (self.idm(f, lead), self.idm(f, Some(i)))),
            old_follower: old_follow.map_or((0.0, 0.0), |o| {
                (self.idm(o, Some(i)), self.idm(o, old_lead))
            }),
        };
        c.driver.mobil.margin(side, &acc)
    }

    fn decide_lane_changes(&mut self, t: f64) {
        for i in 0..self.active.len() {
            let c = &self.active[i];
            let on_road = c.s - c.driver.length >= 0.0 && c.s < self.road_end;
            if c.manoeuvre.is_some() || t < c.free_after || !on_road {
                continue;
            }
            let lane = c.lane;
            let candidates = [
                (lane + 1 < c.driver.lanes_allowed).then_some((lane + 1, Side::Left)),
                lane.checked_sub(1).map(|r| (r, Side::Right)),
            ];
            let best = candidates
                .into_iter()
                .flatten()
                .filter_map(|(target, side)| {
                    self.mobil_margin(i, target, side)
                        .filter(|&m| m > 0.0)
                        .map(|m| (m, target))
                })
                .max_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((_, target)) = best {
                let (lo, hi) = self.duration_range;
                let duration = self.rng.random_range(lo..=hi);
                let m = Manoeuvre {
                    from: lane,
                    to: target,
                    start: t,
                    duration,
                };
                let pos = self.position_in(target, i);
                self.occupancy[target].insert(pos, i);
                let c = &mut self.active[i];
                c.manoeuvre = Some(m);
                c.manoeuvres.push(m);
            }
        }
    }

    /// Samples every vehicle whose bounding box lies wholly inside the section: the tracker's
    /// estimate of its state, its lane (from the estimated centre) and its neighbours (among the
    /// sampled vehicles, by estimated lanes and positions).
    fn sample_section(&mut self, t: f64, frame: u32) {
        let g = self.geometry.clone();
        let mut est: Vec<(usize, Estimate)> = Vec::new();
        for i in 0..self.active.len() {
            let v = &self.active[i];
            let u = v.s - self.section_start;
            if u - v.driver.length < 0.0 || u > g.section_length {
                continue;
            }
            let lat = v.lateral(t, &g);
            let n = &self.noise;
            let rng = &mut self.noise_rng;
            let error = n.position_error(rng, v.tracking);
            let lateral = LateralState {
                position: lat.position + error[1],
                speed: lat.speed + n.velocity_error(rng),
                acceleration: lat.acceleration + n.acceleration_error(rng),
            };
            // The lane of the centre as the files will say it (y and height rounded).
            let width = v.driver.width;
            let y = round2(g.centre_y(self.dir, lateral.position) - width / 2.0);
            let lane = g
                .lane_of_centre_y(self.dir, y + round2(width) / 2.0)
                .unwrap_or_else(|| g.lane_index(lateral.position));
            let e = Estimate {
                u: u + error[0],
                v: (v.v + n.velocity_error(rng)).max(0.0),
                a: v.a + n.acceleration_error(rng),
                lane,
                lateral,
            };
            self.active[i].tracking = Some(error);
            est.push((i, e));
        }
        // Per lane, front first: indices into `est`.
        let mut by_lane: Vec<Vec<usize>> = vec![Vec::new(); g.lanes];
        for (k, (_, e)) in est.iter().enumerate() {
            by_lane[e.lane].push(k);
        }
        for list in &mut by_lane {
            list.sort_by(|&a, &b| est[b].1.u.total_cmp(&est[a].1.u));
        }
        let key = |k: usize| self.active[est[k].0].key;
        let len = |k: usize| self.active[est[k].0].driver.length;
        let mut samples = Vec::with_capacity(est.len());
        for (k, (i, e)) in est.iter().enumerate() {
            let list = &by_lane[e.lane];
            let pos = list.iter().position(|&o| o == k).expect("listed");
            let preceding = pos.checked_sub(1).map(|p| list[p]);
            let following = list.get(pos + 1).copied();
            let (front, rear) = (e.u, e.u - len(k));
            // Preceding (wholly ahead), alongside (overlapping, nearest centre), following
            // (wholly behind) in an adjacent lane.
            let side = |lane: Option<usize>| -> [u32; 3] {
                let Some(lane) = lane.filter(|&l| l < g.lanes) else {
                    return [0; 3];
                };
                let mut best = [None::<(f64, usize)>; 3];
                for &o in &by_lane[lane] {
                    let (o_front, o_rear) = (est[o].1.u, est[o].1.u - len(o));
                    let (slot, dist) = if o_rear >= front {
                        (0, o_rear - front)
                    } else if o_front <= rear {
                        (2, rear - o_front)
                    } else {
                        (1, ((o_front + o_rear) - (front + rear)).abs())
                    };
                    if best[slot].is_none_or(|(d, _)| dist < d) {
                        best[slot] = Some((dist, o));
                    }
                }
                best.map(|b| b.map_or(0, |(_, o)| key(o)))
            };
            let left = side(Some(e.lane + 1));
            let right = side(e.lane.checked_sub(1));
            samples.push((
                *i,
                Sample {
                    frame,
                    u: e.u,
                    v: e.v,
                    a: e.a,
                    lateral: e.lateral,
                    lane: e.lane,
                    neighbours: [
                        preceding.map_or(0, key),
                        following.map_or(0, key),
                        left[0],
                        left[1],
                        left[2],
                        right[0],
                        right[1],
                        right[2],
                    ],
                    preceding: preceding.map(|p| Leader {
                        gap: est[p].1.u - len(p) - e.u,
                        speed: est[p].1.v,
                    }),
                },
            ));
        }
        for (i, s) in samples {
            self.active[i].samples.push(s);
        }
    }

    fn advance(&mut self, t_next: f64) {
        let dt = FRAME_PERIOD;
        for v in &mut self.active {
            let v_next = v.v + v.a * dt;
            if v_next >= 0.0 {
                v.s += v.v * dt + 0.5 * v.a * dt * dt;
                v.v = v_next;
            } else {
                v.s -= v.v * v.v / (2.0 * v.a);
                v.v = 0.0;
            }
            if let Some(m) = v.manoeuvre
                && m.is_done(t_next)
            {
                v.lane = m.to;
                v.manoeuvre = None;
                v.free_after = t_next
                    + self
                        .rng
                        .random_range(COOLDOWN_SECONDS.0..=COOLDOWN_SECONDS.1);
            }
        }
        let road_end = self.road_end;
        let (gone, stay): (Vec<Vehicle>, Vec<Vehicle>) = std::mem::take(&mut self.active)
            .into_iter()
            .partition(|v| v.s - v.driver.length > road_end);
        self.active = stay;
        self.finished
            .extend(gone.into_iter().filter(|v| !v.samples.is_empty()));
    }

    /// Net gaps between consecutive occupants of every lane (for the collision check).
    #[cfg(test)]
    pub fn gaps(&mut self) -> Vec<f64> {
        self.build_occupancy();
        self.occupancy
            .iter()
            .flat_map(|list| {
                list.windows(2).map(|w| {
                    let (a, b) = (&self.active[w[0]], &self.active[w[1]]);
                    a.s - a.driver.length - b.s
                })
            })
            .collect()
    }

    /// The direction it simulates.
    pub fn direction(&self) -> DrivingDirection {
        self.dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn road(flow: f64, seed: u64) -> Carriageway {
        let cfg = SynthConfig {
            flow_per_direction: flow,
            ..SynthConfig::default()
        };
        Carriageway::new(
            &cfg,
            DrivingDirection::Lower,
            ChaCha8Rng::seed_from_u64(seed),
            ChaCha8Rng::seed_from_u64(seed + 100),
        )
    }

    #[test]
    fn dense_traffic_never_collides() {
        for (flow, seed) in [(3000.0, 1), (5000.0, 2)] {
            let mut r = road(flow, seed);
            let mut changes = 0;
            for k in 0..(240.0 / FRAME_PERIOD) as u64 {
                r.step(k as f64 * FRAME_PERIOD, None);
                if let Some(g) = r.gaps().into_iter().reduce(f64::min) {
                    assert!(g > 0.0, "flow {flow}: gap {g} at step {k}");
                }
                changes = r.active.iter().map(|v| v.manoeuvres.len()).sum::<usize>();
            }
            assert!(changes > 10, "flow {flow}: only {changes} lane changes");
        }
    }

    #[test]
    fn trucks_keep_off_the_leftmost_lane_and_speeds_stay_physical() {
        let mut r = road(3000.0, 3);
        for k in 0..(180.0 / FRAME_PERIOD) as u64 {
            r.step(k as f64 * FRAME_PERIOD, None);
            for v in &r.active {
                if v.driver.class == VehicleClass::Truck {
                    assert!(v.lanes().all(|l| l < 2), "truck in the left lane");
                }
                assert!(v.v >= 0.0 && v.v <= 41.0, "speed {}", v.v);
            }
        }
    }

    #[test]
    fn a_lone_vehicle_accelerates_to_its_desired_speed() {
        let cfg = SynthConfig {
            flow_per_direction: 0.1,
            downstream_length: 10_000.0,
            ..SynthConfig::default()
        };
        let mut r = Carriageway::new(
            &cfg,
            DrivingDirection::Upper,
            ChaCha8Rng::seed_from_u64(5),
            ChaCha8Rng::seed_from_u64(6),
        );
        r.next_arrival = 0.0;
        r.step(0.0, None);
        r.active[0].v = 5.0;
        let mut last = 5.0;
        for k in 1..(150.0 / FRAME_PERIOD) as u64 {
            r.step(k as f64 * FRAME_PERIOD, None);
            let v = r.active[0].v;
            assert!(v >= last, "a free vehicle never slows down");
            last = v;
        }
        let v = &r.active[0];
        assert!((v.v - v.driver.idm.desired_speed).abs() < 0.1, "{}", v.v);
    }
}
