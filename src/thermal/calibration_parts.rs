//! The parts SPEC §3 measured on, described the way every part is described: built as a mesh,
//! sliced with the study's process (`SliceSettings::study_default`), measured by the slicer
//! (wall classes, `slicer::wall_measure`; regions, `slicer::regions`). The calibration and the
//! prediction therefore agree on what a wall thickness is (issue 13: the fit once ran on
//! hand-estimated walls and the prediction on the slicer's, which disagreed by a factor of 2
//! on the tetrahedron's rods).
//!
//! - the calibration cuboids, 15 × 3.54 × 3.54 mm, 0 % or 100 % infill, lying (length along
//!   x, in the layer plane) or standing (length along PD);
//! - the printed tetrahedron (SPEC §1: 6 capsules of 3 mm on the edges of a 20 mm regular
//!   tetrahedron, one face on the bed) at the study's 50 % infill;
//! - the TGA specimen, a 2 mm piece of 1.75 mm filament (not printed: its wall is the same
//!   local thickness, computed for the short cylinder, [`cylinder_slab_mm`]).
//!
//! Each is built once per process and cached.

use super::from_slice::{Print, Printer};
use super::part::{CUBOID_LENGTH_MM, CUBOID_SECTION_MM, CuboidPose, PartGeometry};
use crate::error::Result;
use crate::geometry::{self, Mesh, Resolution, Shape, ShapeKind, ShapeRequest, Vec3};
use crate::slicer::{Overrides, SliceSettings};
use std::sync::OnceLock;

/// The study tetrahedron's capsule diameter and edge, mm (SPEC §1).
pub const TETRA_DP_MM: f64 = 3.0;
pub const TETRA_EDGE_MM: f64 = 20.0;

/// The study's slicer settings at an infill density.
pub fn study_settings(infill: Option<f64>) -> Result<SliceSettings> {
    SliceSettings::load(
        &[],
        &Overrides {
            infill_density: infill,
            ..Default::default()
        },
    )
}

/// The cuboid mesh in a pose (bed at z = 0).
pub fn cuboid_mesh(pose: CuboidPose) -> Mesh {
    let (l, s) = (CUBOID_LENGTH_MM, CUBOID_SECTION_MM);
    match pose {
        CuboidPose::Recumbent => Mesh::cuboid([0.0; 3], [l, s, s]),
        CuboidPose::Upright => Mesh::cuboid([0.0; 3], [s, s, l]),
    }
}

/// A calibration cuboid as printed with the study's process.
pub fn cuboid_print(full_infill: bool, pose: CuboidPose) -> Result<Print> {
    let printer = Printer {
        settings: study_settings(Some(if full_infill { 1.0 } else { 0.0 }))?,
        pd: Vec3::z(),
    };
    let pose_txt = match pose {
        CuboidPose::Recumbent => "recumbent",
        CuboidPose::Upright => "upright",
    };
    let label = format!(
        "calibration cuboid 15 × 3.54 × 3.54 mm, {} infill, {pose_txt}",
        if full_infill { "100 %" } else { "0 %" }
    );
    let mut print = printer.print(&cuboid_mesh(pose), &label)?;
    print.part.label = label;
    Ok(print)
}

/// The sliced calibration cuboid (cached).
pub fn cuboid(full_infill: bool, pose: CuboidPose) -> PartGeometry {
    static CACHE: [OnceLock<PartGeometry>; 4] = [const { OnceLock::new() }; 4];
    let i = 2 * full_infill as usize + (pose == CuboidPose::Upright) as usize;
    CACHE[i]
        .get_or_init(|| {
            cuboid_print(full_infill, pose)
                .expect("the calibration cuboid slices with the study process (tested)")
                .part
        })
        .clone()
}

/// The printed tetrahedron: its shape (capsules), mesh and print, built and sliced once.
pub struct StudyTetrahedron {
    pub shape: Shape,
    pub mesh: Mesh,
    pub print: Print,
}

