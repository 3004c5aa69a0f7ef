//! The embedded synthetic highway (DESIGN §2.1): a seeded simulator of two carriageways of
//! several lanes (three by default), written as complete highD recordings so that the highD
//! reader is exercised exactly as on real files.
//!
//! - **Car following**: the IDM ([`idm`]), with heterogeneous drivers: cars `v0` 28–40 m/s,
//!   trucks 22–25 m/s, longer headways and lengths for trucks, 20 % trucks by default; trucks
//!   keep off the leftmost lane of three or more.
//! - **Lane changes**: MOBIL with a keep-right bias ([`mobil`]); once decided, a minimum-jerk
//!   lateral manoeuvre ([`lateral`]) whose duration is drawn uniformly from
//!   [`SynthConfig::manoeuvre_duration_range`]: 3–7 s, with the lower end raised so that the
//!   peak lateral speed `15 w / (8 T)` is at most 1.5 m/s (so 4.69–7 s and 1.0–1.5 m/s for a
//!   3.75 m lane). During the manoeuvre the vehicle occupies both lanes (followers in the target
//!   lane react to it at once); no new change starts during one nor for 2–6 s after it.
//!   `laneId` switches when the (written) centre crosses the marking. Not modelled: on-ramps,
//!   the ban on overtaking on the right, aborted lane changes.
//! - **Road**: `upstream_length` of road where vehicles enter (Poisson arrivals per direction,
//!   queued until the gap allows), then the recorded `section_length` (400 m, highD's camera),
//!   then `downstream_length` so that leaving vehicles still have traffic ahead. Recording starts
//!   after `warm_up_seconds`; a track is the span during which a vehicle's bounding box lies
//!   wholly inside the section.
//! - **Tracking noise** (module `tracking`): the files hold a tracker's estimate of the true
//!   state. Positions along and across the road carry a slowly drifting error (AR(1), σ = 3 cm,
//!   correlation time 1 s by default, like the error of a smoothed track: the estimated centre
//!   crosses a marking once, without chattering); speeds and accelerations carry white noise
//!   (σ = 0.02 m/s and 0.05 m/s²), as highD's come from a smoother rather than from differencing
//!   raw positions. Every derived column (`laneId`, neighbour ids, `dhw`, `thw`, `ttc`,
//!   `precedingXVelocity`, sight distances) is computed from that estimate, so `laneId` is
//!   exactly the lane of `y + height/2` between the markings (up to the files' 1 cm rounding).
//!   `dhw` is the net gap (front bumper to the preceding vehicle's rear bumper),
//!   `thw = dhw / v`, `ttc = dhw / (v − v_preceding)` when closing in and 0 otherwise; sight
//!   distances run from the vehicle's centre to the section's ends. tracksMeta speeds are
//!   magnitudes; `minDHW`, `minTHW`, `minTTC` are −1 when never defined. recordingMeta:
//!   `locationId` 0 (synthetic), `speedLimit` −1 (none), recordings start at 08:00 and follow
//!   each other.
//! - **Neighbours**: among vehicles inside the section at that frame; in an adjacent lane a
//!   vehicle whose extent along the road overlaps the ego's is alongside (the nearest centre if
//!   several), otherwise the nearest wholly ahead is preceding and the nearest wholly behind is
//!   following.
//! - **Coordinates and lane numbers**: see [`geometry`]. `drivingDirection` 1 = upper roadway
//!   towards −x, 2 = lower roadway towards +x; with three lanes the `laneId`s are 2, 3, 4 (upper,
//!   top to bottom) and 6, 7, 8 (lower); the leftmost lane of each direction is the one next to
//!   the median (4 and 6).
//! - **Determinism**: recording `r` draws its traffic from ChaCha8 streams `4r` (direction 1) and
//!   `4r + 1` (direction 2) and its tracking noise from streams `4r + 2` and `4r + 3` of
//!   [`SynthConfig::seed`] (so the noise settings leave the traffic unchanged); the two
//!   directions are simulated on two threads, which changes nothing: same seed, same bytes.
//!
//! [`generate`] returns the recordings with their ground-truth [`LaneChangeEvent`]s (those whose
//! crossing of the marking lies inside a track); [`write_highd`] writes one recording.

pub mod config;
pub mod geometry;
pub mod highd_csv;
pub mod idm;
pub mod lateral;
pub mod mobil;
mod record;
pub mod recording;
mod tracking;
mod traffic;

pub use config::{ConfigError, FRAME_PERIOD, FRAME_RATE, SynthConfig};
pub use geometry::{DrivingDirection, Geometry};
pub use highd_csv::{highd_paths, write_highd};
pub use mobil::Side;
pub use recording::{LaneChangeCounts, LaneChangeEvent, Recording, Track, VehicleClass};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use record::Sampled;
use traffic::Carriageway;

/// Generates every recording of `cfg`, numbered 1, 2, ...
pub fn generate(cfg: &SynthConfig) -> Result<Vec<Recording>, ConfigError> {
    cfg.validate()?;
    Ok((1..=cfg.recordings)
        .map(|id| generate_recording(cfg, id))
        .collect())
}

fn stream(cfg: &SynthConfig, recording: u32, k: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    rng.set_stream(4 * recording as u64 + k);
    rng
}

fn warm_up_steps(cfg: &SynthConfig) -> u64 {
    (cfg.warm_up_seconds * FRAME_RATE as f64).round() as u64
}

/// Simulates one direction for the warm-up and the recorded frames.
fn simulate(cfg: &SynthConfig, id: u32, dir: DrivingDirection) -> Carriageway {
    let warm = warm_up_steps(cfg);
    let frames = cfg.frames() as u64;
    let k = dir.code() as u64 - 1;
    let mut road = Carriageway::new(cfg, dir, stream(cfg, id, k), stream(cfg, id, 2 + k));
    for k in 0..warm + frames {
        let frame = (k >= warm).then(|| (k - warm + 1) as u32);
        road.step(k as f64 * FRAME_PERIOD, frame);
    }
    let (queued, arrived) = (road.queued(), road.arrived());
    if queued * 20 > arrived {
        tracing::warn!(
            "direction {}: {queued} of {arrived} arrivals could not enter the road: \
             the demand exceeds what the entry can take",
            dir.code()
        );
    }
    road.finish();
    road
}

/// Generates recording `id` of a validated `cfg`.
fn generate_recording(cfg: &SynthConfig, id: u32) -> Recording {
    let (upper, lower) = std::thread::scope(|s| {
        let upper = s.spawn(|| simulate(cfg, id, DrivingDirection::Upper));
        let lower = simulate(cfg, id, DrivingDirection::Lower);
        (upper.join().expect("simulation thread"), lower)
    });
    let vehicles: Vec<Sampled> = [upper, lower]
        .into_iter()
        .flat_map(|road| {
            let dir = road.direction();
            road.finished
                .into_iter()
                .map(move |vehicle| Sampled { dir, vehicle })
        })
        .collect();
    let rec = record::build(cfg, id, warm_up_steps(cfg), vehicles);
    let counts = LaneChangeCounts::of(&rec.lane_changes);
    tracing::info!(
        "synthetic recording {id:02}: {} vehicles ({} trucks), {} lane changes \
         (direction 1: {} left, {} right; direction 2: {} left, {} right)",
        rec.meta.num_vehicles,
        rec.meta.num_trucks,
        counts.total(),
        counts.upper_left,
        counts.upper_right,
        counts.lower_left,
        counts.lower_right
    );
    rec
}
