//! Writing outputs without losing data.
//!
//! - Every file is written atomically ([`spikelane_datasets::io::write_atomic`]: a temporary
//!   beside it, then a rename; a symbolic link is followed, a read-only file or a directory
//!   refused).
//! - A file output is checked before any work ([`check_out`]): a directory, a read-only file
//!   (through a link too) or one of the command's inputs is refused with a message saying so,
//!   and temporaries that a killed earlier run left in its directory are removed.
//! - `spikelane run` builds its directory aside and swaps it in whole ([`RunDir`]).

use anyhow::{Context, bail};
use spikelane_datasets::DataError;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A temporary this old is no longer being written: a killed run left it.
const STALE: Duration = Duration::from_secs(60);

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    write_bytes(path, text.as_bytes())
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    spikelane_datasets::io::write_atomic::<DataError>(path, |w| {
        w.write_all(bytes).map_err(|e| DataError::io(path, e))
    })
    .with_context(|| format!("writing {}", path.display()))
}

/// True when `a` and `b` name the same existing file (through links, hard links included).
fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        (ma.dev(), ma.ino()) == (mb.dev(), mb.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    }
}

/// Checks that the file output `path` of flag `flag` can be written: its directory exists,
/// and it (or the file its link points to) is not a directory, a read-only file or one of
/// `inputs`; then removes the stale temporaries of its directory.
pub fn check_out(flag: &str, path: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    let shown = path.display();
    let via = match std::fs::read_link(path) {
        Ok(to) => format!(" (the link's target {})", to.display()),
        Err(_) => String::new(),
    };
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => bail!("{flag} {shown} is a directory{via}; give a file name"),
        Ok(m) if m.permissions().readonly() => bail!(
            "{flag} {shown} is read-only{via}; spikelane does not replace protected files: make \
             it writable or choose another name"
        ),
        Ok(_) => {
            if let Some(input) = inputs.iter().find(|i| same_file(path, i)) {
                bail!(
                    "{flag} {shown} is also an input ({}){via}: refusing to overwrite it",
                    input.display()
                );
            }
        }
        // Missing, or a link to a file not written yet.
        Err(_) => {
            let dir = parent(path);
            if via.is_empty() && !dir.is_dir() {
                bail!(
                    "cannot write {flag} {shown}: directory {} does not exist",
                    dir.display()
                );
            }
        }
    }
    if let Err(e) = spikelane_datasets::io::remove_stale_temporaries(parent(path), STALE) {
        tracing::debug!("{e}");
    }
    Ok(())
}

/// The directory of `path` (`.` for a bare name).
fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The file that marks a directory as the output of `spikelane run`.
pub const RUN_MARKER: &str = ".spikelane-run";

/// The output directory of `spikelane run`, built aside in `OUT.partial-PID` and renamed to
/// `OUT` only when the run completes, so `OUT` always holds one whole run: the previous one
/// until the new one is complete. A directory left by a killed run (its process gone) is
/// removed by the next run into the same `OUT`; one left by a failed run is removed at once.
#[derive(Debug)]
pub struct RunDir {
    out: PathBuf,
    work: PathBuf,
    committed: bool,
}

