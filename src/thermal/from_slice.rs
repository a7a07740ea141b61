//! The printed part as the furnace sees it, from the slicer's measurements.
//!
//! The slicer reports the printed material's wall classes with the same meaning the debinding
//! model uses (hollow walls: perimeters × bead width; infilled regions: the slab with the
//! island's mean 3-D distance to the surface, `slicer::wall_measure`), its infill density and
//! its solid fraction, and where each structure lies (`slicer::regions`). This is the one
//! place that maps one onto the other.

use super::part::{PartGeometry, WallClass};
use crate::error::{Error, Result};
use crate::geometry::{Mesh, Vec3};
use crate::slicer::stats::ThermalInput;
use crate::slicer::{PrintRegions, SliceSettings};
use std::path::Path;

/// How a part is printed: the slicer settings and the print direction in the part's frame.
#[derive(Clone, Debug)]
pub struct Printer {
    pub settings: SliceSettings,
    pub pd: Vec3,
}

/// A part as printed: what the furnace sees (walls) and where each structure lies (regions).
#[derive(Clone, Debug)]
pub struct Print {
    pub part: PartGeometry,
    pub regions: PrintRegions,
}

/// Wall classes of one kind whose thicknesses lie within this ratio of the thinnest of their
/// group are merged (volume-weighted mean thickness): each class is one stiff integration, and
/// the slicer's 0.1 mm bins are finer than the debinding model resolves (docs/thermal.md: the
/// loss moves by < 0.01 % between merged and unmerged classes of the tetrahedron).
pub const CLASS_MERGE_RATIO: f64 = 1.15;

/// Merges neighbouring wall classes (same kind, thicknesses within [`CLASS_MERGE_RATIO`]).
pub fn merge_classes(mut walls: Vec<WallClass>) -> Vec<WallClass> {
    walls.sort_by(|a, b| {
        (a.infilled, a.thickness_mm)
            .partial_cmp(&(b.infilled, b.thickness_mm))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut out: Vec<(f64, WallClass)> = Vec::new(); // (group's thinnest, merged class)
    for w in walls {
        match out.last_mut() {
            Some((lo, g))
                if g.infilled == w.infilled && w.thickness_mm <= *lo * CLASS_MERGE_RATIO =>
            {
                let v = g.volume_fraction + w.volume_fraction;
                g.thickness_mm =
                    (g.thickness_mm * g.volume_fraction + w.thickness_mm * w.volume_fraction) / v;
                g.volume_fraction = v;
            }
            _ => out.push((w.thickness_mm, w)),
        }
    }
    out.into_iter().map(|(_, w)| w).collect()
}

impl Printer {
    /// Slices `mesh` (part frame): rotated so that PD is +z, placed on the bed, sliced.
    pub fn print(&self, mesh: &Mesh, label: &str) -> Result<Print> {
        let u = Vec3::from(crate::geometry::shape::unit_pd([
            self.pd.x, self.pd.y, self.pd.z,
        ])?);
        let rot = if (u - Vec3::z()).norm() < 1e-12 {
            nalgebra::Matrix3::identity()
        } else {
            crate::geometry::shape::rotation_taking_to_z(u)
        };
        let printed = mesh.mapped(|p| rot * p, false);
        let solid = crate::slicer::validate_mesh(&printed)?;
        let job = crate::slicer::slice_solid_job(solid, &self.settings)?;
        Ok(Print {
            part: PartGeometry::from_slice(&ThermalInput::from(&job.stats), label)?,
            regions: PrintRegions::from_toolpaths(&job.toolpaths, self.settings.infill_density),
        })
    }
}

impl PartGeometry {
    /// From what the slicer measured on the print. `label` names the part in reports.
    pub fn from_slice(input: &ThermalInput, label: &str) -> Result<PartGeometry> {
        let total: f64 = input.wall_classes.iter().map(|w| w.volume_fraction).sum();
        if input.wall_classes.is_empty() || !(total > 0.0) {
            return Err(Error::input(
                label,
                "the print has no wall classes (nothing extruded)",
                "slice a part that prints at least one bead",
            ));
        }
        let walls = merge_classes(
            input
                .wall_classes
                .iter()
                .filter(|w| w.volume_fraction > 0.0)
                .map(|w| WallClass {
                    thickness_mm: w.thickness_mm,
                    volume_fraction: w.volume_fraction / total,
                    infilled: w.infilled,
                })
                .collect(),
        );
        let part = PartGeometry {
            label: format!(
                "{label} ({:.0} % infill, as sliced)",
                input.infill_density * 100.0
            ),
            infill_fraction: input.infill_density,
            solid_fraction: Some(input.solid_fraction.clamp(0.0, 1.0)),
            walls,
            volume_mm3: Some(input.extruded_volume_mm3),
            surface_mm2: None,
        };
        part.validate(label)?;
        Ok(part)
    }

    /// Slices `mesh` (given in a frame where the print direction is `pd`) with `settings` and
    /// describes the print: what `aggfab thermal --part` and `aggfab compensate` use.
    pub fn from_mesh(
        mesh: &crate::geometry::Mesh,
        pd: crate::geometry::Vec3,
        settings: &crate::slicer::SliceSettings,
        label: &str,
    ) -> Result<PartGeometry> {
        let printer = Printer {
            settings: settings.clone(),
            pd,
        };
        Ok(printer.print(mesh, label)?.part)
    }

    /// From an aggfab G-code file (its footer carries the slicer's measurements).
    pub fn from_gcode_file(path: &Path) -> Result<PartGeometry> {
        let bytes = std::fs::read(path).map_err(|e| Error::unreadable(path, &e))?;
        let text = String::from_utf8_lossy(&bytes);
        let origin = path.display().to_string();
        match ThermalInput::from_gcode(&text) {
            Some(Ok(input)) => PartGeometry::from_slice(&input, &origin),
            Some(Err(e)) => Err(Error::input(
                &origin,
                format!("the aggfab thermal-input line is corrupt ({e})"),
                "re-slice the part with `aggfab slice`",
            )),
            None => Err(Error::input(
                &origin,
                "no aggfab thermal-input line: this G-code was not made by aggfab (or was cut short)",
                "give the part as --part STL (aggfab slices it), or describe it with --infill and --wall-mm",
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slicer::stats::WallClass as SliceWall;

    #[test]
    fn slicer_classes_map_onto_thermal_walls_renormalised() {
        let input = ThermalInput {
            infill_density: 0.5,
            solid_fraction: 0.57,
            extruded_volume_mm3: 444.0,
            part_volume_mm3: 784.0,
            wall_classes: vec![
                SliceWall {
                    thickness_mm: 0.6,
                    volume_fraction: 0.45,
                    infilled: false,
                    volume_mm3: 200.0,
                },
                SliceWall {
                    thickness_mm: 2.5,
                    volume_fraction: 0.55,
                    infilled: true,
                    volume_mm3: 244.0,
                },
            ],
        };
        let p = PartGeometry::from_slice(&input, "tetra").unwrap();
        assert_eq!(p.walls.len(), 2);
        assert!((p.walls.iter().map(|w| w.volume_fraction).sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(p.infill_fraction, 0.5);
        assert!((p.infill_weight() - 0.5 * 0.55).abs() < 1e-12);
        let empty = ThermalInput {
            wall_classes: vec![],
            ..input
        };
        assert!(PartGeometry::from_slice(&empty, "x").is_err());
    }
}
