//! The thermal stage: debinding mass loss and sintering shrinkage of the sliced part.

use super::SliceResult;
use super::THERMAL_CSV;
use super::THERMAL_SVG;
use super::file_key;
use super::preset;
use super::scoped;
use crate::error::Result;
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use crate::slicer::{self};
use crate::thermal::{
    DebindSettings, FurnaceProgram, PartGeometry, ShrinkageTotals, ThermalMaterial,
};
use serde::{Deserialize, Serialize};

/// The furnace.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ThermalResult {
    pub part: String,
    pub program: String,
    pub fidelity: crate::thermal::Fidelity,
    pub powder_bed: bool,
    pub shrinkage: ShrinkageTotals,
    /// `aggfab thermal --json`'s record (None when no goal needs the mass loss).
    pub summary: Option<serde_json::Value>,
    /// Which models ran (a run models only what it needs).
    pub models: Vec<String>,
}

pub(super) fn thermal_stage(
    runner: &mut Runner<'_>,
    slice: &Cached<SliceResult>,
) -> Result<Cached<ThermalResult>> {
    let scene = runner.scene;
    let origin = scene.origin.clone();
    let fidelity = preset(scene).thermal;
    // The mass-loss curve is computed only when someone reads it.
    let mass_loss = scene.goals.iter().any(|g| {
        matches!(
            g,
            crate::pipeline::Goal::Thermal | crate::pipeline::Goal::Report
        )
    });
    let key = (
        &slice.hash,
        &scene.furnace,
        file_key(&scene.furnace.program)?,
        file_key(&scene.print.material)?,
        fidelity,
        mass_loss,
    );
    let done = runner.stage(StageId::Thermal, &key, |dir| {
        let material = match &scene.print.material {
            Some(p) => ThermalMaterial::from_toml_file(p)
                .map_err(|e| scoped(&origin, "[print] material", e))?,
            None => ThermalMaterial::study(),
        };
        let program = match &scene.furnace.program {
            Some(p) => FurnaceProgram::from_toml_file(p)
                .map_err(|e| scoped(&origin, "[furnace] program", e))?,
            None => FurnaceProgram::study(),
        };
        let input = slicer::stats::ThermalInput::from(&slice.value.stats);
        let part = PartGeometry::from_slice(&input, "the part")?;
        let run = crate::thermal::simulate(&crate::thermal::Request {
            material: &material,
            program: &program,
            part: &part,
            powder_bed: scene.furnace.powder_bed,
            fidelity,
            mass_loss,
            settings: DebindSettings::default(),
        })?;
        let summary = crate::thermal::ThermalSummary::new(&run);
        if summary.is_some() {
            let pts = crate::thermal::curves::history(&run, &program, &material)?;
            crate::output::write_atomic(&dir.join(THERMAL_CSV), &[], |w| {
                crate::thermal::curves::write_csv(w, &pts)
            })?;
            let svg = crate::thermal::curves::render_svg(
                &pts,
                &format!("{} — {}", part.label, program.name),
            )?;
            crate::output::write_bytes_atomic(&dir.join(THERMAL_SVG), &[], svg.as_bytes())?;
        }
        Ok(ThermalResult {
            part: part.label.clone(),
            program: program.name.clone(),
            fidelity,
            powder_bed: scene.furnace.powder_bed,
            shrinkage: run.shrinkage.summary(),
            summary: summary.map(|s| serde_json::to_value(&s).unwrap_or_default()),
            models: run.work.models.iter().map(|m| m.to_string()).collect(),
        })
    })?;
    if scene.goals.contains(&crate::pipeline::Goal::Thermal) && done.value.summary.is_some() {
        runner.publish("thermal_csv", &done.dir.join(THERMAL_CSV), THERMAL_CSV)?;
        runner.publish("thermal_plot", &done.dir.join(THERMAL_SVG), THERMAL_SVG)?;
    }
    let t = &done.value;
    let get = |k: &str| {
        t.summary
            .as_ref()
            .and_then(|s| s.get(k))
            .cloned()
            .unwrap_or(serde_json::Value::Null)
    };
    runner.figures(
        StageId::Thermal,
        serde_json::json!({
            "fidelity": t.fidelity,
            "models": t.models,
            "shrinkage_ld_pct": t.shrinkage.ld_pct,
            "shrinkage_pd_pct": t.shrinkage.pd_pct,
            "shrinkage_ld_sd_pct": t.shrinkage.ld_sd_pct,
            "shrinkage_pd_sd_pct": t.shrinkage.pd_sd_pct,
            "mass_loss_partial_debind_pct": get("mass_loss_partial_debind_pct"),
            "mass_loss_total_pct": get("mass_loss_total_pct"),
            "peak_mass_loss_rate_pct_per_min": get("peak_mass_loss_rate_pct_per_min"),
            "defect_risk": get("defect_risk"),
        }),
    );
    Ok(done)
}
