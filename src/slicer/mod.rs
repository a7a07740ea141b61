//! Slicer: mesh → layers → loops → perimeters + infill → toolpaths → G-code (SPEC §2).
//!
//! Library first, plain data between the steps:
//! - [`input::load_stl`] / [`input::validate_mesh`]: a validated, repaired [`SolidMesh`];
//! - [`place_on_bed`]: the part dropped on the bed and centred, checked against the build volume;
//! - [`slice_solid`] / [`slice_mesh`]: [`Layers`] (islands: outer contours and holes);
//! - [`plan_toolpaths`]: [`Toolpaths`] (perimeters, narrow-region rule, rectilinear infill, order);
//! - [`compute_stats`]: [`SliceStats`] (lengths, material, time, wall thickness, per layer);
//! - [`PrintRegions`]: what each island of each layer is made of and where it lies (for the
//!   thermal stage's local strains; written into the G-code as region comments);
//! - [`write_gcode`]: the G-code program.
//!
//! [`slice_file`] runs them all. The default settings are the study's process
//! ([`SliceSettings::study_default`]).

pub mod gcode;
pub mod input;
pub mod motion;
pub mod polygon;
pub mod regions;
pub mod settings;
pub mod slice;
pub mod stats;
pub mod toolpath;
pub mod wall_measure;

pub use gcode::write_gcode;
pub use input::{MeshReport, SolidMesh, load_stl, validate_mesh};
pub use motion::{bead_area_mm2, e_per_mm};
pub use polygon::{Island, Point2};
pub use regions::{PrintRegions, Region, RegionKind, RegionLayer};
pub use settings::{NarrowRule, Overrides, Printer, SliceSettings};
pub use slice::{Layer, Layers, slice_solid};
pub use stats::{LayerStats, SliceStats, WallClass, compute_stats};
pub use toolpath::{Feature, Hollow, IslandPlan, LayerPaths, Path, Toolpaths, plan_toolpaths};

use crate::error::{Error, Result};
use crate::geometry::Mesh;
use std::path::Path as FsPath;

/// Validates `mesh` and slices it (in the mesh's own frame, layers from its lowest point).
pub fn slice_mesh(mesh: &Mesh, settings: &SliceSettings) -> Result<Layers> {
    slice_solid(&validate_mesh(mesh)?, settings)
}

/// Where the part was put: the translation applied to the mesh, mm.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Placement {
    pub translation_mm: [f64; 3],
    pub size_mm: [f64; 3],
}

/// Drops the part onto the bed (lowest point at z = 0) and, with `center_on_bed`, centres its
/// footprint on the bed; refuses a part that does not fit the printer's build volume.
pub fn place_on_bed(solid: &mut SolidMesh, s: &SliceSettings) -> Result<Placement> {
    let (lo, hi) = solid
        .mesh
        .aabb()
        .ok_or_else(|| Error::input("mesh", "has no vertices", "give a mesh with triangles"))?;
    let size = hi - lo;
    let p = &s.printer;
    if size.x > p.bed_x_mm || size.y > p.bed_y_mm || size.z > p.max_z_mm {
        return Err(Error::input(
            format!("part size {:.1} × {:.1} × {:.1} mm", size.x, size.y, size.z),
            format!(
                "does not fit the build volume {} × {} × {} mm of the printer profile ({})",
                p.bed_x_mm, p.bed_y_mm, p.max_z_mm, p.name
            ),
            "scale the part down, or give a printer profile (--profile) with a larger bed_x_mm / bed_y_mm / max_z_mm",
        ));
    }
    let t = if p.center_on_bed {
        [
            0.5 * p.bed_x_mm - 0.5 * (lo.x + hi.x),
            0.5 * p.bed_y_mm - 0.5 * (lo.y + hi.y),
            -lo.z,
        ]
    } else {
        [0.0, 0.0, -lo.z]
    };
    if !p.center_on_bed && (lo.x < 0.0 || lo.y < 0.0 || hi.x > p.bed_x_mm || hi.y > p.bed_y_mm) {
        return Err(Error::input(
            "part position",
            format!(
                "x {:.1}..{:.1}, y {:.1}..{:.1} mm lies off the bed 0..{} × 0..{} mm (center_on_bed = false)",
                lo.x, hi.x, lo.y, hi.y, p.bed_x_mm, p.bed_y_mm
            ),
            "set center_on_bed = true in the printer profile, or move the part onto the bed",
        ));
    }
    for v in &mut solid.mesh.vertices {
        v[0] += t[0];
        v[1] += t[1];
        v[2] += t[2];
    }
    Ok(Placement {
        translation_mm: t,
        size_mm: [size.x, size.y, size.z],
    })
}

/// The result of a whole slice.
#[derive(Clone, Debug)]
pub struct SliceJob {
    pub report: MeshReport,
    pub placement: Placement,
    pub layers: Layers,
    pub toolpaths: Toolpaths,
    pub stats: SliceStats,
}

/// Places, slices, plans and measures a validated mesh.
pub fn slice_solid_job(mut solid: SolidMesh, settings: &SliceSettings) -> Result<SliceJob> {
    let placement = place_on_bed(&mut solid, settings)?;
    let layers = slice_solid(&solid, settings)?;
    let mut toolpaths = plan_toolpaths(&layers, settings);
    toolpaths.placement_mm = placement.translation_mm;
    wall_measure::measure_infilled_walls(&mut toolpaths, &layers, &solid.mesh)?;
    let factors = stats::speed_factors(&toolpaths, settings);
    let stats = compute_stats(
        &toolpaths,
        settings,
        &factors,
        solid.report.volume_mm3,
        layers.sliced_volume_mm3(),
    );
    if stats.filament_mm <= 0.0 {
        return Err(Error::input(
            format!(
                "part {:.3} × {:.3} × {:.3} mm",
                placement.size_mm[0], placement.size_mm[1], placement.size_mm[2]
            ),
            format!(
                "no layer has room for a single {} mm bead: nothing would be printed",
                settings.extrusion_width_mm
            ),
            "scale the part up, or use a narrower extrusion_width_mm (and nozzle)",
        ));
    }
    Ok(SliceJob {
        report: solid.report,
        placement,
        layers,
        toolpaths,
        stats,
    })
}

/// Loads, validates, places, slices, plans and measures an STL file.
pub fn slice_file(path: &FsPath, settings: &SliceSettings) -> Result<SliceJob> {
    slice_solid_job(load_stl(path)?, settings)
}
pub mod preview;
