//! The datasets crate's targets: the NGSIM reader, the highD reader (its three files) and the
//! windows CSV reader, each on seed inputs made from real data where it exists.
//!
//! - `ngsim`: slices of the real US-101 file (`datasets/tests/fixtures/us101-slice.csv`, 8
//!   vehicles, 3,475 rows): the whole slice, two vehicles, the same rows in frame order, NGSIM's
//!   own headerless 18-column text, and a whitespace file with `Lane_ID`. The whole extraction
//!   runs (both passes, lane changes, windows, splits), with inferred lanes on even cases and
//!   the US-101 centres given on odd ones. Accepted inputs must give finite windows.
//! - `highd`: highD recordings written by the synthetic highway's highD writer (real highD files
//!   are licensed; these have highD's exact columns and layout), cut to a few vehicles and
//!   frames: a lane changer and a keeper of each direction. The input is the directory on even
//!   cases and `01_tracks.csv` on odd ones. Accepted inputs must give finite windows.
//! - `windows`: windows CSVs extracted from the US-101 slice (60 windows of the three labels,
//!   and three windows whose source name needs quoting). Accepted inputs must read back
//!   identically after writing.

use crate::{Case, Outcome, Seed, Target, data_error};
use spikelane_datasets::extract::{ExtractConfig, extract_highd, extract_ngsim};
use spikelane_datasets::synth::{self, SynthConfig};
use spikelane_datasets::{Extraction, Label, Window, read_windows_csv, write_windows_csv};

/// The US-101 slice, compiled in.
pub const US101_SLICE: &[u8] = include_bytes!("../../datasets/tests/fixtures/us101-slice.csv");

/// The lane centres of the US-101 file (Local_X ft).
pub const US101_CENTRES_FT: [f64; 5] = [7.3, 18.7, 30.0, 40.9, 52.0];

/// Every target of this crate (the model file's and stdin's in their own modules).
pub fn all() -> Vec<Target> {
    vec![
        NGSIM,
        HIGHD,
        WINDOWS,
        crate::model_file::MODEL,
        crate::stdin::STDIN,
    ]
}

/// The target named `name`.
pub fn by_name(name: &str) -> Option<Target> {
    all().into_iter().find(|t| t.name == name)
}

pub const NGSIM: Target = Target {
    name: "ngsim",
    about: "NGSIM reader and extraction on slices of the real US-101 file",
    seeds: ngsim_seeds,
    run: run_ngsim,
    file_named: true,
};

pub const HIGHD: Target = Target {
    name: "highd",
    about: "highD reader (recordingMeta, tracksMeta, tracks) and extraction",
    seeds: highd_seeds,
    run: run_highd,
    file_named: true,
};

pub const WINDOWS: Target = Target {
    name: "windows",
    about: "windows CSV reader",
    seeds: windows_seeds,
    run: run_windows,
    file_named: true,
};

fn slice_lines() -> Vec<&'static str> {
    std::str::from_utf8(US101_SLICE)
        .expect("the fixture is UTF-8")
        .lines()
        .collect()
}

fn ngsim_seeds() -> Vec<Seed> {
    let lines = slice_lines();
    let header = lines[0];
    let rows = &lines[1..];
    let of = |id: &str, n: usize| -> Vec<&str> {
        rows.iter()
            .filter(|l| l.split(',').next() == Some(id))
            .take(n)
            .copied()
            .collect()
    };
    let mut two: Vec<&str> = of("31", 120);
    two.extend(of("49", 120));
    let frame = |l: &&str| l.split(',').nth(1).and_then(|f| f.parse::<i64>().ok());
    let mut by_frame = two.clone();
    by_frame.sort_by_key(frame);
    let csv = |rows: &[&str]| format!("{header}\n{}\n", rows.join("\n")).into_bytes();
    // NGSIM's own text: no header, 18 whitespace-separated columns.
    let text: String = of("115", 150)
        .iter()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!(
                "{:>5} {:>6} {:>4} {} {:>8} {:>9} 0 0 15.0 6.0 2 {:>6} {:>6} 0 0 0 {} {}\n",
                f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9]
            )
        })
        .collect();
    // Whitespace-separated with Lane_ID (boundaries midway between the centres).
    let lane = |x: f64| {
        1 + [13.0, 24.35, 35.45, 46.45]
            .iter()
            .filter(|&&b| x >= b)
            .count()
    };
    let mut with_lanes = String::from("Vehicle_ID Frame_ID Local_X v_Vel v_Acc Lane_ID\n");
    for l in of("704", 200) {
        let f: Vec<&str> = l.split(',').collect();
        let x: f64 = f[4].parse().unwrap_or(0.0);
        with_lanes += &format!("{} {} {} {} {} {}\n", f[0], f[1], f[4], f[6], f[7], lane(x));
    }
    vec![
        Seed::one("us101-slice", "us101.csv", US101_SLICE.to_vec()),
        Seed::one("two-vehicles", "us101.csv", csv(&two)),
        Seed::one("frame-order", "us101.csv", csv(&by_frame)),
        Seed::one("ngsim-text", "trajectories.txt", text.into_bytes()),
        Seed::one("lane-id", "lanes.txt", with_lanes.into_bytes()),
    ]
}

/// Problems of an accepted extraction: windows that are not finite (they could not be read
/// back from the windows CSV).
fn check_extraction(x: &Extraction) -> Vec<String> {
    let bad = x
        .windows
        .iter()
        .filter(|w| w.x.iter().flatten().any(|v| !v.is_finite()))
        .count();
    if bad > 0 {
        vec![format!(
            "{bad} of {} windows hold a non-finite feature",
            x.windows.len()
        )]
    } else {
        Vec::new()
    }
}

