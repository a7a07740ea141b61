//! The compensate stage: the part pre-scaled so that it sinters to nominal size.

use super::COMPENSATED_STL;
use super::PART_STL;
use super::ShapeResult;
use super::ThermalResult;
use super::read_mesh;
use crate::error::Result;
use crate::geometry::Vec3;
use crate::geometry::stl::{StlFormat, write_stl_file};
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use serde::{Deserialize, Serialize};

/// The pre-compensated print.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompensateResult {
    pub report: serde_json::Value,
    pub scale_ld: f64,
    pub scale_pd: f64,
}

pub(super) fn compensate_stage(
    runner: &mut Runner<'_>,
    shape: &Cached<ShapeResult>,
    thermal: &Cached<ThermalResult>,
) -> Result<Cached<CompensateResult>> {
    let key = (&shape.hash, &thermal.hash);
    let stl = shape.dir.join(PART_STL);
    let shrinkage = thermal.value.shrinkage;
    let done = runner.stage(StageId::Compensate, &key, |dir| {
        let mesh = read_mesh(&stl)?;
        // The part is in the print frame: PD = +z.
        let (scaled, report) =
            crate::thermal::compensate::compensate_totals(&mesh, &shrinkage, Vec3::z())?;
        write_stl_file(&dir.join(COMPENSATED_STL), &scaled, StlFormat::Binary, &[])?;
        Ok(CompensateResult {
            scale_ld: report.scale_ld,
            scale_pd: report.scale_pd,
            report: serde_json::to_value(&report).unwrap_or_default(),
        })
    })?;
    if runner
        .scene
        .goals
        .contains(&crate::pipeline::Goal::CompensatedStl)
    {
        runner.publish(
            "compensated_stl",
            &done.dir.join(COMPENSATED_STL),
            COMPENSATED_STL,
        )?;
    }
    let r = &done.value.report;
    runner.figures(
        StageId::Compensate,
        serde_json::json!({
            "scale_ld": done.value.scale_ld,
            "scale_pd": done.value.scale_pd,
            "nominal_bbox_mm": r.get("nominal_bbox_mm"),
            "compensated_bbox_mm": r.get("compensated_bbox_mm"),
            "predicted_sintered_bbox_mm": r.get("predicted_sintered_bbox_mm"),
        }),
    );
    Ok(done)
}
