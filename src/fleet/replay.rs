//! `spikelane fleet-replay`: a recording's vehicle states published to the partitioned input
//! subjects, frame by frame, at `speed` × real time (`0`: as fast as possible).
//!
//! Each state is one JSON line of the stdin schema with every field the worker needs,
//! `{"frame":F,"vehicle":"ID","lat":..,"lane":L,"lane_centre":..,"vx":..,"ax":..,"vy":..,"ay":..}`
//! (numbers as their shortest round-trip decimals, so they read back bit for bit), on the
//! subject of its vehicle's partition ([`super::partition`]); `ID` is the trajectory's name in
//! the file (`ID`, or `ID-k` for the k-th piece of a reused NGSIM id). The first states of a
//! trajectory, before its differentiator is warm, are not sent (their derivatives are not
//! defined yet): from its first warm state on, a vehicle's updates on the workers are those of
//! `spikelane stream --format F --input FILE` (default extraction parameters) bit for bit.
//!
//! A message holds up to `batch` states of one partition and one frame: every partition's
//! pending states are published when the frame ends, so no state waits for a later frame.

use super::partition::{partition_of, subject};
use crate::stream::record::write_str;
use crate::stream::signal::Stop;
use anyhow::bail;
use serde::Serialize;
use spikelane_datasets::features::FrameState;
use spikelane_datasets::replay::FrameOrder;
use spikelane_datasets::track::Trajectory;
use spikelane_fleet::Bus;
use std::time::{Duration, Instant};

/// How to publish.
#[derive(Debug, Clone)]
pub struct ReplayConfig {
    pub url: String,
    pub subject_in: String,
    pub partition_count: u32,
    /// Most states per message (at least 1).
    pub batch: usize,
    /// Multiple of real time; 0 = as fast as possible.
    pub speed: f64,
}

/// What was published.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ReplaySummary {
    pub states: u64,
    pub messages: u64,
    pub vehicles: u64,
    /// States before a trajectory's differentiator was warm (not sent).
    pub cold_states: u64,
    pub frames: u64,
    pub seconds: f64,
    pub states_per_second: f64,
    pub interrupted_by: Option<String>,
}

/// Publishes the states of `trajectories` (one recording: one frame clock) as the module docs
/// say; a stop request ends it after the current frame.
pub fn publish(
    cfg: &ReplayConfig,
    trajectories: &[Trajectory],
    stop: &Stop,
) -> anyhow::Result<ReplaySummary> {
    if !(cfg.speed.is_finite() && cfg.speed >= 0.0) {
        bail!(
            "--speed must be 0 (as fast as possible) or positive, got {}",
            cfg.speed
        );
    }
    let bus = Bus::connect(&cfg.url)?;
    let count = cfg.partition_count;
    let subjects: Vec<String> = (0..count).map(|p| subject(&cfg.subject_in, p)).collect();
    let home: Vec<u32> = trajectories
        .iter()
        .map(|t| partition_of(&t.vehicle, count))
        .collect();
    let mut pending: Vec<(Vec<u8>, usize)> = vec![(Vec::new(), 0); count as usize];
    let mut sum = ReplaySummary::default();
    let mut seen = vec![false; trajectories.len()];
    let rate = trajectories.first().map_or(10.0, |t| t.frame_rate);
    let first = trajectories.iter().map(Trajectory::first_frame).min();
    let started = Instant::now();
    let mut frame = None;
    let send = |p: usize, pending: &mut (Vec<u8>, usize), sum: &mut ReplaySummary| {
        if pending.1 > 0 {
            bus.publish(&subjects[p], std::mem::take(&mut pending.0))?;
            pending.1 = 0;
            sum.messages += 1;
        }
        anyhow::Ok(())
    };
    for f in FrameOrder::new(trajectories) {
        if frame != Some(f.frame) {
            for (p, pend) in pending.iter_mut().enumerate() {
                send(p, pend, &mut sum)?;
            }
            if stop.signal().is_some() {
                break;
            }
            frame = Some(f.frame);
            sum.frames += 1;
            if cfg.speed > 0.0 {
                let ahead = (f.frame - first.unwrap_or(f.frame)) as f64 / rate / cfg.speed;
                let due = Duration::from_secs_f64(ahead);
                while let Some(wait) = due.checked_sub(started.elapsed()) {
                    if stop.signal().is_some() {
                        break;
                    }
                    stop.sleep(wait);
                }
            }
        }
        if !f.state.warm {
            sum.cold_states += 1;
            continue;
        }
        let i = f.trajectory_index;
        if !std::mem::replace(&mut seen[i], true) {
            sum.vehicles += 1;
        }
        let p = home[i] as usize;
        write_state(&mut pending[p].0, &f.trajectory.vehicle, &f.state);
        pending[p].1 += 1;
        sum.states += 1;
        if pending[p].1 >= cfg.batch.max(1) {
            send(p, &mut pending[p], &mut sum)?;
        }
    }
    for (p, pend) in pending.iter_mut().enumerate() {
        send(p, pend, &mut sum)?;
    }
    bus.flush()?;
    sum.seconds = started.elapsed().as_secs_f64();
    sum.states_per_second = sum.states as f64 / sum.seconds.max(1e-9);
    sum.interrupted_by = stop.signal().map(Stop::name);
    Ok(sum)
}