/// Builds the study tetrahedron (coarse mesh: its sliced walls agree with the standard mesh's
/// to 0.1 %, docs/thermal.md) and slices it with the study process at `infill` (default 50 %).
pub fn build_study_tetrahedron(infill: Option<f64>) -> Result<StudyTetrahedron> {
    let req = ShapeRequest {
        ar: None,
        dp_mm: Some(TETRA_DP_MM),
        volume_mm3: None,
        sphericity: None,
        edge_mm: Some(TETRA_EDGE_MM),
    };
    let (shape, _, mesh) =
        geometry::make_shape(ShapeKind::Tetrahedron, &req, None, Resolution::Coarse)?;
    let printer = Printer {
        settings: study_settings(infill)?,
        pd: Vec3::z(),
    };
    let label = format!(
        "study tetrahedron (3 mm rods, 20 mm edge) at {:.0} % infill, as sliced",
        100.0 * printer.settings.infill_density
    );
    let mut print = printer.print(&mesh, &label)?;
    print.part.label = label;
    Ok(StudyTetrahedron { shape, mesh, print })
}

/// The study tetrahedron at the study's 50 % infill (cached).
pub fn study_tetrahedron() -> &'static StudyTetrahedron {
    static CACHE: OnceLock<StudyTetrahedron> = OnceLock::new();
    CACHE.get_or_init(|| {
        build_study_tetrahedron(None)
            .expect("the study tetrahedron builds and slices with the study process (tested)")
    })
}

/// The wall of a solid cylinder of radius `r` and length `l` by the slicer's measure
/// (`slicer::wall_measure`): the volume-mean local thickness radius, the radius of the largest
/// ball inside the cylinder that contains a point. By symmetry a meridional half-plane is
/// enough: a ball centred at (ρc, zc) has radius `min(r − ρc, zc, l − zc)` and contains the
/// point (ρ, z) of the same azimuth when `(ρ − ρc)² + (z − zc)² ≤ radius²`. Midpoint samples
/// on 120 × 120 cells (weighted by ρ), ball centres on 80 × 80.
pub fn cylinder_slab_mm(r: f64, l: f64) -> f64 {
    let (n, m) = (120, 80);
    let centres: Vec<(f64, f64, f64)> = (0..m)
        .flat_map(|i| {
            (0..=m).map(move |j| {
                let rc = r * i as f64 / m as f64;
                let zc = l * j as f64 / m as f64;
                (rc, zc, (r - rc).min(zc).min(l - zc))
            })
        })
        .collect();
    let (mut sum, mut vol) = (0.0, 0.0);
    for i in 0..n {
        let rho = (i as f64 + 0.5) * r / n as f64;
        for j in 0..n {
            let z = (j as f64 + 0.5) * l / n as f64;
            let best = centres
                .iter()
                .filter(|(rc, zc, b)| (rho - rc).powi(2) + (z - zc).powi(2) <= b * b)
                .map(|(_, _, b)| *b)
                .fold(0.0, f64::max);
            sum += rho * best;
            vol += rho;
        }
    }
    sum / vol
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_slab_limits() {
        // A long rod: its radius everywhere but at the end rims (l = 40 R). The ball centres
        // lie l/80 = 0.5 R apart along the axis, so points near the surface between two
        // centres see a smaller ball: 0.969 here, 0.994 with 320 centre rows (a numpy
        // transcription of this function, run for issue 13); within 4 %.
        let long = cylinder_slab_mm(1.0, 40.0);
        assert!(long < 1.0 && long > 0.96, "{long}");
        // The TGA specimen (R 0.875, l 2 = 2.3 R): a ball of R fits only in the middle, the end
        // zones are thinner, so the mean is well below R: 0.779 (0.782 with twice the centre
        // rows, the same transcription).
        let s = cylinder_slab_mm(0.875, 2.0);
        assert!(s < 0.8 && s > 0.76, "{s}");
    }
}
