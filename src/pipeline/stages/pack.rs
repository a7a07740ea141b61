//! The pack stage: the sintered shapes packed by the DEM.

use super::PACKING_JSON;
use super::SinterResult;
use super::preset;
use super::scoped;
use super::strength_of;
use crate::dem_bridge::validate::{BodySource, Packed, ValidateRequest, pack};
use crate::error::{Error, Result};
use crate::pipeline::cache::{Cached, hash_file};
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use crate::pipeline::scene::Scene;
use std::path::PathBuf;

/// The DEM scene a packing runs: a built-in kind, or a scene profile path.
pub(super) fn scene_kind(scene: &Scene) -> Result<(crate::dem::SceneKind, Option<PathBuf>)> {
    let name = scene
        .packing
        .scene
        .clone()
        .unwrap_or_else(|| "compress".into());
    match name.as_str() {
        "pour" => Ok((crate::dem::SceneKind::Pour, None)),
        "compress" => Ok((crate::dem::SceneKind::Compress, None)),
        path => {
            // Scene::parse already resolved the path against the scene file's directory.
            let p = PathBuf::from(path);
            let table = crate::profile::load_table(&p)
                .map_err(|e| scoped(&scene.origin, "[packing] scene", e))?;
            let kind = table
                .get("scene")
                .and_then(|s| s.get("kind"))
                .and_then(|k| k.as_str())
                .unwrap_or("");
            let kind: crate::dem::SceneKind = kind.parse().map_err(|_| {
                Error::input(
                    format!("{}: [packing] scene", scene.origin),
                    format!(
                        "{} has no [scene] kind = \"pour\" | \"compress\"",
                        p.display()
                    ),
                    "use pour, compress, or a DEM scene profile",
                )
            })?;
            Ok((kind, Some(p)))
        }
    }
}

pub(super) fn validate_request(scene: &Scene, sinter: &SinterResult) -> Result<ValidateRequest> {
    let (kind, profile) = scene_kind(scene)?;
    let p = preset(scene);
    Ok(ValidateRequest {
        body: BodySource::Capsules {
            name: "sintered part".into(),
            capsules: sinter.sintered.capsules.clone(),
        },
        scene: kind,
        profile,
        count: scene.packing.count,
        fidelity: p.dem,
        threads: scene.packing.threads,
        seed: scene.packing.seed.unwrap_or(1),
        design_load_kpa: scene.verdict.design_load_kpa.unwrap_or(1.0),
        load_model: crate::dem_bridge::validate::LoadModel::default_for(p.dem),
        strength: strength_of(scene)?,
        powder_bed: scene.furnace.powder_bed,
        resolution: p.geometry,
        strength_options: crate::dem_bridge::verdict::StrengthOptions::of(p.strength),
        checkpoint: None,
        checkpoint_every_s: 60.0,
    })
}

pub(super) fn pack_stage(
    runner: &mut Runner<'_>,
    sinter: &Cached<SinterResult>,
) -> Result<Cached<Packed>> {
    let scene = runner.scene;
    let req = validate_request(scene, &sinter.value)?;
    let (kind, profile) = scene_kind(scene)?;
    let key = (
        &sinter.hash,
        kind.name(),
        profile.as_ref().map(|p| hash_file(p)).transpose()?,
        req.count,
        req.fidelity,
        req.seed,
        // Not the thread count: results are bit-identical for any (tests/it/dem_physics.rs).
        req.load_model,
        // The piston presses the design load into the packing; a linear model leaves it out.
        (req.load_model == crate::dem_bridge::validate::LoadModel::Piston)
            .then_some(req.design_load_kpa),
        req.strength.sintered_density_kg_per_m3,
    );
    let observer = runner.opts.observer.clone();
    let done = runner.stage(StageId::Pack, &key, |dir| {
        let packed = match &observer {
            Some(o) => {
                let mut progress = |p: &crate::dem::scene::Progress| o.dem_progress(p);
                pack(&req, Some(&mut progress))?
            }
            None => pack(&req, None)?,
        };
        let json = serde_json::to_vec(&packed.packing)
            .map_err(|e| Error::Internal(format!("encoding the packing: {e}")))?;
        crate::output::write_bytes_atomic(&dir.join(PACKING_JSON), &[], &json)?;
        Ok(packed)
    })?;
    if scene.goals.contains(&crate::pipeline::Goal::Packing) {
        runner.publish("packing", &done.dir.join(PACKING_JSON), PACKING_JSON)?;
    }
    let st = &done.value.packing.stats;
    runner.figures(
        StageId::Pack,
        serde_json::json!({
            "scene": kind.name(),
            "bodies": st.bodies,
            "porosity": st.porosity,
            "steps": st.steps,
            "simulated_s": st.simulated_s,
            "wall_s": st.wall_s,
            "max_overlap_dp": st.max_overlap_dp,
            "stop_reason": st.stop_reason,
            // What the DEM modelled (only what the scene needs: no rotation for frictionless
            // spheres, no tangential springs at μ = 0).
            "models": st.features,
        }),
    );
    Ok(done)
}
