//! Stage results cached by a content hash of their inputs, in the run's output directory.
//!
//! Each stage's key is the JSON of everything it reads (its settings, the content hashes of the
//! files it reads, and the hashes of its upstream stages' results) plus aggfab's version. The
//! stage runs in a fresh temporary directory, writes its files and finally `result.json`, and
//! the directory is renamed to `<out>/.aggfab-cache/<stage>-<hash>/` in one step. A run that is
//! interrupted therefore leaves every finished stage valid and reusable, and no half-written one
//! that could be mistaken for finished; the next run resumes from the last finished stage.

use crate::error::{Error, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::fs;
use std::path::{Path, PathBuf};

/// The cache folder inside a run's output directory.
pub const CACHE_DIR: &str = ".aggfab-cache";

/// A stage's result and where it lives.
#[derive(Clone, Debug)]
pub struct Cached<T> {
    pub value: T,
    /// Content hash of the stage's inputs (hex).
    pub hash: String,
    /// The stage's directory: its files are here.
    pub dir: PathBuf,
    /// Whether the result came from an earlier run.
    pub reused: bool,
}

/// The build that computes: aggfab's version and a hash of the running executable, so that a
/// new release or a rebuilt development binary recomputes rather than trusts old results
/// (physics may have changed without a version bump). Reading the binary once costs
/// milliseconds; where it cannot be read the version alone is used.
fn build_salt() -> &'static str {
    static SALT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    SALT.get_or_init(|| {
        let exe = std::env::current_exe().ok().and_then(|p| fs::read(p).ok());
        match exe {
            Some(bytes) => format!(
                "{}+{}",
                env!("CARGO_PKG_VERSION"),
                &blake3::hash(&bytes).to_hex()[..16]
            ),
            None => env!("CARGO_PKG_VERSION").to_string(),
        }
    })
}

/// Content hash of a key (any serialisable value), salted with the build ([`build_salt`]).
pub fn hash_key(stage: &str, key: &impl Serialize) -> Result<String> {
    let json = serde_json::to_vec(key)
        .map_err(|e| Error::Internal(format!("hashing the {stage} inputs: {e}")))?;
    let mut h = blake3::Hasher::new();
    h.update(build_salt().as_bytes());
    h.update(b"\0");
    h.update(stage.as_bytes());
    h.update(b"\0");
    h.update(&json);
    Ok(h.finalize().to_hex()[..20].to_string())
}

/// Content hash of a file (for profile and STL inputs).
pub fn hash_file(path: &Path) -> Result<String> {
    let bytes = fs::read(path).map_err(|e| Error::unreadable(path, &e))?;
    Ok(blake3::hash(&bytes).to_hex()[..20].to_string())
}

/// Returns the cached result of `stage` for `key`, or computes it with `compute(dir)` (which
/// writes any files into `dir`) and stores it. `force` recomputes even when a result exists.
pub fn cached<T, F>(
    out_dir: &Path,
    stage: &str,
    key: &impl Serialize,
    force: bool,
    compute: F,
) -> Result<Cached<T>>
where
    T: Serialize + DeserializeOwned,
    F: FnOnce(&Path) -> Result<T>,
{
    let hash = hash_key(stage, key)?;
    let root = out_dir.join(CACHE_DIR);
    let dir = root.join(format!("{stage}-{hash}"));
    let result_path = dir.join("result.json");
    if !force && result_path.is_file() {
        let text = fs::read_to_string(&result_path)
            .map_err(|e| Error::io(&result_path, "read the cached result", e))?;
        if let Ok(value) = serde_json::from_str::<T>(&text) {
            return Ok(Cached {
                value,
                hash,
                dir,
                reused: true,
            });
        }
        // An unreadable result (older format): recompute it.
    }
    fs::create_dir_all(&root).map_err(|e| Error::io(&root, "create the cache directory", e))?;
    let tmp = root.join(format!(".{stage}-{hash}.tmp-{}", std::process::id()));
    if tmp.exists() {
        let _ = fs::remove_dir_all(&tmp);
    }
    fs::create_dir(&tmp).map_err(|e| Error::io(&tmp, "create a stage directory", e))?;
    let outcome = compute(&tmp).and_then(|value| {
        let json = serde_json::to_vec_pretty(&value)
            .map_err(|e| Error::Internal(format!("encoding the {stage} result: {e}")))?;
        crate::output::write_bytes_atomic(&tmp.join("result.json"), &[], &json)?;
        Ok(value)
    });
    let value = match outcome {
        Ok(v) => v,
        Err(e) => {
            let _ = fs::remove_dir_all(&tmp);
            return Err(e);
        }
    };
    // A forced rerun replaces a finished directory. Deleting it in place could be interrupted
    // with `result.json` still there and other files gone, which the next run would take for
    // finished: it is moved aside in one step first (a `.tmp-` name that `sweep` removes).
    let old = root.join(format!(".{stage}-{hash}.tmp-old-{}", std::process::id()));
    if dir.exists() {
        if old.exists() {
            let _ = fs::remove_dir_all(&old);
        }
        fs::rename(&dir, &old).map_err(|e| Error::io(&dir, "replace the old stage result", e))?;
    }
    fs::rename(&tmp, &dir).map_err(|e| Error::io(&dir, "move the finished stage into place", e))?;
    if old.exists() {
        let _ = fs::remove_dir_all(&old);
    }
    Ok(Cached {
        value,
        hash,
        dir,
        reused: false,
    })
}

/// Removes temporary stage directories left by killed runs, and results of stages that are
/// no longer current for any key kept in `keep` (stage-hash directory names).
pub fn sweep(out_dir: &Path, keep: &[String]) {
    let root = out_dir.join(CACHE_DIR);
    let Ok(entries) = fs::read_dir(&root) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let stale_tmp = name.starts_with('.') && name.contains(".tmp-");
        let superseded = !name.starts_with('.') && !keep.contains(&name);
        if stale_tmp || superseded {
            let _ = fs::remove_dir_all(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    #[test]
    fn second_call_reuses_and_a_changed_key_recomputes() {
        let dir = tempfile::tempdir().unwrap();
        let calls = Cell::new(0);
        let compute = |d: &Path| {
            calls.set(calls.get() + 1);
            fs::write(d.join("file.txt"), "content").unwrap();
            Ok(42u32)
        };
        let a = cached(dir.path(), "s", &("k", 1), false, compute).unwrap();
        assert!(!a.reused && a.value == 42 && a.dir.join("file.txt").is_file());
        let b = cached(dir.path(), "s", &("k", 1), false, compute).unwrap();
        assert!(b.reused && b.value == 42 && b.hash == a.hash);
        let c = cached(dir.path(), "s", &("k", 2), false, compute).unwrap();
        assert!(!c.reused && c.hash != a.hash);
        let d = cached(dir.path(), "s", &("k", 1), true, compute).unwrap();
        assert!(!d.reused);
        assert_eq!(calls.get(), 3);
    }

    #[test]
    fn a_failed_stage_leaves_nothing_that_looks_finished() {
        let dir = tempfile::tempdir().unwrap();
        let r: Result<Cached<u32>> = cached(dir.path(), "s", &1, false, |d| {
            fs::write(d.join("half.txt"), "x").unwrap();
            Err(Error::input("x", "boom", "none"))
        });
        assert!(r.is_err());
        let left: Vec<_> = fs::read_dir(dir.path().join(CACHE_DIR))
            .unwrap()
            .flatten()
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }
}
