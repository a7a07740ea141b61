//! The scenes of SPEC §4 — pouring (porosity study) and lattice fill + settle + piston
//! compression (stress study), either optionally pressed to a design load — their profiles,
//! the fidelity preset, the insertions, and the run loop with progress, checkpoints and VTK
//! frames.
//!
//! - [`profile`]: the scene profile (TOML) and its typed, validated [`SceneConfig`];
//! - [`preset`]: what fast / standard / paper set in a scene;
//! - [`insertion`]: the pour's batches and the compression's lattice (shared with the LAMMPS
//!   deck planner);
//! - [`time_step`]: the step and its stability limit;
//! - [`run`]: the phase machine ([`SceneRun`]) and the finished packing.

pub mod insertion;
pub mod preset;
pub mod profile;
pub mod release;
pub mod run;
pub mod time_step;

pub use crate::fidelity::Fidelity;
pub(crate) use insertion::pour_batch;
pub use insertion::{Draw, LatticeFill, lattice_fill};
pub use profile::{
    COMPRESS_PROFILE, CompressSection, ContactSection, ContainerDiameter, ContainerSection,
    Damping, LoadSection, OutputSection, POUR_PROFILE, ParticlesSection, PourSection, Protocol,
    SceneConfig, SceneKind, TimeSection,
};
pub use run::{Phase, Piston, SceneRun, SceneState};
pub use time_step::{TimeStep, time_step};

use super::body::BodyTemplate;
use super::checkpoint;
use super::packing::Packing;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Body templates of a scene and how often each is drawn.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BodySpec {
    pub templates: Vec<BodyTemplate>,
    /// Relative frequency of each template (same length, > 0).
    pub weights: Vec<f64>,
    pub count: usize,
}

impl BodySpec {
    /// Smallest capsule diameter of any template, m (at scale 1).
    pub fn dp_min_m(&self) -> f64 {
        self.templates
            .iter()
            .map(|t| t.dp_min_m)
            .fold(f64::INFINITY, f64::min)
    }

    /// Longest overall particle length of any template, m (at scale 1).
    pub fn length_max_m(&self) -> f64 {
        self.templates
            .iter()
            .map(|t| t.length_m)
            .fold(0.0, f64::max)
    }

    /// Farthest any body reaches from its centre of mass, m, at the largest size of a
    /// polydispersity `poly`.
    pub fn reach_m(&self, poly: f64) -> f64 {
        self.templates
            .iter()
            .map(|t| t.bounding_radius_m)
            .fold(0.0, f64::max)
            * (1.0 + poly)
    }

    pub fn single(template: BodyTemplate, count: usize) -> BodySpec {
        BodySpec {
            templates: vec![template],
            weights: vec![1.0],
            count,
        }
    }
}

/// Progress of a run, for a progress bar.
#[derive(Clone, Debug)]
pub struct Progress {
    pub phase: &'static str,
    pub simulated_s: f64,
    /// Estimate of the total simulated time, s.
    pub total_s: f64,
    pub steps: u64,
    pub bodies: usize,
    pub steps_per_s: f64,
    /// Bytes the simulation holds.
    pub memory_bytes: usize,
}

/// How to run: threads, seed, side outputs.
pub struct RunOptions<'a> {
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    pub seed: u64,
    /// The preset the scene was prepared with ([`Fidelity::apply`]); recorded in the results.
    pub fidelity: Fidelity,
    /// Write the state here periodically (atomically).
    pub checkpoint: Option<PathBuf>,
    /// Wall-clock seconds between checkpoints.
    pub checkpoint_interval_s: f64,
    pub vtk_dir: Option<PathBuf>,
    pub progress: Option<&'a mut (dyn FnMut(&Progress) + Send)>,
    /// Files the run reads (never overwritten).
    pub inputs: Vec<PathBuf>,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        RunOptions {
            threads: None,
            seed: 1,
            fidelity: Fidelity::Paper,
            checkpoint: None,
            checkpoint_interval_s: 60.0,
            vtk_dir: None,
            progress: None,
            inputs: Vec::new(),
        }
    }
}

fn with_pool<T: Send>(threads: Option<usize>, f: impl FnOnce(usize) -> T + Send) -> Result<T> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            return Err(Error::input(
                "--threads",
                "0 threads",
                "give --threads 1 or more",
            ));
        }
        b = b.num_threads(t);
    }
    let pool = b
        .build()
        .map_err(|e| Error::Internal(format!("thread pool: {e}")))?;
    let n = pool.current_num_threads();
    Ok(pool.install(|| f(n)))
}

/// Runs a scene from the start to the finished packing.
pub fn run_scene(cfg: &SceneConfig, spec: &BodySpec, mut opts: RunOptions) -> Result<Packing> {
    finish(
        SceneRun::new(cfg, spec, opts.seed, opts.fidelity)?,
        &mut opts,
    )
}

/// Resumes a checkpointed run to the finished packing.
pub fn resume_scene(path: &Path, mut opts: RunOptions) -> Result<Packing> {
    finish(
        SceneRun::from_checkpoint(checkpoint::read(path)?)?,
        &mut opts,
    )
}

/// Runs `run` to its end in a pool of `opts.threads` workers and gives the packing.
fn finish(mut run: SceneRun, opts: &mut RunOptions) -> Result<Packing> {
    let threads = opts.threads;
    with_pool(threads, move |n| {
        run.run(opts, None)?;
        Ok(run.packing(n))
    })?
}

/// Runs a scene to the finished packing, continuing from the checkpoint at `opts.checkpoint`
/// when that file exists and holds this very scene (same profile, bodies, seed and preset):
/// a long `validate` killed half-way resumes where its last checkpoint left it. A checkpoint of
/// another scene is an error, never silently restarted over.
pub fn run_or_resume_scene(
    cfg: &SceneConfig,
    spec: &BodySpec,
    opts: RunOptions,
) -> Result<Packing> {
    let Some(path) = opts.checkpoint.clone().filter(|p| p.exists()) else {
        return run_scene(cfg, spec, opts);
    };
    let ck = checkpoint::read(&path)?;
    let differs = if ck.cfg != *cfg {
        Some("scene profile")
    } else if postcard::to_stdvec(&ck.spec).ok() != postcard::to_stdvec(spec).ok() {
        Some("bodies")
    } else if ck.scene.seed != opts.seed {
        Some("seed")
    } else if ck.fidelity != opts.fidelity {
        Some("fidelity")
    } else {
        None
    };
    if let Some(what) = differs {
        return Err(Error::input(
            path.display().to_string(),
            format!("is a checkpoint of another scene (its {what} differs from this run's)"),
            "delete it, or give another --checkpoint path, to start this run afresh",
        ));
    }
    let mut opts = opts;
    finish(SceneRun::from_checkpoint(ck)?, &mut opts)
}

/// Runs `f` inside a pool of `threads` workers (for callers that drive a [`SceneRun`]).
pub fn in_pool<T: Send>(threads: Option<usize>, f: impl FnOnce(usize) -> T + Send) -> Result<T> {
    with_pool(threads, f)
}
