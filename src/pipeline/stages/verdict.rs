//! The verdict stage: each particle's local stress and Weibull failure probability under the
//! design load, and the packing's expected broken share (issue 12).

use super::BODIES_VTK;
use super::CONTACTS_VTK;
use super::WORST_VTK;
use super::scoped;
use crate::dem_bridge::analysis::analyse;
use crate::dem_bridge::validate::Packed;
use crate::dem_bridge::verdict::{StrengthOptions, StrengthProfile, judge, study_strength};
use crate::error::{Error, Result};
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use crate::pipeline::scene::Scene;
use serde::{Deserialize, Serialize};

/// The verdict and the analysis behind it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct VerdictResult {
    pub verdict: serde_json::Value,
    pub analysis: serde_json::Value,
    pub pass: bool,
    /// Load at which 0.1 % break over the design load (`None`: never reached).
    pub safety_factor: Option<f64>,
    /// Figure files written in the stage directory.
    pub figures: Vec<String>,
}

/// The material's strength section (the scene's material profile, or the study's).
pub(super) fn strength_of(scene: &Scene) -> Result<StrengthProfile> {
    match &scene.print.material {
        Some(p) => {
            StrengthProfile::from_file(p).map_err(|e| scoped(&scene.origin, "[print] material", e))
        }
        None => Ok(study_strength()),
    }
}

pub(super) fn verdict_stage(
    runner: &mut Runner<'_>,
    packed: &Cached<Packed>,
) -> Result<Cached<VerdictResult>> {
    let scene = runner.scene;
    let strength = strength_of(scene)?;
    let design = scene.verdict.design_load_kpa.ok_or_else(|| {
        Error::input(
            format!("{}: [verdict] design_load_kpa", scene.origin),
            "the verdict needs a design load",
            "set design_load_kpa, e.g. 700",
        )
    })?;
    let opts = StrengthOptions::of(super::super::presets::Preset::of(scene.fidelity).strength);
    let key = (
        &packed.hash,
        design,
        &strength,
        scene.furnace.powder_bed,
        &opts,
    );
    let done = runner.stage(StageId::Verdict, &key, |dir| {
        let p = &packed.value;
        let analysis = analyse(&p.packing, p.sphericity);
        let (verdict, detail) = judge(
            &p.packing,
            &analysis,
            design,
            &strength,
            scene.furnace.powder_bed,
            &opts,
        )?;
        crate::dem_bridge::export::write_bodies_vtk(&dir.join(BODIES_VTK), &p.packing, &analysis)?;
        crate::dem_bridge::export::write_contacts_vtk(&dir.join(CONTACTS_VTK), &p.packing)?;
        detail.write_worst_vtk(&dir.join(WORST_VTK), &verdict, &opts)?;
        let mut figures = Vec::new();
        let svg = crate::dem_bridge::plots::broken_fraction_svg(&verdict)?;
        crate::output::write_bytes_atomic(&dir.join("broken_fraction.svg"), &[], svg.as_bytes())?;
        figures.push("broken_fraction.svg".to_string());
        for (name, svg) in crate::dem_bridge::plots::figures(&p.packing, &analysis)? {
            let file = format!("{name}.svg");
            crate::output::write_bytes_atomic(&dir.join(&file), &[], svg.as_bytes())?;
            figures.push(file);
        }
        Ok(VerdictResult {
            pass: verdict.pass,
            safety_factor: verdict.safety_factor,
            verdict: serde_json::to_value(&verdict).unwrap_or_default(),
            analysis: serde_json::to_value(&analysis).unwrap_or_default(),
            figures,
        })
    })?;
    if scene.goals.contains(&crate::pipeline::Goal::Verdict) {
        runner.publish("bodies_vtk", &done.dir.join(BODIES_VTK), BODIES_VTK)?;
        runner.publish("contacts_vtk", &done.dir.join(CONTACTS_VTK), CONTACTS_VTK)?;
        runner.publish("worst_particles_vtk", &done.dir.join(WORST_VTK), WORST_VTK)?;
    }
    let a = &done.value.analysis;
    let v = &done.value.verdict;
    runner.figures(
        StageId::Verdict,
        serde_json::json!({
            "pass": done.value.pass,
            "strength_model": v.get("strength_model"),
            "broken_fraction": v.get("broken_fraction"),
            "allowed_broken_fraction": v.get("allowed_broken_fraction"),
            "load_at_0p1pct_broken_kpa": v.get("load_at_0p1pct_broken_kpa"),
            "load_at_1pct_broken_kpa": v.get("load_at_1pct_broken_kpa"),
            "safety_factor": done.value.safety_factor,
            "design_load_kpa": design,
            "load_model": v.get("load_model"),
            "worst_particles": v.get("worst_particles"),
            "averaged_stress_q999_mpa": v.pointer("/heterogeneity/stress_q999_mpa"),
            "sigma0_mpa": v.pointer("/material/sigma0_mpa"),
            "porosity_interior": a.get("porosity_interior"),
            "k_tail": a.pointer("/forces/k_tail"),
            "dist_type": a.pointer("/forces/dist_type"),
            "max_stress_ratio": v.get("max_stress_ratio"),
        }),
    );
    Ok(done)
}