/// Appends the JSON line of `vehicle`'s state `s` (see the module docs).
pub fn write_state(out: &mut Vec<u8>, vehicle: &str, s: &FrameState) {
    let mut int = itoa::Buffer::new();
    let mut float = ryu::Buffer::new();
    out.extend_from_slice(b"{\"frame\":");
    out.extend_from_slice(int.format(s.frame).as_bytes());
    out.extend_from_slice(b",\"vehicle\":");
    write_str(out, vehicle);
    out.extend_from_slice(b",\"lane\":");
    out.extend_from_slice(int.format(s.lane).as_bytes());
    for (key, v) in [
        (&b",\"lat\":"[..], s.lat),
        (b",\"lane_centre\":", s.lane_centre),
        (b",\"vx\":", s.vx),
        (b",\"ax\":", s.ax),
        (b",\"vy\":", s.vy),
        (b",\"ay\":", s.ay),
    ] {
        out.extend_from_slice(key);
        out.extend_from_slice(float.format(v).as_bytes());
    }
    out.extend_from_slice(b"}\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::source::{StateInput, parse_line};

    #[test]
    fn a_published_state_reads_back_as_the_same_state() {
        let s = FrameState {
            frame: 42,
            lat: -1.234_567_890_123,
            lane: 2,
            lane_centre: 1e-7,
            vx: 30.2,
            ax: -0.0,
            vy: 0.1 + 0.2,
            ay: 123_456.789,
            lon: None,
            warm: true,
        };
        let mut line = Vec::new();
        write_state(&mut line, "7-2", &s);
        assert_eq!(line.last(), Some(&b'\n'));
        let text = std::str::from_utf8(&line).unwrap();
        let parsed = parse_line(text.trim_end(), 1, 10.0).unwrap().unwrap();
        assert_eq!((parsed.vehicle.as_str(), parsed.frame), ("7-2", 42));
        let StateInput::Raw(o) = parsed.input else {
            panic!("raw fields expected: {text}")
        };
        let mut tracker = spikelane_datasets::features::FeatureTracker::new(6, 0.1);
        let back = tracker.push(&o);
        assert!(back.warm, "every derivative given: warm at once");
        for (a, b) in [
            (back.lat, s.lat),
            (back.lane_centre, s.lane_centre),
            (back.vx, s.vx),
            (back.ax, s.ax),
            (back.vy, s.vy),
            (back.ay, s.ay),
        ] {
            assert_eq!(a.to_bits(), b.to_bits(), "{text}");
        }
        assert_eq!(back.lane, s.lane);
    }
}
