//! The synthetic highway, checked through the files it writes: read back with the csv crate and
//! verified against highD's format and conventions, independently of the generator's own types.

use spikelane_datasets::synth::{
    self, DrivingDirection, LaneChangeCounts, Recording, Side, SynthConfig,
};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::OnceLock;

const TRACKS_HEADER: &str = "frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration,frontSightDistance,backSightDistance,dhw,thw,ttc,precedingXVelocity,precedingId,followingId,leftPrecedingId,leftAlongsideId,leftFollowingId,rightPrecedingId,rightAlongsideId,rightFollowingId,laneId";
const TRACKS_META_HEADER: &str = "id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection,traveledDistance,minXVelocity,maxXVelocity,meanXVelocity,minDHW,minTHW,minTTC,numLaneChanges";
const RECORDING_META_HEADER: &str = "id,frameRate,locationId,speedLimit,month,weekDay,startTime,duration,totalDrivenDistance,totalDrivenTime,numVehicles,numCars,numTrucks,upperLaneMarkings,lowerLaneMarkings";

/// A few minutes of traffic: enough lane changes to test, fast to make.
fn short_config() -> SynthConfig {
    SynthConfig {
        minutes: 3.0,
        warm_up_seconds: 60.0,
        seed: 7,
        ..SynthConfig::default()
    }
}

/// The short recording, generated once and written to a directory that lives for the run.
struct Fixture {
    recording: Recording,
    files: Files,
    dir: tempfile::TempDir,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let mut recs = synth::generate(&short_config()).unwrap();
        assert_eq!(recs.len(), 1);
        let recording = recs.remove(0);
        let dir = tempfile::tempdir().unwrap();
        synth::write_highd(dir.path(), &recording).unwrap();
        let files = Files::read(dir.path(), 1);
        Fixture {
            recording,
            files,
            dir,
        }
    })
}

/// A parsed CSV: header and rows of strings.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn read(path: &Path) -> Table {
        let mut rdr = csv::Reader::from_path(path).unwrap();
        let header = rdr.headers().unwrap().iter().map(String::from).collect();
        let rows = rdr
            .records()
            .map(|r| r.unwrap().iter().map(String::from).collect())
            .collect();
        Table { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap()
    }

    fn f64s(&self, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c].parse().unwrap()).collect()
    }

    fn u32s(&self, name: &str) -> Vec<u32> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c].parse().unwrap()).collect()
    }
}

/// One tracks row, the fields the checks need.
#[derive(Debug, Clone)]
struct Row {
    frame: u32,
    id: u32,
    x: f64,
    y: f64,
    length: f64,
    width: f64,
    x_velocity: f64,
    y_velocity: f64,
    dhw: f64,
    /// preceding, following, left preceding/alongside/following, right preceding/alongside/following.
    neighbours: [u32; 8],
    lane: u32,
}

struct Files {
    rows: Vec<Row>,
    meta: Table,
    recording: Table,
    raw: [String; 3],
}

impl Files {
    fn read(dir: &Path, id: u32) -> Files {
        let names =
            ["tracks", "tracksMeta", "recordingMeta"].map(|n| dir.join(format!("{id:02}_{n}.csv")));
        let tracks = Table::read(&names[0]);
        let cols = |names: &[&str]| names.iter().map(|n| tracks.col(n)).collect::<Vec<_>>();
        let nb = cols(&[
            "precedingId",
            "followingId",
            "leftPrecedingId",
            "leftAlongsideId",
            "leftFollowingId",
            "rightPrecedingId",
            "rightAlongsideId",
            "rightFollowingId",
        ]);
        let (f, i, x, y, w, h, xv, yv, dhw, lane) = (
            tracks.f64s("frame"),
            tracks.u32s("id"),
            tracks.f64s("x"),
            tracks.f64s("y"),
            tracks.f64s("width"),
            tracks.f64s("height"),
            tracks.f64s("xVelocity"),
            tracks.f64s("yVelocity"),
            tracks.f64s("dhw"),
            tracks.u32s("laneId"),
        );
        let rows = (0..tracks.rows.len())
            .map(|k| Row {
                frame: f[k] as u32,
                id: i[k],
                x: x[k],
                y: y[k],
                length: w[k],
                width: h[k],
                x_velocity: xv[k],
                y_velocity: yv[k],
                dhw: dhw[k],
                neighbours: std::array::from_fn(|n| tracks.rows[k][nb[n]].parse().unwrap()),
                lane: lane[k],
            })
            .collect();
        Files {
            rows,
            meta: Table::read(&names[1]),
            recording: Table::read(&names[2]),
            raw: names.map(|p| std::fs::read_to_string(p).unwrap()),
        }
    }

