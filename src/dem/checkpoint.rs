//! Checkpoints: the complete state of a scene run in one binary file, written atomically, so a
//! killed run resumes to the same result as an uninterrupted one (bit-identical: the state is
//! stored exactly — f64 bit patterns — and the trajectory does not depend on when the
//! neighbour list is rebuilt or on the thread count).
//!
//! Format: the magic line `AGGFAB-DEM-CHECKPOINT v7\n`, then a postcard (serde) encoding of
//! [`Checkpoint`]. Postcard does not describe its fields, so any change to a serialized type
//! (a new profile key, say) must bump the version: an old file then gets "written by an older
//! aggfab" instead of "damaged". `tests/fixtures/dem/pour-3.ckpt` pins the layout: its test
//! fails until the version is bumped and the fixture rewritten.

use super::Fidelity;
use super::scene::{BodySpec, SceneConfig, SceneState};
use super::sim::SimState;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The current format's first line.
pub const MAGIC: &[u8] = b"AGGFAB-DEM-CHECKPOINT v7\n";

/// Older formats, with what each predates.
const OLDER: [(&[u8], &str); 6] = [
    (
        b"AGGFAB-DEM-CHECKPOINT v1\n",
        "v1: before the piston's overlap guard",
    ),
    (
        b"AGGFAB-DEM-CHECKPOINT v2\n",
        "v2: before the staged lattice release",
    ),
    (
        b"AGGFAB-DEM-CHECKPOINT v3\n",
        "v3: before the `[contact] merge` profile key",
    ),
    (
        b"AGGFAB-DEM-CHECKPOINT v4\n",
        "v4: before the `[time] dashpot_velocity` profile key",
    ),
    (
        b"AGGFAB-DEM-CHECKPOINT v5\n",
        "v5: before the per-phase run figures",
    ),
    (
        b"AGGFAB-DEM-CHECKPOINT v6\n",
        "v6: before the staged release's bed top (a landing must be on the bed)",
    ),
];

/// Everything a run needs to continue.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    pub cfg: SceneConfig,
    pub spec: BodySpec,
    pub fidelity: Fidelity,
    pub scene: SceneState,
    pub sim: SimState,
}

/// Writes a checkpoint atomically (never a half-written file, never over an input).
pub fn write(path: &Path, ck: &Checkpoint, inputs: &[PathBuf]) -> Result<()> {
    let bytes = postcard::to_stdvec(ck)
        .map_err(|e| Error::Internal(format!("checkpoint encoding: {e}")))?;
    let inputs: Vec<&Path> = inputs.iter().map(|p| p.as_path()).collect();
    crate::output::write_atomic(path, &inputs, |w| {
        w.write_all(MAGIC)?;
        w.write_all(&bytes)
    })
}

/// Reads a checkpoint; a file that is not one, or is truncated, is an input error.
pub fn read(path: &Path) -> Result<Checkpoint> {
    let bytes = std::fs::read(path).map_err(|e| Error::unreadable(path, &e))?;
    if let Some((_, what)) = OLDER.iter().find(|(magic, _)| bytes.starts_with(magic)) {
        return Err(Error::input(
            path.display().to_string(),
            format!(
                "is a checkpoint of an older aggfab ({what}); it cannot be resumed by this version"
            ),
            "start the run again (its inputs are unchanged), or finish it with the aggfab that wrote it",
        ));
    }
    let Some(body) = bytes.strip_prefix(MAGIC) else {
        return Err(Error::input(
            path.display().to_string(),
            "is not an aggfab DEM checkpoint (v7)",
            "give a file written by `aggfab pack --checkpoint FILE`",
        ));
    };
    postcard::from_bytes(body).map_err(|e| {
        Error::input(
            path.display().to_string(),
            format!("the checkpoint is damaged or truncated ({e})"),
            "resume from an intact checkpoint, or start the run again",
        )
    })
}
