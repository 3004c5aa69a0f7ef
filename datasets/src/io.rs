//! Crash-safe output: everything is written to a temporary file beside the target and renamed
//! over it only once complete, so a crash never leaves a half-written file.
//!
//! What happens to what is already at the target path, deliberately:
//! - a regular file is replaced (the new file gets mode 0644);
//! - a read-only file is not: the write is refused, naming the file (replacing it by a rename
//!   would bypass the protection its owner set);
//! - a directory is refused, naming it;
//! - a symbolic link is followed: the file it points to is replaced and the link stays (as a
//!   shell's `>` does).
//!
//! The temporary is `.tmp.spikelane.<name>.<6 random characters>` in the target's directory.
//! One left by a killed process is removed by the next write of the same file (once a minute
//! old), and [`remove_stale_temporaries`] removes a directory's (for a program's start).

use crate::DataError;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The prefix of every temporary (see the module docs).
pub const TEMP_PREFIX: &str = ".tmp.spikelane.";

/// Random characters at the end of a temporary's name.
const TEMP_RANDOM: usize = 6;

/// True if `name` is a temporary's, of the file `of` when given.
fn is_temporary(name: &str, of: Option<&str>) -> bool {
    let Some(rest) = name.strip_prefix(TEMP_PREFIX) else {
        return false;
    };
    let Some((file, random)) = rest.rsplit_once('.') else {
        return false;
    };
    random.len() == TEMP_RANDOM
        && random.bytes().all(|b| b.is_ascii_alphanumeric())
        && !file.is_empty()
        && of.is_none_or(|o| o == file)
}

/// True if `meta` is a file's, last modified at least `age` ago.
fn older_than(meta: &std::fs::Metadata, age: Duration) -> bool {
    meta.is_file()
        && meta
            .modified()
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|a| a >= age)
}

/// The file a write of `path` replaces: `path`, or the file its symbolic link points to.
fn resolve(path: &Path) -> Result<PathBuf, DataError> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(_) => return Ok(path.to_path_buf()),
    };
    if !meta.file_type().is_symlink() {
        return Ok(path.to_path_buf());
    }
    // Follow the chain of links (at most 40, as the kernel does) to its last target, which may
    // not exist yet.
    let mut target = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&target) {
            Ok(m) if m.file_type().is_symlink() => {
                let next = std::fs::read_link(&target).map_err(|e| DataError::io(&target, e))?;
                target = match target.parent() {
                    Some(dir) if next.is_relative() => dir.join(next),
                    _ => next,
                };
            }
            _ => return Ok(target),
        }
    }
    Err(DataError::Inconsistent {
        path: path.to_path_buf(),
        message: "too many levels of symbolic links: not written".into(),
    })
}

/// Checks what is at `target` (see the module docs); `path` is what the caller named.
fn check_target(path: &Path, target: &Path) -> Result<(), DataError> {
    let Ok(meta) = std::fs::metadata(target) else {
        return Ok(());
    };
    let shown = if path == target {
        String::new()
    } else {
        format!(" (the target of the link {})", path.display())
    };
    if meta.is_dir() {
        return Err(DataError::Inconsistent {
            path: target.to_path_buf(),
            message: format!("is a directory{shown}: expected the path of a file to write"),
        });
    }
    if meta.permissions().readonly() {
        return Err(DataError::Inconsistent {
            path: target.to_path_buf(),
            message: format!(
                "is read-only{shown}: not replaced (make it writable or remove it first)"
            ),
        });
    }
    Ok(())
}

/// Removes the temporaries of `dir` (see the module docs) not modified for `age` (one being
/// written is modified continually); returns the removed paths.
pub fn remove_stale_temporaries(dir: &Path, age: Duration) -> Result<Vec<PathBuf>, DataError> {
    let mut removed = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(removed),
        Err(e) => return Err(DataError::io(dir, e)),
    };
    for entry in entries {
        let entry = entry.map_err(|e| DataError::io(dir, e))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if is_temporary(name, None) && entry.metadata().is_ok_and(|m| older_than(&m, age)) {
            let p = entry.path();
            std::fs::remove_file(&p).map_err(|e| DataError::io(&p, e))?;
            removed.push(p);
        }
    }
    Ok(removed)
}