    fn markings(&self) -> (Vec<f64>, Vec<f64>) {
        let parse = |name: &str| -> Vec<f64> {
            let c = self.recording.col(name);
            self.recording.rows[0][c]
                .split(';')
                .map(|v| v.parse().unwrap())
                .collect()
        };
        (parse("upperLaneMarkings"), parse("lowerLaneMarkings"))
    }

    /// Driving direction per id, from tracksMeta.
    fn directions(&self) -> HashMap<u32, u8> {
        let ids = self.meta.u32s("id");
        let dirs = self.meta.u32s("drivingDirection");
        ids.into_iter()
            .zip(dirs.into_iter().map(|d| d as u8))
            .collect()
    }

    fn by_frame(&self) -> BTreeMap<u32, Vec<&Row>> {
        let mut m: BTreeMap<u32, Vec<&Row>> = BTreeMap::new();
        for r in &self.rows {
            m.entry(r.frame).or_default().push(r);
        }
        m
    }
}

/// highD's laneId of a centre y of a vehicle of direction `dir`: lanes lie between consecutive
/// markings, numbered over the upper then the lower markings by the 1-based index of their lower
/// marking; a centre on a marking belongs to the lane on the driver's left (below it for
/// direction 1, above it for direction 2).
fn lane_of_y(y: f64, dir: u8, upper: &[f64], lower: &[f64]) -> Option<u32> {
    let n = upper.len() as u32;
    if dir == 1 {
        let k = upper.windows(2).position(|m| y >= m[0] && y < m[1])?;
        Some(k as u32 + 2)
    } else {
        let k = lower.windows(2).position(|m| y > m[0] && y <= m[1])?;
        Some(n + k as u32 + 2)
    }
}

/// The lane to the driver's left of `lane`, in highD numbers (may not exist).
fn left_of(lane: u32, dir: u8) -> u32 {
    if dir == 2 { lane - 1 } else { lane + 1 }
}

#[test]
fn headers_are_exactly_highd() {
    let f = &fixture().files;
    for (raw, header) in
        f.raw
            .iter()
            .zip([TRACKS_HEADER, TRACKS_META_HEADER, RECORDING_META_HEADER])
    {
        assert_eq!(raw.lines().next().unwrap(), header);
    }
    assert_eq!(
        spikelane_datasets::highd::TRACK_COLUMNS.join(","),
        TRACKS_HEADER
    );
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let cfg = SynthConfig {
        minutes: 0.5,
        warm_up_seconds: 30.0,
        seed: 11,
        ..SynthConfig::default()
    };
    let write = |cfg: &SynthConfig| {
        let dir = tempfile::tempdir().unwrap();
        for rec in synth::generate(cfg).unwrap() {
            synth::write_highd(dir.path(), &rec).unwrap();
        }
        Files::read(dir.path(), 1).raw
    };
    let a = write(&cfg);
    assert_eq!(a, write(&cfg));
    let b = write(&SynthConfig { seed: 12, ..cfg });
    assert_ne!(a[0], b[0]);
}

