//! The slice stage: the part sliced to G-code with the scene's print settings.

use super::LAYER_PREVIEW;
use super::PART_GCODE;
use super::PART_STL;
use super::ShapeResult;
use super::file_key;
use super::scoped;
use crate::error::Result;
use crate::geometry::Mesh;
use crate::pipeline::cache::Cached;
use crate::pipeline::plan::StageId;
use crate::pipeline::run::Runner;
use crate::pipeline::scene::Scene;
use crate::slicer::{self, Overrides, SliceSettings, SliceStats};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The print.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SliceResult {
    pub stats: SliceStats,
    pub repairs: Vec<String>,
}

/// The slicer settings a scene asks for: embedded defaults, the scene's profiles, its overrides.
pub fn slice_settings(scene: &Scene) -> Result<SliceSettings> {
    let profiles: Vec<&Path> = [&scene.print.printer, &scene.print.material]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    let overrides = Overrides {
        layer_height_mm: scene.print.layer_height_mm,
        first_layer_height_mm: None,
        infill_density: scene.print.infill,
        perimeters: scene.print.perimeters.map(i64::from),
    };
    SliceSettings::load(&profiles, &overrides).map_err(|e| scoped(&scene.origin, "[print]", e))
}

pub(super) fn slice_stage(
    runner: &mut Runner<'_>,
    shape: &Cached<ShapeResult>,
) -> Result<Cached<SliceResult>> {
    let scene = runner.scene;
    let settings = slice_settings(scene)?;
    let key = (
        &shape.hash,
        &scene.print,
        file_key(&scene.print.printer)?,
        file_key(&scene.print.material)?,
    );
    let stl = shape.dir.join(PART_STL);
    let done = runner.stage(StageId::Slice, &key, |dir| {
        let job = slicer::slice_file(&stl, &settings)?;
        let source = format!("{} (part of {})", PART_STL, scene.origin);
        crate::output::write_atomic(&dir.join(PART_GCODE), &[], |w| {
            slicer::write_gcode(w, &job.toolpaths, &settings, &job.stats, &source)
        })?;
        let shown = slicer::preview::representative_layers(&job.toolpaths);
        let svg = slicer::preview::layers_svg(&job.toolpaths, &shown)?;
        crate::output::write_bytes_atomic(&dir.join(LAYER_PREVIEW), &[], svg.as_bytes())?;
        Ok(SliceResult {
            repairs: job.report.repairs(),
            stats: job.stats,
        })
    })?;
    if scene.goals.contains(&crate::pipeline::Goal::Gcode) {
        runner.publish("gcode", &done.dir.join(PART_GCODE), PART_GCODE)?;
    }
    let st = &done.value.stats;
    runner.figures(
        StageId::Slice,
        serde_json::json!({
            "layers": st.layers,
            "hollow_layers": st.per_layer.iter().filter(|l| !l.infill_placed).count(),
            "filament_mm": st.filament_mm,
            "extruded_volume_mm3": st.extruded_volume_mm3,
            "solid_fraction": st.solid_fraction,
            "print_time_s": st.print_time_s,
        }),
    );
    Ok(done)
}

/// Reads a stage's STL back as a mesh.
pub fn read_mesh(path: &Path) -> Result<Mesh> {
    let data = crate::geometry::stl::read_stl_file(path)?;
    Ok(Mesh::from_soup(&data.triangles))
}
