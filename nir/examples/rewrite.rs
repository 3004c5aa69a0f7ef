//! Reads every `.nir` file of a directory and writes it again with this crate's writer, for
//! `scripts/check_nir_roundtrip.py` (Python's `nir.read` and snnTorch on the rewritten files).
//!
//! ```sh
//! cargo run -p spikelane-nir --example rewrite -- tests/fixtures/nir /tmp/nir-rust
//! ```

use spikelane_nir::NirFile;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let [from, to] = args.as_slice() else {
        return Err("usage: rewrite FROM_DIR TO_DIR".into());
    };
    std::fs::create_dir_all(to)?;
    let mut paths: Vec<PathBuf> = std::fs::read_dir(from)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    paths.retain(|p| p.extension().is_some_and(|e| e == "nir"));
    paths.sort();
    for path in paths {
        let file = NirFile::read(&path)?;
        let out = to.join(path.file_name().ok_or("no file name")?);
        file.write(&out)?;
        println!("{} -> {}", path.display(), out.display());
    }
    Ok(())
}