#[test]
fn rows_are_sorted_contiguous_and_match_the_meta() {
    let f = &fixture().files;
    for w in f.rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            (a.id, a.frame) < (b.id, b.frame),
            "rows sorted by id then frame"
        );
        if a.id == b.id {
            assert_eq!(b.frame, a.frame + 1, "frames of a track are contiguous");
        }
    }
    let mut per_id: BTreeMap<u32, Vec<&Row>> = BTreeMap::new();
    for r in &f.rows {
        per_id.entry(r.id).or_default().push(r);
    }
    let m = &f.meta;
    let ids = m.u32s("id");
    assert_eq!(ids, per_id.keys().copied().collect::<Vec<_>>());
    assert_eq!(ids, (1..=ids.len() as u32).collect::<Vec<_>>());
    let (initial, last, n, changes) = (
        m.u32s("initialFrame"),
        m.u32s("finalFrame"),
        m.u32s("numFrames"),
        m.u32s("numLaneChanges"),
    );
    let dirs = f.directions();
    let class = m.col("class");
    for (k, id) in ids.iter().enumerate() {
        let rows = &per_id[id];
        assert_eq!(initial[k], rows[0].frame);
        assert_eq!(last[k], rows[rows.len() - 1].frame);
        assert_eq!(n[k] as usize, rows.len());
        let transitions = rows.windows(2).filter(|w| w[0].lane != w[1].lane).count();
        assert_eq!(changes[k] as usize, transitions);
        let sign = if dirs[id] == 1 { -1.0 } else { 1.0 };
        assert!(rows.iter().all(|r| r.x_velocity * sign >= 0.0));
        assert!(["Car", "Truck"].contains(&m.rows[k][class].as_str()));
        let upper = [2, 3, 4].contains(&rows[0].lane);
        assert_eq!(
            upper,
            dirs[id] == 1,
            "direction 1 drives on the upper lanes"
        );
    }
    let rm = &f.recording;
    assert_eq!(rm.u32s("numVehicles")[0] as usize, ids.len());
    assert_eq!(
        rm.u32s("numCars")[0] + rm.u32s("numTrucks")[0],
        ids.len() as u32
    );
    assert_eq!(rm.u32s("frameRate")[0], 25);
    let frames = f.rows.iter().map(|r| r.frame).max().unwrap();
    assert_eq!(frames, 3 * 60 * 25);
    assert_eq!(f.rows.iter().map(|r| r.frame).min().unwrap(), 1);
}

#[test]
fn in_memory_recording_is_what_the_files_say() {
    let fx = fixture();
    let rows: Vec<_> = fx.recording.tracks.iter().flat_map(|t| &t.rows).collect();
    assert_eq!(rows.len(), fx.files.rows.len());
    for (a, b) in rows.iter().zip(&fx.files.rows) {
        let b_key = (i64::from(b.frame), u64::from(b.id), i64::from(b.lane));
        assert_eq!((a.frame, a.id, a.lane_id), b_key);
        assert_eq!((a.x, a.y, a.y_velocity), (b.x, b.y, b.y_velocity));
    }
    // Writer and reader share one row type: the highD reader gives back every row exactly.
    let path = fx.dir.path().join("01_tracks.csv");
    let mut reader = spikelane_datasets::highd::TrackReader::open(&path).unwrap();
    for (k, want) in rows.iter().enumerate() {
        assert_eq!(reader.next_row().unwrap().as_ref(), Some(*want), "row {k}");
    }
    assert_eq!(reader.next_row().unwrap(), None);
    let dir = fx.dir.path();
    let metas: Vec<_> = fx.recording.tracks.iter().map(|t| t.meta.clone()).collect();
    let read = spikelane_datasets::highd::read_tracks_meta(&dir.join("01_tracksMeta.csv")).unwrap();
    assert_eq!(read, metas);
    let read = spikelane_datasets::highd::read_recording_meta(&dir.join("01_recordingMeta.csv"));
    assert_eq!(read.unwrap(), fx.recording.meta);
}

#[test]
fn neighbours_exist_and_sit_where_highd_puts_them() {
    let f = &fixture().files;
    let dirs = f.directions();
    for (frame, rows) in f.by_frame() {
        let at: HashMap<u32, &Row> = rows.iter().map(|r| (r.id, *r)).collect();
        for r in &rows {
            let dir = dirs[&r.id];
            // Longitudinal position of the front bumper along the direction of travel.
            let front = |o: &Row| if dir == 2 { o.x + o.length } else { -o.x };
            let rear = |o: &Row| front(o) - o.length;
            for (slot, &n) in r.neighbours.iter().enumerate() {
                if n == 0 {
                    continue;
                }
                let o = at
                    .get(&n)
                    .unwrap_or_else(|| panic!("frame {frame}: vehicle {} names {n}, absent", r.id));
                assert_eq!(dirs[&n], dir, "neighbours share the direction");
                let lane = match slot {
                    0 | 1 => r.lane,
                    2..=4 => left_of(r.lane, dir),
                    _ => left_of(r.lane, 3 - dir),
                };
                assert_eq!(o.lane, lane, "frame {frame}: {} slot {slot} -> {n}", r.id);
                match slot {
                    0 | 2 | 5 => assert!(rear(o) >= front(r) - 0.2, "preceding is ahead"),
                    1 | 4 | 7 => assert!(front(o) <= rear(r) + 0.2, "following is behind"),
                    _ => assert!(front(o) > rear(r) - 0.2 && rear(o) < front(r) + 0.2),
                }
            }
            if r.neighbours[0] != 0 {
                let o = at[&r.neighbours[0]];
                let gap = rear(o) - front(r);
                assert_eq!(o.neighbours[1], r.id, "preceding and following pair up");
                assert!(r.dhw > 0.0, "no collision: dhw {}", r.dhw);
                assert!((gap - r.dhw).abs() < 0.25, "dhw {} vs boxes {gap}", r.dhw);
            } else {
                assert_eq!(r.dhw, 0.0);
            }
        }
        // Every vehicle with someone ahead in its lane names the nearest one as preceding.
        for r in &rows {
            let dir = dirs[&r.id];
            let pos = |o: &Row| if dir == 2 { o.x } else { -o.x };
            let nearest = rows
                .iter()
                .filter(|o| o.lane == r.lane && pos(o) > pos(r))
                .min_by(|a, b| pos(a).total_cmp(&pos(b)));
            assert_eq!(
                r.neighbours[0],
                nearest.map_or(0, |o| o.id),
                "frame {frame}"
            );
        }
    }
}