impl RunDir {
    /// Prepares `out` for a run reading `inputs`. `out` may be missing, empty or a previous
    /// run's output (it has [`RUN_MARKER`]); any other directory is refused unless `force`
    /// (it is then replaced whole). A file, a symbolic link, a directory holding the current
    /// directory or one of the inputs is always refused.
    pub fn prepare(out: &Path, force: bool, inputs: &[PathBuf]) -> anyhow::Result<RunDir> {
        let shown = out.display();
        let Some(name) = out.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            bail!("--out {shown} does not name a directory that spikelane run can replace");
        };
        match std::fs::symlink_metadata(out) {
            Err(_) => {}
            Ok(m) if m.file_type().is_symlink() => bail!(
                "--out {shown} is a symbolic link; give the directory itself (spikelane run \
                 replaces its output directory whole)"
            ),
            Ok(m) if !m.is_dir() => bail!("--out {shown} exists and is not a directory"),
            Ok(_) => {
                let canonical = out.canonicalize()?;
                if std::env::current_dir().is_ok_and(|cwd| cwd.starts_with(&canonical)) {
                    bail!("--out {shown} holds the current directory: refusing to replace it");
                }
                if let Some(input) = inputs
                    .iter()
                    .find(|i| i.canonicalize().is_ok_and(|c| c.starts_with(&canonical)))
                {
                    bail!(
                        "input {} lies inside --out {shown}, which spikelane run replaces whole",
                        input.display()
                    );
                }
                let mut entries = std::fs::read_dir(out)
                    .with_context(|| format!("reading {shown}"))?
                    .peekable();
                let ours = out.join(RUN_MARKER).is_file();
                if entries.peek().is_some() && !ours && !force {
                    bail!(
                        "--out {shown} is not empty and is not the output of a previous \
                         spikelane run (no {RUN_MARKER}); choose another directory, or give \
                         --force to replace it whole"
                    );
                }
            }
        }
        let dir = parent(out).to_path_buf();
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        remove_stale_runs(&dir, &name, out);
        let work = dir.join(format!("{name}.partial-{}", std::process::id()));
        if work.exists() {
            std::fs::remove_dir_all(&work)
                .with_context(|| format!("removing {}", work.display()))?;
        }
        std::fs::create_dir(&work).with_context(|| format!("creating {}", work.display()))?;
        Ok(RunDir {
            out: out.to_path_buf(),
            work,
            committed: false,
        })
    }

    /// Where the run writes its files until [`RunDir::commit`].
    pub fn work(&self) -> &Path {
        &self.work
    }

    /// Marks the work directory as a run's output and puts it in place of `out` (the previous
    /// output, if any, is removed).
    pub fn commit(mut self) -> anyhow::Result<()> {
        let marker = format!(
            "written by spikelane {} run; `spikelane run` may replace this directory whole\n",
            env!("CARGO_PKG_VERSION")
        );
        write_text(&self.work.join(RUN_MARKER), &marker)?;
        let old = self.work.with_file_name(format!(
            "{}.old-{}",
            self.out.file_name().unwrap_or_default().to_string_lossy(),
            std::process::id()
        ));
        let replaces = self.out.exists();
        if replaces {
            std::fs::rename(&self.out, &old)
                .with_context(|| format!("moving the previous {} aside", self.out.display()))?;
        }
        std::fs::rename(&self.work, &self.out).with_context(|| {
            format!("renaming {} to {}", self.work.display(), self.out.display())
        })?;
        self.committed = true;
        if replaces {
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("removing the previous output {}", old.display()))?;
        }
        Ok(())
    }
}

impl Drop for RunDir {
    /// A run that did not complete leaves nothing behind.
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.work);
        }
    }
}

/// True when no process `pid` runs (Linux: no `/proc/PID`); false where that cannot be told.
fn process_gone(pid: u32) -> bool {
    let proc = Path::new("/proc");
    proc.join("self").exists() && !proc.join(pid.to_string()).exists()
}

