//! The compensate stage: the print that sinters to the nominal shape (pre-distorted by
//! default, or scaled), with its residual distortion and the sintered-vs-nominal picture.

use super::COMPENSATED_STL;
use super::COMPENSATION_SVG;
use super::PART_STL;
use super::ShapeResult;
use super::SliceResult;
use super::ThermalResult;
use super::read_mesh;
use super::slice_settings;
use super::thermal::{numerics, slice_regions};
use crate::error::Result;
use crate::geometry::Vec3;
use crate::geometry::stl::{StlFormat, write_stl_file};
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use crate::thermal::compensate::{CompensationMode, CompensationSettings, compensate_local};
use crate::thermal::from_slice::Printer;
use crate::thermal::overlay::{self, OverlayCase};
use serde::{Deserialize, Serialize};

/// The pre-compensated print.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompensateResult {
    pub report: serde_json::Value,
    pub mode: CompensationMode,
    pub scale_ld: f64,
    pub scale_pd: f64,
    pub residual_distortion_mm: f64,
    pub residual_distortion_affine_mm: f64,
}

pub(super) fn compensate_stage(
    runner: &mut Runner<'_>,
    shape: &Cached<ShapeResult>,
    slice: &Cached<SliceResult>,
    thermal: &Cached<ThermalResult>,
) -> Result<Cached<CompensateResult>> {
    let scene = runner.scene;
    let mode = scene.furnace.compensation.unwrap_or_default();
    let num = numerics(scene);
    let key = (
        (&shape.hash, &slice.hash, &thermal.hash),
        mode,
        num.local.cell_mm,
    );
    let stl = shape.dir.join(PART_STL);
    let strains = thermal.value.strains;
    let done = runner.stage(StageId::Compensate, &key, |dir| {
        let mesh = read_mesh(&stl)?;
        let regions = slice_regions(slice)?;
        let capsules = shape
            .value
            .shape
            .as_ref()
            .map(|s| s.capsules.clone())
            .unwrap_or_default();
        // The part is in the print frame: PD = +z; compensated prints are sliced as the part.
        let printer = Printer {
            settings: slice_settings(scene)?,
            pd: Vec3::z(),
        };
        let run = compensate_local(
            &mesh,
            &capsules,
            Some(&regions),
            &printer,
            &strains,
            &num.local,
            &CompensationSettings {
                mode,
                ..CompensationSettings::default()
            },
        )?;
        write_stl_file(
            &dir.join(COMPENSATED_STL),
            &run.output,
            StlFormat::Binary,
            &[],
        )?;
        let r = &run.report;
        let uncompensated =
            crate::thermal::compensate::deviation(&run.sintered_nominal, &mesh, false)?;
        let svg = overlay::render(
            &mesh,
            &[
                OverlayCase {
                    sintered: &run.sintered_output.aligned,
                    signed_mm: &run.sintered_output.signed_mm,
                    caption: format!(
                        "{} print, sintered (largest deviation {:.3} mm)",
                        mode.name(),
                        r.residual_distortion_mm
                    ),
                },
                OverlayCase {
                    sintered: &run.sintered_nominal,
                    signed_mm: &uncompensated.signed_mm,
                    caption: "printed at nominal size, sintered".into(),
                },
            ],
            "Predicted sintered part (colour: deviation from nominal) over the nominal (grey)",
        )?;
        crate::output::write_bytes_atomic(&dir.join(COMPENSATION_SVG), &[], svg.as_bytes())?;
        Ok(CompensateResult {
            mode,
            scale_ld: r.boxes.scale_ld,
            scale_pd: r.boxes.scale_pd,
            residual_distortion_mm: r.residual_distortion_mm,
            residual_distortion_affine_mm: r.residual_distortion_affine_mm,
            report: serde_json::to_value(r).unwrap_or_default(),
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
            "mode": done.value.mode,
            "scale_ld": done.value.scale_ld,
            "scale_pd": done.value.scale_pd,
            "residual_distortion_mm": done.value.residual_distortion_mm,
            "residual_distortion_affine_mm": done.value.residual_distortion_affine_mm,
            "nominal_bbox_mm": r.get("nominal_bbox_mm"),
            "compensated_bbox_mm": r.get("compensated_bbox_mm"),
            "predicted_sintered_bbox_mm": r.get("predicted_sintered_bbox_mm"),
        }),
    );
    Ok(done)
}
