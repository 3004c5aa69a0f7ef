//! A small hand-written highD recording: markings, rows and the three files.

#![allow(dead_code)]

use spikelane_datasets::highd::HighdPaths;
use std::fmt::Write as _;
use std::path::Path;

/// Upper markings y = 2, 6, 10 (direction 1: lane 0 = [6, 10) centre 8, lane 1 = [2, 6) centre
/// 4); lower markings y = 14, 18, 22 (direction 2: lane 0 = [14, 18) centre 16, lane 1 = [18, 22)
/// centre 20).
pub const RECORDING_META: &str = "id,frameRate,locationId,speedLimit,month,weekDay,startTime,duration,totalDrivenDistance,totalDrivenTime,numVehicles,numCars,numTrucks,upperLaneMarkings,lowerLaneMarkings\n\
1,25,2,-1,09.2017,Tue,08:38,10.0,1000.0,40.0,NV,NV,0,2.0;6.0;10.0,14.0;18.0;22.0\n";

pub const TRACKS_HEADER: &str = "frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration,frontSightDistance,backSightDistance,dhw,thw,ttc,precedingXVelocity,precedingId,followingId,leftPrecedingId,leftAlongsideId,leftFollowingId,rightPrecedingId,rightAlongsideId,rightFollowingId,laneId";

/// One vehicle's rows: (frame, x, y, xVelocity, yVelocity, xAcceleration, yAcceleration, laneId).
pub type Row = (i64, f64, f64, f64, f64, f64, f64, i64);

/// Writes `01_*.csv` into `dir` for vehicles `(id, direction, rows)`, width 4.5, height 2.
pub fn write_recording(dir: &Path, vehicles: &[(u64, u8, Vec<Row>)]) -> HighdPaths {
    let mut tracks = format!("{TRACKS_HEADER}\n");
    let mut meta = String::from(
        "id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection,traveledDistance,minXVelocity,maxXVelocity,meanXVelocity,minDHW,minTHW,minTTC,numLaneChanges\n",
    );
    for (id, dir, rows) in vehicles {
        for &(f, x, y, vx, vy, ax, ay, lane) in rows {
            writeln!(
                tracks,
                "{f},{id},{x},{y},4.5,2.0,{vx},{vy},{ax},{ay},100.0,100.0,0.0,0.0,0.0,0.0,0,0,0,0,0,0,0,0,{lane}"
            )
            .unwrap();
        }
        let first = rows.first().unwrap().0;
        let last = rows.last().unwrap().0;
        writeln!(
            meta,
            "{id},4.5,2.0,{first},{last},{},Car,{dir},100.0,20.0,30.0,25.0,-1,-1,-1,0",
            rows.len()
        )
        .unwrap();
    }
    std::fs::write(dir.join("01_tracks.csv"), tracks).unwrap();
    std::fs::write(dir.join("01_tracksMeta.csv"), meta).unwrap();
    std::fs::write(
        dir.join("01_recordingMeta.csv"),
        RECORDING_META.replace("NV,NV", &format!("{n},{n}", n = vehicles.len())),
    )
    .unwrap();
    HighdPaths::from_prefix(&dir.join("01"))
}

/// Vehicle 1 (direction 1) moves from lane 1 (centre y 4) to lane 0 (centre y 8) at
/// yVelocity 1 m/s over frames 51..=150, crossing y = 6 at frame 100: a change to the LEFT.
/// Vehicle 2 (direction 2) moves from lane 0 (centre 16) to lane 1 (centre 20) the same way,
/// crossing y = 18 at frame 100: a change to the RIGHT. Vehicle 3 keeps lane 0 of direction 2.
pub fn changing_vehicles() -> Vec<(u64, u8, Vec<Row>)> {
    let lateral = |f: i64, from: f64| -> (f64, f64) {
        let fc = f as f64;
        if f <= 50 {
            (from, 0.0)
        } else if f <= 150 {
            (from + 0.04 * (fc - 50.0) + 0.01, 1.0)
        } else {
            (from + 4.01, 0.0)
        }
    };
    let v1 = (1..=250)
        .map(|f| {
            let (yc, vy) = lateral(f, 4.0);
            let lane = if yc < 6.0 { 3 } else { 2 };
            (
                f,
                900.0 - 1.2 * f as f64,
                yc - 1.0,
                -30.0,
                vy,
                0.0,
                0.0,
                lane,
            )
        })
        .collect();
    let v2 = (1..=250)
        .map(|f| {
            let (yc, vy) = lateral(f, 16.0);
            let lane = if yc < 18.0 { 5 } else { 6 };
            (f, 1.2 * f as f64, yc - 1.0, 30.0, vy, 0.0, 0.0, lane)
        })
        .collect();
    let v3 = (1..=250)
        .map(|f| (f, 1.0 * f as f64, 15.0, 25.0, 0.0, 0.0, 0.0, 5))
        .collect();
    vec![(1, 1, v1), (2, 2, v2), (3, 2, v3)]
}