#[test]
fn lane_ids_are_the_lanes_of_y_between_the_markings() {
    let f = &fixture().files;
    let (upper, lower) = f.markings();
    assert_eq!(upper, [8.5, 12.25, 16.0, 19.75]);
    assert_eq!(lower, [23.25, 27.0, 30.75, 34.5]);
    let dirs = f.directions();
    for r in &f.rows {
        let centre = r.y + r.width / 2.0;
        assert_eq!(
            lane_of_y(centre, dirs[&r.id], &upper, &lower),
            Some(r.lane),
            "{r:?}"
        );
    }
}

#[test]
fn ground_truth_lane_changes_are_the_lane_id_transitions() {
    let fx = fixture();
    let mut per_id: BTreeMap<u32, Vec<&Row>> = BTreeMap::new();
    for r in &fx.files.rows {
        per_id.entry(r.id).or_default().push(r);
    }
    let mut transitions = Vec::new();
    for (id, rows) in &per_id {
        for w in rows.windows(2) {
            if w[0].lane != w[1].lane {
                transitions.push((w[1].frame, *id, w[0].lane, w[1].lane));
            }
        }
    }
    transitions.sort();
    let truth: Vec<_> = fx
        .recording
        .lane_changes
        .iter()
        .map(|e| (e.frame, e.id, e.from_lane_id, e.to_lane_id))
        .collect();
    assert_eq!(truth, transitions);
    let dirs = fx.files.directions();
    for e in &fx.recording.lane_changes {
        assert_eq!(dirs[&e.id], e.driving_direction.code());
        let left = left_of(e.from_lane_id, e.driving_direction.code()) == e.to_lane_id;
        assert_eq!(left, e.side == Side::Left);
    }
}

#[test]
fn manoeuvres_last_3_to_7_s_and_peak_at_half_to_one_and_a_half_m_s() {
    let fx = fixture();
    let mut per_id: BTreeMap<u32, Vec<&Row>> = BTreeMap::new();
    for r in &fx.files.rows {
        per_id.entry(r.id).or_default().push(r);
    }
    let mut whole = 0;
    for e in &fx.recording.lane_changes {
        assert!((3.0..=7.0).contains(&e.duration), "{e:?}");
        assert!((0.5..=1.5).contains(&e.peak_lateral_speed), "{e:?}");
        let rows = &per_id[&e.id];
        let (first, last) = (rows[0].frame as i64, rows[rows.len() - 1].frame as i64);
        if e.start_frame < first || e.end_frame > last {
            continue;
        }
        whole += 1;
        let during: Vec<&Row> = rows
            .iter()
            .filter(|r| (e.start_frame..=e.end_frame).contains(&(r.frame as i64)))
            .copied()
            .collect();
        // Measured from the written yVelocity (noise and wander included).
        let peak = during
            .iter()
            .map(|r| r.y_velocity.abs())
            .fold(0.0, f64::max);
        assert!((0.45..=1.75).contains(&peak), "{e:?}: measured peak {peak}");
        let moving = during.iter().filter(|r| r.y_velocity.abs() > 0.2).count();
        let seconds = moving as f64 / 25.0;
        assert!(
            (2.5..=7.0).contains(&seconds),
            "{e:?}: {seconds} s above 0.2 m/s"
        );
        // The lateral speed points to the new lane: y decreases going left in direction 2.
        let mid = rows.iter().find(|r| r.frame == e.frame).unwrap();
        let towards_left = match e.driving_direction {
            DrivingDirection::Lower => mid.y_velocity < 0.0,
            DrivingDirection::Upper => mid.y_velocity > 0.0,
        };
        assert_eq!(towards_left, e.side == Side::Left, "{e:?}");
    }
    assert!(whole >= 10, "only {whole} manoeuvres wholly inside a track");
}

