//! End-to-end NIR interchange (issue 16): `export` of a model trained with a reset to zero
//! gives a graph whose predictions, read back, are the model's; `import`, `eval` and `profile`
//! take `.nir` graphs and network files; other resets and unsupported graphs are refused with
//! the reason.

use serde_json::Value;
use spikelane_datasets::write_windows_csv;
use spikelane_models::dataset::synthetic_windows;
use std::path::Path;
use std::process::{Command, Output};

fn spikelane(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run spikelane")
}

fn ok_json(args: &[&str]) -> Value {
    let out = spikelane(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn fails(args: &[&str]) -> String {
    let out = spikelane(args);
    assert!(!out.status.success(), "{args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Windows, and SNNs trained on them with a reset to zero and by subtraction.
fn setup(dir: &Path) -> [String; 3] {
    let windows = dir.join("w.csv");
    write_windows_csv(&windows, &synthetic_windows(900, 7)).unwrap();
    let w = windows.to_str().unwrap().to_owned();
    let mut models = Vec::new();
    for reset in ["zero", "subtract"] {
        let model = dir.join(format!("{reset}.ron"));
        let m = model.to_str().unwrap();
        let args = [
            "train",
            "--model",
            "snn",
            "--windows",
            &w,
            "--out",
            m,
            "--epochs",
            "6",
            "--patience",
            "3",
            "--seed",
            "4",
            "--reset",
            reset,
            "--json",
        ];
        ok_json(&args);
        models.push(m.to_owned());
    }
    let [zero, subtract] = models.try_into().unwrap();
    [w, zero, subtract]
}

#[test]
fn export_import_eval_and_profile() {
    let dir = tempfile::tempdir().unwrap();
    let [w, zero, subtract] = setup(dir.path());
    let nir = dir.path().join("snn.nir");
    let n = nir.to_str().unwrap();

    // A reset-to-zero model is written exactly: read back, it predicts what the model does.
    let summary = ok_json(&[
        "export",
        "--model",
        &zero,
        "--out",
        n,
        "--windows",
        &w,
        "--json",
    ]);
    assert_eq!(summary["reset_changed_from"], Value::Null);
    assert_eq!(summary["predictions"]["changed"], 0, "{summary}");
    assert!(summary["predictions"]["windows"].as_u64().unwrap() > 0);
    let graph = spikelane_nir::NirGraph::read(&nir).unwrap();
    let types: Vec<&str> = graph.nodes.values().map(|n| n.type_name()).collect();
    assert_eq!(types, ["Affine", "Affine", "Input", "LIF", "Output"]);
    assert!(graph.metadata.contains_key("class_scores"));

    // eval on the model, on the graph and on the imported network file: the same metrics.
    let eval = |model: &str| ok_json(&["eval", "--model", model, "--windows", &w, "--json"]);
    let own = eval(&zero);
    let from_nir = eval(n);
    assert_eq!(from_nir["kind"], "network");
    assert_eq!(from_nir["model"]["n_params"], 219);
    assert_eq!(own["metrics"], from_nir["metrics"]);
    let ron = dir.path().join("net.ron");
    let r = ron.to_str().unwrap();
    let out = spikelane(&["import", "--model", n, "--out", r]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("lif (LIF): β = 0.9, θ = 1"), "{text}");
    assert!(text.contains("fits windows"), "{text}");
    assert_eq!(eval(r)["metrics"], own["metrics"]);
    let msg = fails(&["eval", "--model", n, "--windows", &w, "--engine-check"]);
    assert!(msg.contains("imported network"), "{msg}");

    // profile on the graph: per-layer counts of both executors, energies and a verdict.
    let p = ok_json(&["profile", "--model", n, "--windows", &w, "--json"]);
    let layers: Vec<&str> = p["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        layers,
        ["fc1 → lif", "fc2"],
        "a layer is named by its synapses and neurons"
    );
    let lif = &p["layers"][0];
    assert!(lif["dense"]["membrane_updates"].as_u64().unwrap() > 0);
    assert!(lif["event"]["effective_macs"].as_u64().unwrap() > 0);
    assert_eq!(p["accuracy"]["executors_agree"], 1.0);
    assert!(!p["verdict"].as_array().unwrap().is_empty());
    assert_eq!(p["energy"].as_array().unwrap().len(), 3);

    // stream takes the graph: the US-101 slice replayed through it gives the updates of the
    // model it was exported from (normalisation folded into fc1: equal within f32 rounding).
    let slice =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv");
    let streamed = |model: &str| {
        let out = spikelane(&[
            "stream",
            "--model",
            model,
            "--format",
            "ngsim",
            "--input",
            slice.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<Value>(l).unwrap())
            .map(|u| {
                let key = (u["vehicle"].to_string(), u["frame"].as_i64().unwrap());
                let p: Vec<f64> = u["p"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                (key, p, u["ops"].clone())
            })
            .collect::<Vec<_>>()
    };
    let (own, graph) = (streamed(&zero), streamed(n));
    assert!(own.len() > 100, "{} updates", own.len());
    assert_eq!(own.len(), graph.len());
    let mut tied = 0;
    for ((ka, pa, ops_a), (kb, pb, ops_b)) in own.iter().zip(&graph) {
        assert_eq!(ka, kb);
        // The counts may differ: a raw feature that is exactly 0 sends no event, its
        // normalised value does.
        assert!(ops_b["macs"].as_u64().unwrap() <= ops_a["macs"].as_u64().unwrap());
        let worst = pa
            .iter()
            .zip(pb)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        tied += usize::from(worst >= 1e-4);
    }
    // A spike can differ where a membrane lands within rounding of θ (the folded fc1 rounds
    // differently from normalising first): rare (docs/nir.md).
    eprintln!(
        "{tied} of {} streamed updates differ by 1e-4 or more",
        own.len()
    );
    assert!(
        tied * 100 <= own.len(),
        "{tied} of {} updates differ",
        own.len()
    );

    // The subtractive reset is refused with the reason, or changed when asked.
    let other = dir.path().join("sub.nir");
    let o = other.to_str().unwrap();
    let msg = fails(&["export", "--model", &subtract, "--out", o]);
    assert!(
        msg.contains("resets to v_reset") && msg.contains("--allow-reset-change"),
        "{msg}"
    );
    assert!(!other.exists());
    fails(&[
        "export",
        "--model",
        &subtract,
        "--out",
        o,
        "--allow-reset-change",
    ]);
    let summary = ok_json(&[
        "export",
        "--model",
        &subtract,
        "--out",
        o,
        "--allow-reset-change",
        "--windows",
        &w,
        "--json",
    ]);
    assert_eq!(summary["reset_changed_from"], "Subtract");
    assert!(summary["predictions"]["changed"].as_u64().is_some());
}

#[test]
fn unsupported_and_unfit_graphs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/nir");
    let zoo = fixtures.join("zoo.nir");
    let out = dir.path().join("zoo.ron");
    let msg = fails(&[
        "import",
        "--model",
        zoo.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        msg.contains("node `if` (IF)") && msg.contains("v_reset"),
        "{msg}"
    );
    // A graph of 2 inputs imports, but eval and profile need the 5 window features.
    let mut b = spikelane_engine::NetworkBuilder::new();
    let x = b.input("x", 2, spikelane_engine::InputKind::Real);
    let lif = spikelane_engine::LifParams::default().with_reset(spikelane_engine::ResetMode::Zero);
    let h = b.population("lif", 2, lif);
    b.projection(
        "fc1",
        spikelane_engine::Source::Input(x),
        h,
        vec![1.0; 4],
        vec![0.0; 2],
    );
    b.readout(
        "fc2",
        h,
        spikelane_engine::ReadoutKind::SpikeRate,
        vec![1.0; 6],
        vec![0.0; 3],
    );
    let graph = spikelane_nir::from_network(&b.build().unwrap()).unwrap();
    let small = dir.path().join("small.nir");
    graph.write(&small).unwrap();
    let windows = dir.path().join("w.csv");
    write_windows_csv(&windows, &synthetic_windows(50, 1)).unwrap();
    let (s, w) = (small.to_str().unwrap(), windows.to_str().unwrap());
    let ron = dir.path().join("small.ron");
    let out = spikelane(&["import", "--model", s, "--out", ron.to_str().unwrap()]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("does not fit"));
    for cmd in ["eval", "profile"] {
        let msg = fails(&[cmd, "--model", s, "--windows", w]);
        assert!(msg.contains("input has 2 values"), "{cmd}: {msg}");
    }
    let msg = fails(&["stream", "--model", s, "--stdin"]);
    assert!(msg.contains("input has 2 values"), "stream: {msg}");
    // A recurrent graph streams windowed (each update re-runs the window), not continuously.
    let recurrent = fixtures.join("recurrent.nir");
    let r = recurrent.to_str().unwrap();
    let msg = fails(&["stream", "--model", r, "--stdin", "--continuous"]);
    assert!(
        msg.contains("is recurrent") && msg.contains("only windowed"),
        "{msg}"
    );
}

/// `import` and `export` never overwrite what they read.
#[test]
fn interchange_refuses_to_overwrite_its_input() {
    let dir = tempfile::tempdir().unwrap();
    let graph = dir.path().join("paper.nir");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/nir/paper.nir"),
        &graph,
    )
    .unwrap();
    let before = std::fs::read(&graph).unwrap();
    let g = graph.to_str().unwrap();
    for args in [
        ["import", "--model", g, "--out", g],
        ["export", "--model", g, "--out", g],
    ] {
        let o = spikelane(&args);
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("is also an input"), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read(&graph).unwrap(), before);
}
