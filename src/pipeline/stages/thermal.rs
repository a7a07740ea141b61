//! The thermal stage: debinding mass loss and sintering shrinkage of the sliced part, locally
//! per printed region (the slice stage's G-code carries the region map).

use super::PART_GCODE;
use super::PART_STL;
use super::ShapeResult;
use super::SliceResult;
use super::THERMAL_CSV;
use super::THERMAL_SVG;
use super::file_key;
use super::preset;
use super::read_mesh;
use super::scoped;
use crate::error::{Error, Result};
use crate::geometry::Vec3;
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use crate::pipeline::scene::{Fidelity, Scene};
use crate::slicer::{self, PrintRegions};
use crate::thermal::distortion::LocalPrediction;
use crate::thermal::{
    FurnaceProgram, Numerics, PartGeometry, ShrinkageTotals, StructureStrains, ThermalMaterial,
};
use serde::{Deserialize, Serialize};

/// The furnace.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ThermalResult {
    pub part: String,
    pub program: String,
    /// Which shrinkage model ran and why.
    pub shrinkage_model: String,
    pub powder_bed: bool,
    /// The part's predicted shrinkage: the changes of its bounding box (local prediction).
    pub shrinkage: ShrinkageTotals,
    /// Both calibration structures' strains in this program (what compensation needs).
    pub strains: StructureStrains,
    /// The local prediction of the print (dimensions, capsule axes).
    pub local: LocalPrediction,
    /// What no uniform scale undoes, mm.
    pub residual_distortion_mm: Option<f64>,
    /// `aggfab thermal --json`'s record (None when no goal needs the mass loss).
    pub summary: Option<serde_json::Value>,
    /// Which models ran (a run models only what it needs).
    pub models: Vec<String>,
}

/// The thermal numerics of a scene's fidelity preset.
pub fn numerics(scene: &Scene) -> Numerics {
    match scene.fidelity {
        Fidelity::Fast => Numerics::fast(),
        Fidelity::Standard => Numerics::standard(),
        Fidelity::Paper => Numerics::paper(),
    }
}

/// The region map of the slice stage's G-code.
pub fn slice_regions(slice: &Cached<SliceResult>) -> Result<PrintRegions> {
    let path = slice.dir.join(PART_GCODE);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::unreadable(&path, &e))?;
    PrintRegions::from_gcode(&text, &path.display().to_string()).unwrap_or_else(|| {
        Err(Error::Internal(format!(
            "{}: the slice stage's G-code carries no region map",
            path.display()
        )))
    })
}

pub(super) fn thermal_stage(
    runner: &mut Runner<'_>,
    shape: &Cached<ShapeResult>,
    slice: &Cached<SliceResult>,
) -> Result<Cached<ThermalResult>> {
    let scene = runner.scene;
    let origin = scene.origin.clone();
    // The scene's own choice wins over the preset's.
    let requested = scene
        .furnace
        .shrinkage_model
        .unwrap_or(preset(scene).thermal);
    let num = numerics(scene);
    // The mass-loss curve is computed only when someone reads it.
    let mass_loss = scene.goals.iter().any(|g| {
        matches!(
            g,
            crate::pipeline::Goal::Thermal | crate::pipeline::Goal::Report
        )
    });
    let key = (
        (&shape.hash, &slice.hash),
        &scene.furnace,
        file_key(&scene.furnace.program)?,
        file_key(&scene.print.material)?,
        requested,
        mass_loss,
        (
            num.local.cell_mm,
            num.debinding.cells,
            num.debinding.tolerances.rtol,
        ),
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
            shrinkage_model: requested,
            mass_loss,
            settings: num.debinding,
        })?;
        // The part is in the print frame (PD = +z); its print's regions are the G-code's.
        let mesh = read_mesh(&shape.dir.join(PART_STL))?;
        let regions = slice_regions(slice)?;
        let capsules = shape
            .value
            .shape
            .as_ref()
            .map(|s| s.capsules.clone())
            .unwrap_or_default();
        let strains = run.structures.strains();
        let local = crate::thermal::predict_local(
            &strains,
            &regions,
            Vec3::z(),
            Some(&mesh),
            &capsules,
            &num.local,
        )?;
        let summary = crate::thermal::ThermalSummary::new(&run, Some(&local));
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
        let p = &local.prediction;
        Ok(ThermalResult {
            part: part.label.clone(),
            program: program.name.clone(),
            shrinkage_model: run.shrinkage.model_reason.clone(),
            powder_bed: scene.furnace.powder_bed,
            shrinkage: ShrinkageTotals {
                ld_pct: p.shrinkage_ld_pct,
                ld_sd_pct: p.shrinkage_ld_sd_pct,
                pd_pct: p.shrinkage_pd_pct,
                pd_sd_pct: p.shrinkage_pd_sd_pct,
            },
            strains,
            local: local.prediction.clone(),
            residual_distortion_mm: local.residual_distortion_mm,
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
            "shrinkage_model": t.shrinkage_model,
            "models": t.models,
            "shrinkage_ld_pct": t.shrinkage.ld_pct,
            "shrinkage_pd_pct": t.shrinkage.pd_pct,
            "shrinkage_ld_sd_pct": t.shrinkage.ld_sd_pct,
            "shrinkage_pd_sd_pct": t.shrinkage.pd_sd_pct,
            "residual_distortion_mm": t.residual_distortion_mm,
            "mass_loss_partial_debind_pct": get("mass_loss_partial_debind_pct"),
            "mass_loss_total_pct": get("mass_loss_total_pct"),
            "peak_mass_loss_rate_pct_per_min": get("peak_mass_loss_rate_pct_per_min"),
            "defect_risk": get("defect_risk"),
        }),
    );
    Ok(done)
}
