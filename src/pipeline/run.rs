//! The runner: executes the planned stages in order, each through the content-hash cache, and
//! publishes the user-facing outputs at the top of the output directory.

use super::cache::{self, Cached};
use super::plan::{StageId, plan};
use super::scene::{Fidelity, Goal, Scene};
use crate::error::{Error, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// What a run reports while it works (the library draws nothing itself; the CLI's observer
/// prints stage lines and a progress bar).
pub trait Observer: Send + Sync {
    fn stage_started(&self, _stage: StageId) {}
    fn stage_finished(&self, _stage: StageId, _reused: bool, _wall_s: f64) {}
    fn stage_failed(&self, _stage: StageId) {}
    /// Progress of the DEM inside the pack stage.
    fn dem_progress(&self, _progress: &crate::dem::scene::Progress) {}
}

/// How to run a scene.
#[derive(Clone)]
pub struct RunOptions {
    /// Where outputs and the stage cache go (created if missing).
    pub out_dir: PathBuf,
    /// Recompute every stage even when a cached result matches.
    pub force: bool,
    /// Overrides the scene's fidelity.
    pub fidelity: Option<Fidelity>,
    /// Who hears about the run's progress (None: nobody).
    pub observer: Option<Arc<dyn Observer>>,
}

impl std::fmt::Debug for RunOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("out_dir", &self.out_dir)
            .field("force", &self.force)
            .field("fidelity", &self.fidelity)
            .field("observer", &self.observer.is_some())
            .finish()
    }
}

/// What `aggfab run` prints.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub scene: String,
    pub fidelity: Fidelity,
    /// What the preset trades, in words (from the measured tables of each stage).
    pub fidelity_trade: String,
    pub goals: Vec<Goal>,
    pub stages_planned: Vec<StageId>,
    pub stages_run: Vec<StageId>,
    pub stages_reused: Vec<StageId>,
    /// User-facing files, by name.
    pub outputs: BTreeMap<String, PathBuf>,
    /// Key figures of each stage.
    pub figures: BTreeMap<String, serde_json::Value>,
    /// The flow figures (porosity, tortuosities, permeability against Carman–Kozeny, the
    /// lattice's size and speed) when the scene asks for the permeability.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flow: Option<serde_json::Value>,
    pub wall_s: f64,
}

/// Runs `scene`; returns the summary. Every stage result is cached under the output directory,
/// so a rerun recomputes only the stages whose inputs changed.
pub fn run_scene(scene: &Scene, opts: &RunOptions) -> Result<RunSummary> {
    let started = Instant::now();
    let mut scene = scene.clone();
    if let Some(f) = opts.fidelity {
        scene.fidelity = f;
    }
    let stages = plan(&scene);
    super::stages::preflight(&scene, &stages)?;
    std::fs::create_dir_all(&opts.out_dir).map_err(|e| {
        Error::input(
            opts.out_dir.display().to_string(),
            format!("cannot create the output directory ({e})"),
            "choose a writable --out directory",
        )
    })?;
    let mut runner = Runner {
        scene: &scene,
        opts,
        kept: Vec::new(),
        summary: RunSummary {
            scene: scene.origin.clone(),
            fidelity: scene.fidelity,
            fidelity_trade: super::presets::Preset::of(scene.fidelity).trade.to_string(),
            goals: scene.goals.clone(),
            stages_planned: stages.clone(),
            stages_run: Vec::new(),
            stages_reused: Vec::new(),
            outputs: BTreeMap::new(),
            figures: BTreeMap::new(),
            flow: None,
            wall_s: 0.0,
        },
    };
    super::stages::execute(&mut runner, &stages)?;
    cache::sweep(&opts.out_dir, &runner.kept);
    runner.summary.wall_s = started.elapsed().as_secs_f64();
    let json = serde_json::to_vec_pretty(&runner.summary)
        .map_err(|e| Error::Internal(format!("encoding the run summary: {e}")))?;
    let path = opts.out_dir.join("summary.json");
    crate::output::write_bytes_atomic(&path, &[], &json)?;
    runner.summary.outputs.insert("summary".into(), path);
    Ok(runner.summary)
}

/// State shared by the stages of one run.
pub struct Runner<'a> {
    pub scene: &'a Scene,
    pub opts: &'a RunOptions,
    /// Cache directory names of this run's stages (everything else is swept).
    kept: Vec<String>,
    pub summary: RunSummary,
}

impl Runner<'_> {
    /// Runs or reuses one stage. `key` must hold everything the stage reads.
    pub fn stage<T, F>(
        &mut self,
        id: StageId,
        key: &impl Serialize,
        compute: F,
    ) -> Result<Cached<T>>
    where
        T: Serialize + DeserializeOwned,
        F: FnOnce(&Path) -> Result<T>,
    {
        let t0 = Instant::now();
        let obs = self.opts.observer.clone();
        if let Some(o) = &obs {
            o.stage_started(id);
        }
        let result = cache::cached(&self.opts.out_dir, id.name(), key, self.opts.force, compute);
        let done = match result {
            Ok(c) => c,
            Err(e) => {
                if let Some(o) = &obs {
                    o.stage_failed(id);
                }
                return Err(e);
            }
        };
        if let Some(o) = &obs {
            o.stage_finished(id, done.reused, t0.elapsed().as_secs_f64());
        }
        if done.reused {
            self.summary.stages_reused.push(id);
        } else {
            self.summary.stages_run.push(id);
        }
        self.kept.push(format!("{}-{}", id.name(), done.hash));
        Ok(done)
    }

    /// Copies a stage file to the top of the output directory under `name` (atomically).
    pub fn publish(&mut self, label: &str, from: &Path, name: &str) -> Result<PathBuf> {
        let to = self.opts.out_dir.join(name);
        let bytes = std::fs::read(from).map_err(|e| Error::io(from, "read a stage output", e))?;
        crate::output::write_bytes_atomic(&to, &[], &bytes)?;
        self.summary.outputs.insert(label.to_string(), to.clone());
        Ok(to)
    }

    /// Records a stage's key figures in the summary.
    pub fn figures(&mut self, stage: StageId, value: impl Serialize) {
        if let Ok(v) = serde_json::to_value(value) {
            self.summary.figures.insert(stage.name().to_string(), v);
        }
    }
}
