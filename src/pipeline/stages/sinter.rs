//! The sinter stage: the shape the DEM packs (nominal when compensated, else shrunk).

use super::ShapeResult;
use super::ThermalResult;
use super::preset;
use crate::dem_bridge::sintered::{AnisotropicScale, SinteredShape, sinter};
use crate::error::{Error, Result};
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use serde::{Deserialize, Serialize};

/// The sintered shape packed by the DEM.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SinterResult {
    pub compensated: bool,
    pub sintered: SinteredShape,
}

pub(super) fn sinter_stage(
    runner: &mut Runner<'_>,
    shape: &Cached<ShapeResult>,
    thermal: Option<&Cached<ThermalResult>>,
) -> Result<Cached<SinterResult>> {
    let scene = runner.scene;
    let compensated = scene.packing.compensated;
    let res = preset(scene).geometry;
    let Some(designed) = shape.value.shape.clone() else {
        return Err(Error::input(
            format!("{}: [part]", scene.origin),
            "the DEM needs the part as capsules, not an STL",
            "use a built-in or custom capsule shape",
        ));
    };
    // A compensated print sinters to nominal size; an uncompensated one shrinks as predicted.
    let shrink = if compensated {
        None
    } else {
        thermal.map(|t| t.value.shrinkage)
    };
    let key = (
        &shape.hash,
        compensated,
        shrink.map(|s| (s.ld_pct, s.pd_pct)),
        res,
    );
    let done = runner.stage(StageId::Sinter, &key, |_dir| {
        let scale = match shrink {
            None => AnisotropicScale::identity(),
            Some(s) => AnisotropicScale::from_shrinkage_pct(s.ld_pct, s.pd_pct, [0.0, 0.0, 1.0])?,
        };
        Ok(SinterResult {
            compensated,
            sintered: sinter(&designed, &scale, res)?,
        })
    })?;
    let s = &done.value.sintered;
    runner.figures(
        StageId::Sinter,
        serde_json::json!({
            "compensated": compensated,
            "scale_ld": s.scale.scale_ld,
            "scale_pd": s.scale.scale_pd,
            "volume_mm3": s.exact_volume_mm3,
            "capsule_volume_rel_error": s.volume_rel_error,
            "capsule_surface_rel_error": s.surface_rel_error,
        }),
    );
    Ok(done)
}