fn run_ngsim(case: &Case) -> Outcome {
    let cfg = if case.index.is_multiple_of(2) {
        ExtractConfig::default()
    } else {
        ExtractConfig {
            lane_centres_ft: Some(US101_CENTRES_FT.to_vec()),
            ..ExtractConfig::default()
        }
    };
    match extract_ngsim(&case.files, &cfg) {
        Ok(x) => Outcome {
            error: None,
            problems: check_extraction(&x),
        },
        Err(e) => data_error(&e, case),
    }
}

/// A small recording: per direction, the first lane changer and one other vehicle, each cut to
/// at most `frames` frames (around its first lane change for the changer).
fn small_recording(seed: u64, lanes: usize, frames: usize) -> synth::Recording {
    let cfg = SynthConfig {
        seed,
        minutes: 0.5,
        warm_up_seconds: 40.0,
        lanes_per_direction: lanes,
        ..SynthConfig::default()
    };
    let mut rec = synth::generate(&cfg)
        .expect("the synthetic highway")
        .remove(0);
    let mut keep: Vec<(u64, Option<i64>)> = Vec::new();
    for dir in [1u8, 2] {
        let changer = rec
            .lane_changes
            .iter()
            .find(|e| rec.tracks[e.id as usize - 1].meta.driving_direction == dir);
        if let Some(e) = changer {
            keep.push((u64::from(e.id), Some(i64::from(e.frame))));
        }
        if let Some(t) = rec
            .tracks
            .iter()
            .find(|t| t.meta.driving_direction == dir && !keep.iter().any(|k| k.0 == t.meta.id))
        {
            keep.push((t.meta.id, None));
        }
    }
    let mut tracks = Vec::new();
    for (id, around) in keep {
        let mut t = rec.tracks[id as usize - 1].clone();
        let n = t.rows.len();
        let start = match around {
            Some(f) => ((f - t.meta.initial_frame).max(0) as usize)
                .saturating_sub(frames / 2)
                .min(n.saturating_sub(frames)),
            None => 0,
        };
        let end = (start + frames).min(n);
        t.rows = t.rows[start..end].to_vec();
        t.meta.initial_frame = t.rows[0].frame;
        t.meta.final_frame = t.rows[t.rows.len() - 1].frame;
        t.meta.num_frames = t.rows.len() as u64;
        tracks.push(t);
    }
    rec.meta.num_vehicles = tracks.len() as u64;
    rec.tracks = tracks;
    rec
}

fn highd_seeds() -> Vec<Seed> {
    let mut seeds = Vec::new();
    for (name, seed, lanes, frames) in [
        ("synthetic-3-lanes", 3u64, 3usize, 150usize),
        ("synthetic-2-lanes", 11, 2, 90),
    ] {
        let rec = small_recording(seed, lanes, frames);
        let dir = tempfile::tempdir().expect("a temporary directory");
        let paths = synth::write_highd(dir.path(), &rec).expect("writing highD files");
        let files = paths
            .iter()
            .map(|p| {
                (
                    p.file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    std::fs::read(p).expect("reading a highD file back"),
                )
            })
            .collect();
        seeds.push(Seed {
            name: name.into(),
            files,
        });
    }
    seeds
}

fn run_highd(case: &Case) -> Outcome {
    let input = if case.index.is_multiple_of(2) {
        case.dir.clone()
    } else {
        case.files[0].clone()
    };
    match extract_highd(&[input], &ExtractConfig::default()) {
        Ok(x) => Outcome {
            error: None,
            problems: check_extraction(&x),
        },
        Err(e) => data_error(&e, case),
    }
}

fn windows_seeds() -> Vec<Seed> {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let slice = dir.path().join("us101-slice.csv");
    std::fs::write(&slice, US101_SLICE).expect("writing the slice");
    let cfg = ExtractConfig {
        lane_centres_ft: Some(US101_CENTRES_FT.to_vec()),
        ..ExtractConfig::default()
    };
    let x = extract_ngsim(&[slice], &cfg).expect("the slice extracts");
    let mut pick: Vec<Window> = Vec::new();
    for label in Label::ALL {
        let of: Vec<&Window> = x.windows.iter().filter(|w| w.label == label).collect();
        let step = (of.len() / 20).max(1);
        pick.extend(of.iter().step_by(step).take(20).map(|w| (*w).clone()));
    }
    let mut quoted: Vec<Window> = pick.iter().take(3).cloned().collect();
    for w in &mut quoted {
        w.source = "us101, \"0750\"".into();
    }
    let bytes = |ws: &[Window]| {
        let p = dir.path().join("w.csv");
        write_windows_csv(&p, ws).expect("writing windows");
        std::fs::read(&p).expect("reading windows back")
    };
    vec![
        Seed::one("us101-windows", "windows.csv", bytes(&pick)),
        Seed::one("quoted-source", "windows.csv", bytes(&quoted)),
    ]
}

fn run_windows(case: &Case) -> Outcome {
    match read_windows_csv(&case.files[0]) {
        Ok(w) => {
            let again = case.dir.join("round-trip.csv");
            let mut bytes = Vec::new();
            let back = spikelane_datasets::window::write_windows_to(&mut bytes, &w)
                .and_then(|()| std::fs::write(&again, &bytes))
                .map_err(|e| spikelane_datasets::DataError::io(&again, e))
                .and_then(|()| read_windows_csv(&again));
            let problems = match back {
                Ok(b) if b == w => Vec::new(),
                Ok(_) => vec!["read, written and read again: different windows".into()],
                Err(e) => vec![format!("written windows are not read back: {e}")],
            };
            Outcome {
                error: None,
                problems,
            }
        }
        Err(e) => data_error(&e, case),
    }
}
