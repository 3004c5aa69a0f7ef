//! From sampled vehicles to a highD recording: ids (1-based, in order of first appearance, then
//! by simulation key, as in highD), image coordinates, per-vehicle and per-recording meta, and
//! the ground-truth lane changes. The conventions (noise, derived columns,
//! meta values) are listed in the documentation of the `synth` module.

use super::config::{FRAME_PERIOD, FRAME_RATE, SynthConfig};
use super::geometry::{DrivingDirection, Geometry};
use super::mobil::Side;
use super::recording::{LaneChangeEvent, Recording, Track, VehicleClass, round2};
use super::traffic::{Sample, Vehicle};
use crate::highd::{RecordingMeta, TrackMeta, TrackRow};

/// A simulated vehicle with its direction, ready to become a track.
pub(crate) struct Sampled {
    pub dir: DrivingDirection,
    pub vehicle: Vehicle,
}

/// Builds recording `id` from the sampled vehicles of both directions.
pub(crate) fn build(
    cfg: &SynthConfig,
    id: u32,
    warm_up_steps: u64,
    mut vehicles: Vec<Sampled>,
) -> Recording {
    let g = cfg.geometry();
    vehicles.sort_by_key(|s| (s.vehicle.samples[0].frame, s.vehicle.key));
    let max_key = vehicles.iter().map(|s| s.vehicle.key).max().unwrap_or(0);
    let mut id_of_key = vec![0u32; max_key as usize + 1];
    for (n, s) in vehicles.iter().enumerate() {
        id_of_key[s.vehicle.key as usize] = n as u32 + 1;
    }
    let mut tracks = Vec::with_capacity(vehicles.len());
    let mut lane_changes = Vec::new();
    // Each vehicle's samples are dropped once they are rows.
    for (n, s) in vehicles.into_iter().enumerate() {
        let track_id = n as u32 + 1;
        let rows: Vec<TrackRow> = s
            .vehicle
            .samples
            .iter()
            .map(|smp| row(&g, &s, smp, track_id, &id_of_key))
            .collect();
        lane_changes.extend(events(&g, &s, track_id, warm_up_steps));
        tracks.push(Track {
            meta: track_meta(&s, &rows),
            rows,
        });
    }
    lane_changes.sort_by_key(|e| (e.frame, e.id));
    let meta = recording_meta(cfg, id, &g, &tracks);
    Recording {
        meta,
        tracks,
        lane_changes,
    }
}

fn row(g: &Geometry, s: &Sampled, smp: &Sample, id: u32, id_of_key: &[u32]) -> TrackRow {
    let (dir, d) = (s.dir, &s.vehicle.driver);
    let (xs, ys) = (dir.x_sign(), dir.y_sign());
    let x = g.box_left_x(dir, smp.u, d.length);
    let y = g.centre_y(dir, smp.lateral.position) - d.width / 2.0;
    let x_velocity = xs * smp.v;
    let y_velocity = ys * smp.lateral.speed;
    let x_acceleration = xs * smp.a;
    let y_acceleration = ys * smp.lateral.acceleration;
    let centre = smp.u - d.length / 2.0;
    let (dhw, thw, ttc, preceding_x_velocity) = smp.preceding.map_or((0.0, 0.0, 0.0, 0.0), |p| {
        let thw = if smp.v > 0.0 { p.gap / smp.v } else { 0.0 };
        let closing = smp.v - p.speed;
        let ttc = if closing > 0.0 { p.gap / closing } else { 0.0 };
        (p.gap, thw, ttc, xs * p.speed)
    });
    let n = smp.neighbours.map(|k| {
        if k == 0 {
            0
        } else {
            i64::from(id_of_key[k as usize])
        }
    });
    TrackRow {
        frame: i64::from(smp.frame),
        id: u64::from(id),
        x: round2(x),
        y: round2(y),
        width: round2(d.length),
        height: round2(d.width),
        x_velocity: round2(x_velocity),
        y_velocity: round2(y_velocity),
        x_acceleration: round2(x_acceleration),
        y_acceleration: round2(y_acceleration),
        front_sight_distance: round2(g.section_length - centre),
        back_sight_distance: round2(centre),
        dhw: round2(dhw),
        thw: round2(thw),
        ttc: round2(ttc),
        preceding_x_velocity: round2(preceding_x_velocity),
        preceding_id: n[0],
        following_id: n[1],
        left_preceding_id: n[2],
        left_alongside_id: n[3],
        left_following_id: n[4],
        right_preceding_id: n[5],
        right_alongside_id: n[6],
        right_following_id: n[7],
        lane_id: i64::from(g.lane_id(dir, smp.lane)),
    }
}