/// Removes `NAME.partial-PID` and `NAME.old-PID` in `dir` whose process is gone; an `old`
/// one is put back as `out` when a run was killed between its two renames.
fn remove_stale_runs(dir: &Path, name: &str, out: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(name)) else {
            continue;
        };
        let (old, pid) = match (rest.strip_prefix(".partial-"), rest.strip_prefix(".old-")) {
            (Some(pid), _) => (false, pid),
            (_, Some(pid)) => (true, pid),
            _ => continue,
        };
        if !pid.parse().is_ok_and(process_gone) {
            continue;
        }
        let path = entry.path();
        if old && !out.exists() && std::fs::rename(&path, out).is_ok() {
            tracing::warn!("restored {} from an interrupted run", out.display());
        } else if std::fs::remove_dir_all(&path).is_ok() {
            tracing::info!("removed {} (left by an interrupted run)", path.display());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_out_refuses_directories_read_only_files_and_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.csv");
        std::fs::write(&file, "x").unwrap();
        let err =
            |p: &Path, inputs: &[&Path]| check_out("--out", p, inputs).unwrap_err().to_string();
        assert!(err(dir.path(), &[]).ends_with("is a directory; give a file name"));
        assert!(err(&file, &[&file]).contains("is also an input"));
        let alias = dir.path().join("./a.csv");
        assert!(err(&alias, &[&file]).contains("is also an input"));
        check_out("--out", &file, &[]).unwrap();
        assert!(err(&dir.path().join("no/such.csv"), &[]).contains("does not exist"));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // A link is followed, as the atomic write follows it: its target is checked.
            let link = dir.path().join("link.csv");
            std::os::unix::fs::symlink(&file, &link).unwrap();
            check_out("--out", &link, &[]).unwrap();
            assert!(err(&link, &[&file]).contains("is also an input"));
            let dangling = dir.path().join("dangling.csv");
            std::os::unix::fs::symlink(dir.path().join("new.csv"), &dangling).unwrap();
            check_out("--out", &dangling, &[]).unwrap();
            std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o444)).unwrap();
            assert!(err(&file, &[]).contains("is read-only; spikelane does not replace"));
            let e = err(&link, &[]);
            assert!(e.contains("is read-only (the link's target"), "{e}");
        }
        // A killed run's temporary (over a minute old) in the directory goes.
        let stale = dir.path().join(".tmp.spikelane.a.csv.abc123");
        std::fs::write(&stale, "partial").unwrap();
        let old = std::time::SystemTime::now() - Duration::from_secs(3600);
        std::fs::File::options()
            .write(true)
            .open(&stale)
            .unwrap()
            .set_modified(old)
            .unwrap();
        check_out("--out", &dir.path().join("b.csv"), &[]).unwrap();
        assert!(!stale.exists());
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn run_dir_replaces_its_own_output_whole_and_refuses_others() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("out");
        let first = RunDir::prepare(&out, false, &[]).unwrap();
        std::fs::write(first.work().join("a.txt"), "1").unwrap();
        assert!(!out.exists(), "nothing at OUT before the run completes");
        first.commit().unwrap();
        assert_eq!(names(&out), [RUN_MARKER, "a.txt"]);

        // A second run replaces it whole; a failed one leaves it as it was.
        let failed = RunDir::prepare(&out, false, &[]).unwrap();
        std::fs::write(failed.work().join("b.txt"), "2").unwrap();
        drop(failed);
        assert_eq!(names(root.path()), ["out"]);
        let second = RunDir::prepare(&out, false, &[]).unwrap();
        std::fs::write(second.work().join("b.txt"), "2").unwrap();
        second.commit().unwrap();
        assert_eq!(names(&out), [RUN_MARKER, "b.txt"]);
        assert_eq!(names(root.path()), ["out"]);

        // A directory of other files needs --force; inputs inside OUT are refused even then.
        let other = root.path().join("other");
        std::fs::create_dir(&other).unwrap();
        std::fs::write(other.join("notes.txt"), "keep").unwrap();
        let e = RunDir::prepare(&other, false, &[]).unwrap_err().to_string();
        assert!(
            e.contains("not the output of a previous spikelane run"),
            "{e}"
        );
        let inputs = [other.join("notes.txt")];
        let e = RunDir::prepare(&other, true, &inputs)
            .unwrap_err()
            .to_string();
        assert!(e.contains("lies inside --out"), "{e}");
        RunDir::prepare(&other, true, &[])
            .unwrap()
            .commit()
            .unwrap();
        assert_eq!(names(&other), [RUN_MARKER]);
        let file = root.path().join("file");
        std::fs::write(&file, "").unwrap();
        let e = RunDir::prepare(&file, true, &[]).unwrap_err().to_string();
        assert!(e.contains("is not a directory"), "{e}");
    }

    #[test]
    fn a_killed_runs_directories_are_removed_or_restored_by_the_next_run() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("out");
        // No process has this id (Linux ids stay below 2^22).
        let dead = u32::MAX;
        std::fs::create_dir(root.path().join(format!("out.partial-{dead}"))).unwrap();
        std::fs::create_dir(root.path().join(format!("out.old-{dead}"))).unwrap();
        std::fs::write(root.path().join(format!("out.old-{dead}/r.md")), "old").unwrap();
        let live = format!("out.partial-{}", std::process::id());
        let run = RunDir::prepare(&out, false, &[]).unwrap();
        // The killed run's previous output is back at OUT, its partial directory gone.
        assert_eq!(names(&out), ["r.md"]);
        assert_eq!(names(root.path()), ["out", live.as_str()]);
        drop(run);
    }
}