#[test]
fn short_run_changes_lanes_both_ways_in_both_directions() {
    let counts = LaneChangeCounts::of(&fixture().recording.lane_changes);
    assert!(counts.min() >= 5, "{counts:?}");
    // Changes persist: none flips back within a second.
    for e in &fixture().recording.lane_changes {
        let track = &fixture().recording.tracks[e.id as usize - 1];
        let last = track.meta.final_frame;
        assert!(
            e.frames_in_new_lane >= 25
                || last - i64::from(e.frame) + 1 == i64::from(e.frames_in_new_lane),
            "{e:?}"
        );
    }
}

#[test]
fn default_run_has_300_lane_changes_both_ways_in_both_directions() {
    let recs = synth::generate(&SynthConfig::default()).unwrap();
    let counts = LaneChangeCounts::of(&recs[0].lane_changes);
    assert!(counts.total() >= 300, "{counts:?}");
    assert!(counts.min() >= 50, "{counts:?}");
    let trucks = recs[0].meta.num_trucks as f64 / recs[0].meta.num_vehicles as f64;
    assert!((0.15..0.25).contains(&trucks), "truck share {trucks}");
}

#[test]
fn several_recordings_are_numbered_and_differ() {
    let cfg = SynthConfig {
        recordings: 2,
        minutes: 0.2,
        warm_up_seconds: 20.0,
        ..SynthConfig::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let recs = synth::generate(&cfg).unwrap();
    let nested = dir.path().join("a").join("b");
    for rec in &recs {
        synth::write_highd(&nested, rec).unwrap();
    }
    let mut names: Vec<String> = std::fs::read_dir(&nested)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "01_recordingMeta.csv",
            "01_tracks.csv",
            "01_tracksMeta.csv",
            "02_recordingMeta.csv",
            "02_tracks.csv",
            "02_tracksMeta.csv"
        ]
    );
    assert_ne!(recs[0].tracks[0].rows, recs[1].tracks[0].rows);
    assert_eq!(recs[1].meta.start_time, "08:01");
}

#[test]
fn bad_configuration_is_refused_with_the_field_named() {
    let cfg = SynthConfig {
        lanes_per_direction: 1,
        ..SynthConfig::default()
    };
    let err = synth::generate(&cfg).unwrap_err();
    assert_eq!(err.field, "lanes_per_direction");
    assert!(err.to_string().contains("lanes_per_direction"));
}

#[test]
fn other_lane_counts_follow_the_same_numbering() {
    for (lanes, upper_ids, lower_ids) in [
        (2, vec![2, 3], vec![5, 6]),
        (4, vec![2, 3, 4, 5], vec![7, 8, 9, 10]),
    ] {
        let cfg = SynthConfig {
            lanes_per_direction: lanes,
            minutes: 1.0,
            warm_up_seconds: 40.0,
            seed: 3,
            ..SynthConfig::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let rec = synth::generate(&cfg).unwrap().remove(0);
        synth::write_highd(dir.path(), &rec).unwrap();
        let f = Files::read(dir.path(), 1);
        let (upper, lower) = f.markings();
        assert_eq!((upper.len(), lower.len()), (lanes + 1, lanes + 1));
        let dirs = f.directions();
        for r in &f.rows {
            let ids = if dirs[&r.id] == 1 {
                &upper_ids
            } else {
                &lower_ids
            };
            assert!(ids.contains(&r.lane), "{lanes} lanes: laneId {}", r.lane);
            let centre = r.y + r.width / 2.0;
            assert_eq!(lane_of_y(centre, dirs[&r.id], &upper, &lower), Some(r.lane));
        }
        assert!(!rec.lane_changes.is_empty(), "{lanes} lanes");
    }
}