/// Removes the temporaries of earlier writes of the file `name` left by a killed process (a
/// minute old or more).
fn remove_own_temporaries(dir: &Path, name: &str) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries.flatten() {
            let n = entry.file_name();
            let Some(n) = n.to_str() else { continue };
            if is_temporary(n, Some(name))
                && entry
                    .metadata()
                    .is_ok_and(|m| older_than(&m, Duration::from_secs(60)))
            {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// Writes `path` atomically: `fill` writes into a buffered temporary file in the same directory,
/// which is flushed, synced and renamed to `path` only if `fill` succeeds. See the module docs
/// for links, read-only files and directories at `path`.
pub fn write_atomic<E>(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> Result<(), E>,
) -> Result<(), E>
where
    E: From<DataError>,
{
    let target = resolve(path)?;
    check_target(path, &target)?;
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = target.file_name().map_or_else(
        || "output".to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    remove_own_temporaries(dir, &name);
    let tmp = tempfile::Builder::new()
        .prefix(&format!("{TEMP_PREFIX}{name}."))
        .rand_bytes(TEMP_RANDOM)
        .tempfile_in(dir)
        .map_err(|e| DataError::io(&target, e))?;
    let mut writer = BufWriter::new(tmp);
    fill(&mut writer)?;
    let tmp = writer
        .into_inner()
        .map_err(|e| DataError::io(&target, e.into_error()))?;
    set_readable(tmp.as_file()).map_err(|e| DataError::io(&target, e))?;
    tmp.as_file()
        .sync_all()
        .map_err(|e| DataError::io(&target, e))?;
    tmp.persist(&target)
        .map_err(|e| DataError::io(&target, e.error))?;
    Ok(())
}

/// Temporary files are created owner-only (0600); outputs get the usual 0644.
#[cfg(unix)]
fn set_readable(file: &std::fs::File) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    file.set_permissions(std::fs::Permissions::from_mode(0o644))
}

#[cfg(not(unix))]
fn set_readable(_file: &std::fs::File) -> std::io::Result<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_fill_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        let r: Result<(), DataError> = write_atomic(&path, |w| {
            w.write_all(b"partial").unwrap();
            Err(DataError::Empty {
                path: path.clone(),
                what: "test".into(),
            })
        });
        assert!(r.is_err());
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    fn write(path: &Path, text: &str) -> Result<(), DataError> {
        write_atomic::<DataError>(path, |w| {
            w.write_all(text.as_bytes())
                .map_err(|e| DataError::io(path, e))
        })
    }

    #[test]
    fn a_directory_is_refused_and_said_once() {
        // Was: "Is a directory (os error 21): Is a directory (os error 21)".
        let dir = tempfile::tempdir().unwrap();
        let err = write(dir.path(), "x").unwrap_err().to_string();
        assert!(
            err.contains("is a directory: expected the path of a file"),
            "{err}"
        );
        assert!(!err.contains("os error"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn a_read_only_file_is_not_replaced() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ro.txt");
        std::fs::write(&path, "old").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).unwrap();
        let err = write(&path, "new").unwrap_err().to_string();
        assert!(err.contains("ro.txt: is read-only: not replaced"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary left"
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_is_followed_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.csv");
        std::fs::write(&real, "old").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink("real.csv", &link).unwrap();
        write(&link, "new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
        // A dangling link: its target is created.
        let dangling = dir.path().join("dangling.csv");
        std::os::unix::fs::symlink("made.csv", &dangling).unwrap();
        write(&dangling, "made").unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.path().join("made.csv")).unwrap(),
            "made"
        );
    }

    #[test]
    fn temporaries_are_named_and_stale_ones_removed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.csv");
        // Temporaries left by killed writes of w.csv and of x.csv; files that are not ours.
        let left = dir.path().join(".tmp.spikelane.w.csv.abc123");
        let other = dir.path().join(".tmp.spikelane.x.csv.def456");
        let foreign = dir.path().join(".tmpAbCdEf");
        let named = dir.path().join(".tmp.spikelane.notes");
        let old = std::time::SystemTime::now() - Duration::from_secs(3600);
        for p in [&left, &other, &foreign, &named] {
            std::fs::write(p, "half").unwrap();
            std::fs::File::options()
                .write(true)
                .open(p)
                .unwrap()
                .set_modified(old)
                .unwrap();
        }
        let seen = std::cell::RefCell::new(Vec::new());
        write_atomic::<DataError>(&path, |w| {
            // While it is written, the temporary is beside the target, named after it.
            for e in std::fs::read_dir(dir.path()).unwrap() {
                seen.borrow_mut()
                    .push(e.unwrap().file_name().into_string().unwrap());
            }
            w.write_all(b"new").map_err(|e| DataError::io("x", e))
        })
        .unwrap();
        let seen = seen.into_inner();
        let current: Vec<&String> = seen
            .iter()
            .filter(|n| is_temporary(n, Some("w.csv")) && !n.ends_with("abc123"))
            .collect();
        assert_eq!(current.len(), 1, "{seen:?}");
        assert!(current[0].starts_with(".tmp.spikelane.w.csv."), "{seen:?}");
        assert!(
            !left.exists(),
            "the stale temporary of w.csv is removed by its next write"
        );
        assert!(other.exists());
        let removed = remove_stale_temporaries(dir.path(), Duration::from_secs(60)).unwrap();
        assert_eq!(removed, vec![other.clone()]);
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, vec![".tmp.spikelane.notes", ".tmpAbCdEf", "w.csv"]);
        // A fresh temporary (being written) is left alone.
        std::fs::write(&other, "busy").unwrap();
        assert!(
            remove_stale_temporaries(dir.path(), Duration::from_secs(60))
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn successful_fill_replaces_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        std::fs::write(&path, "old").unwrap();
        write_atomic::<DataError>(&path, |w| {
            w.write_all(b"new").map_err(|e| DataError::io("x", e))
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o644);
        }
    }
}