/// The smallest positive value of `f` over `rows`, or −1 if there is none.
fn min_positive(rows: &[TrackRow], f: impl Fn(&TrackRow) -> f64) -> f64 {
    rows.iter()
        .map(f)
        .filter(|&v| v > 0.0)
        .min_by(f64::total_cmp)
        .unwrap_or(-1.0)
}

fn track_meta(s: &Sampled, rows: &[TrackRow]) -> TrackMeta {
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    let speeds = rows.iter().map(|r| r.x_velocity.abs());
    let lane_changes = rows.windows(2).filter(|w| w[0].lane_id != w[1].lane_id);
    TrackMeta {
        id: first.id,
        width: first.width,
        height: first.height,
        initial_frame: first.frame,
        final_frame: last.frame,
        num_frames: rows.len() as u64,
        class: s.vehicle.driver.class.name().to_string(),
        driving_direction: s.dir.code(),
        traveled_distance: round2((last.x - first.x).abs()),
        min_x_velocity: speeds.clone().fold(f64::INFINITY, f64::min),
        max_x_velocity: speeds.clone().fold(f64::NEG_INFINITY, f64::max),
        mean_x_velocity: round2(speeds.sum::<f64>() / rows.len() as f64),
        min_dhw: min_positive(rows, |r| r.dhw),
        min_thw: min_positive(rows, |r| r.thw),
        min_ttc: min_positive(rows, |r| r.ttc),
        num_lane_changes: lane_changes.count() as i64,
    }
}

/// The frame of simulation time `t` (may lie outside the recording).
fn frame_of(t: f64, warm_up_steps: u64) -> i64 {
    (t / FRAME_PERIOD).round() as i64 - warm_up_steps as i64 + 1
}

/// The vehicle's lane changes whose crossing of the marking its track shows.
fn events(g: &Geometry, s: &Sampled, id: u32, warm_up_steps: u64) -> Vec<LaneChangeEvent> {
    let samples = &s.vehicle.samples;
    s.vehicle
        .manoeuvres
        .iter()
        .filter_map(|m| {
            let (start, end) = (
                frame_of(m.start, warm_up_steps),
                frame_of(m.start + m.duration, warm_up_steps),
            );
            let k = (1..samples.len()).find(|&k| {
                let f = samples[k].frame as i64;
                f > start && f <= end && samples[k - 1].lane == m.from && samples[k].lane == m.to
            })?;
            let stay = samples[k..].iter().take_while(|x| x.lane == m.to).count();
            Some(LaneChangeEvent {
                id,
                frame: samples[k].frame,
                side: if m.to > m.from {
                    Side::Left
                } else {
                    Side::Right
                },
                driving_direction: s.dir,
                from_lane_id: g.lane_id(s.dir, m.from),
                to_lane_id: g.lane_id(s.dir, m.to),
                start_frame: start,
                end_frame: end,
                duration: m.duration,
                peak_lateral_speed: m.peak_speed(g.lane_width),
                frames_in_new_lane: stay as u32,
            })
        })
        .collect()
}

fn recording_meta(cfg: &SynthConfig, id: u32, g: &Geometry, tracks: &[Track]) -> RecordingMeta {
    let trucks = tracks
        .iter()
        .filter(|t| t.meta.class == VehicleClass::Truck.name())
        .count() as u64;
    let frames: u64 = tracks.iter().map(|t| t.meta.num_frames).sum();
    // Recordings follow each other from 08:00 on, each starting on a whole minute.
    let start_minutes = 8 * 60 + (id - 1) as u64 * cfg.minutes.ceil() as u64;
    RecordingMeta {
        id,
        frame_rate: f64::from(FRAME_RATE),
        location_id: 0,
        speed_limit: -1.0,
        month: "01.2026".to_string(),
        week_day: "Mon".to_string(),
        start_time: format!("{:02}:{:02}", (start_minutes / 60) % 24, start_minutes % 60),
        duration: round2(cfg.frames() as f64 * FRAME_PERIOD),
        total_driven_distance: round2(tracks.iter().map(|t| t.meta.traveled_distance).sum()),
        total_driven_time: round2(frames as f64 * FRAME_PERIOD),
        num_vehicles: tracks.len() as u64,
        num_cars: tracks.len() as u64 - trucks,
        num_trucks: trucks,
        upper_lane_markings: g.upper_markings(),
        lower_lane_markings: g.lower_markings(),
    }
}
