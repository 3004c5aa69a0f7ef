//! Model files are a stable format. The fixtures in `tests/fixtures/` (a small SNN with learned
//! β, ESN and LSTM) were written by commit 64e0b6c; every later build must load them, predict
//! the probabilities stored next to them bit for bit (`<kind>.probs`: f32 bit patterns in hex,
//! 8 probe windows × 3 classes), and write them again byte for byte.

use spikelane_models::ModelFile;
use std::path::{Path, PathBuf};

const WINDOWS: usize = 8;

/// The probe windows (normalised features, 12 steps × 5 values each).
fn probe() -> Vec<f32> {
    (0..WINDOWS * 60)
        .map(|i| ((i * 37 % 23) as f32 - 11.0) * 0.15)
        .collect()
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

#[test]
fn fixtures_load_predict_and_rewrite_identically() {
    for kind in ["snn", "esn", "lstm"] {
        let path = fixture(&format!("{kind}.ron"));
        let text = std::fs::read_to_string(&path).unwrap();
        let file = ModelFile::parse(&path, &text).unwrap();
        assert_eq!(file.to_ron(), text, "{kind}: parsed and serialised again");
        let mut model = file.model(&path).unwrap();
        let rewritten = ModelFile::new(
            &*model,
            file.normalisation.clone(),
            file.step_seconds,
            file.provenance.clone(),
        );
        assert_eq!(
            rewritten.to_ron(),
            text,
            "{kind}: written from the loaded model"
        );
        let mut probs = vec![0.0; WINDOWS * 3];
        model.predict_proba(&probe(), &mut probs);
        let bits: String = probs
            .iter()
            .map(|p| format!("{:08x}\n", p.to_bits()))
            .collect();
        let want = std::fs::read_to_string(fixture(&format!("{kind}.probs"))).unwrap();
        assert_eq!(bits, want, "{kind}: probabilities");
    }
}

/// A 3 MB field that RON cannot parse is quoted in its error; the message is cut (found by the
/// fuzzer: 6 MB messages) and still names the file and the place.
#[test]
fn a_huge_unparsable_field_gives_a_short_message() {
    let path = fixture("snn.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let huge = "x".repeat(3 << 20);
    let broken = text.replacen("reset: Subtract", &format!("reset: {huge}"), 1);
    let message = ModelFile::parse(&path, &broken).unwrap_err().to_string();
    assert!(message.len() < 4096, "{} bytes", message.len());
    assert!(
        message.contains("snn.ron: not a spikelane model file"),
        "{message}"
    );
    assert!(message.contains("xxxxxxxx…"), "{message}");
}
