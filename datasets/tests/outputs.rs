//! The outputs of an extraction: the windows CSV (exact header of DESIGN §2.4, read back
//! identically) and the RON sidecar with the parameters.

use spikelane_datasets::extract::{
    ExtractConfig, ExtractMeta, extract_ngsim, meta_path, read_meta, write_outputs,
};
use spikelane_datasets::split::SplitKind;
use spikelane_datasets::{Split, read_windows_csv};
use std::path::{Path, PathBuf};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/us101-slice.csv")
}

#[test]
fn csv_and_sidecar_round_trip() {
    let mut cfg = ExtractConfig {
        lane_centres_ft: Some(vec![7.3, 18.7, 30.0, 40.9, 52.0]),
        ..ExtractConfig::default()
    };
    cfg.window.horizon_s = 2.0;
    cfg.window.margin_s = 5.0;
    cfg.split.seed = 9;
    let inputs = vec![fixture()];
    let x = extract_ngsim(&inputs, &cfg).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w.csv");
    let meta = ExtractMeta::new("ngsim", &inputs, &cfg, &x);
    write_outputs(&out, &x, &meta).unwrap();
    assert_eq!(meta_path(&out), dir.path().join("w.csv.meta.ron"));

    let text = std::fs::read_to_string(&out).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.starts_with("split,source,vehicle,end_frame,label,dy_0,vx_0,ax_0,vy_0,ay_0,"));
    assert!(header.ends_with(",dy_11,vx_11,ax_11,vy_11,ay_11"));
    assert_eq!(header.split(',').count(), 65);

    let back = read_windows_csv(&out).unwrap();
    assert_eq!(back, x.windows);
    let m = read_meta(&meta_path(&out)).unwrap();
    assert_eq!(m, meta);
    assert_eq!(m.config.window.horizon_s, 2.0);
    assert_eq!(m.config.split.seed, 9);
    assert_eq!(m.config.split.kind, SplitKind::Vehicle);
    assert_eq!(m.lane_changes.len(), 12);
    assert_eq!(m.lane_changes, x.lane_changes);
    assert_eq!(m.windows, x.windows.len());
    let per_split: u64 = Split::ALL
        .iter()
        .map(|s| m.summary.of(*s).windows.iter().sum::<u64>())
        .sum();
    assert_eq!(per_split, x.windows.len() as u64);
}

#[test]
fn same_seed_same_windows_other_seed_other_split() {
    let cfg = ExtractConfig {
        lane_centres_ft: Some(vec![7.3, 18.7, 30.0, 40.9, 52.0]),
        ..ExtractConfig::default()
    };
    let a = extract_ngsim(&[fixture()], &cfg).unwrap();
    let b = extract_ngsim(&[fixture()], &cfg).unwrap();
    assert_eq!(a, b);
    let mut other = cfg.clone();
    other.split.seed = 1;
    let c = extract_ngsim(&[fixture()], &other).unwrap();
    let splits = |x: &spikelane_datasets::Extraction| -> Vec<Split> {
        x.windows.iter().map(|w| w.split).collect()
    };
    assert_ne!(splits(&a), splits(&c));
}

#[test]
fn an_input_is_never_overwritten() {
    // Was: `extract --input same.csv --out same.csv` exited 0 and overwrote its input.
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("same.csv");
    std::fs::copy(fixture(), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let cfg = ExtractConfig {
        lane_centres_ft: Some(vec![7.3, 18.7, 30.0, 40.9, 52.0]),
        ..ExtractConfig::default()
    };
    let inputs = vec![input.clone()];
    let x = extract_ngsim(&inputs, &cfg).unwrap();
    let meta = ExtractMeta::new("ngsim", &inputs, &cfg, &x);
    // By the same path, and by another path to the same file.
    for out in [input.clone(), dir.path().join(".").join("same.csv")] {
        let err = write_outputs(&out, &x, &meta).unwrap_err().to_string();
        assert!(
            err.contains("is an input of this extraction") && err.contains("same.csv"),
            "{err}"
        );
    }
    assert_eq!(std::fs::read(&input).unwrap(), before);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "nothing written"
    );
    // Another output beside it is fine.
    write_outputs(&dir.path().join("w.csv"), &x, &meta).unwrap();
}
