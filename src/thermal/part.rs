//! What the thermal stage needs to know about a printed part: how thick its walls are (binder
//! must diffuse out across them) and how much of it is infill (shrinkage depends on it).
//!
//! The slicer's `SliceStats` carries the same distribution; an adapter turns it into a
//! [`PartGeometry`]. Here are constructors from plain numbers and for SPEC's calibration parts.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Bead width of the study's 0.6 mm nozzle, mm (SPEC §2).
pub const STUDY_BEAD_WIDTH_MM: f64 = 0.6;
/// Calibration cuboids, mm (SPEC §3): 15 × 3.54 × 3.54.
pub const CUBOID_LENGTH_MM: f64 = 15.0;
pub const CUBOID_SECTION_MM: f64 = 3.54;
/// The 100 % infill cuboid's wall away from its ends by the slicer's measure, mm: the mean
/// local thickness radius of a 3.54 mm square section (a/2 inside the inscribed circle, less in
/// the corners; measured, `tests/it/slicer_study.rs`).
pub const FULL_CUBOID_WALL_MM: f64 = 1.63;
/// The TGA specimen: 2 mm pieces of 1.75 mm filament (SPEC §3).
pub const FILAMENT_DIAMETER_MM: f64 = 1.75;
pub const FILAMENT_PIECE_LENGTH_MM: f64 = 2.0;

/// One class of walls: binder leaves across `thickness_mm`.
///
/// `thickness_mm` is the diffusion path from the innermost binder to a vented surface, as the
/// slicer reports it: bead width × perimeters for a hollow wall (contour only, the cavity vents
/// poorly), half the local solid section for an infilled region (binder leaves both ways).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallClass {
    pub thickness_mm: f64,
    /// Share of the part's printed material in this class (the classes sum to 1).
    pub volume_fraction: f64,
    /// True for infilled (solid-ish) regions, false for hollow contour-only walls.
    pub infilled: bool,
}

/// The part as the furnace sees it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartGeometry {
    pub label: String,
    /// Rectilinear infill density of the infilled regions, 0..1.
    pub infill_fraction: f64,
    /// Printed material / enclosed volume, 0..1, when known.
    pub solid_fraction: Option<f64>,
    pub walls: Vec<WallClass>,
    /// Printed material volume, mm³, when known.
    pub volume_mm3: Option<f64>,
    /// Outer surface, mm², when known.
    pub surface_mm2: Option<f64>,
}

/// How a calibration cuboid was printed (SPEC §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum CuboidPose {
    /// Lying: the 15 mm length along LD.
    Recumbent,
    /// Standing: the 15 mm length along PD.
    Upright,
}

impl PartGeometry {
    /// SPEC §3's calibration cuboid, 15 × 3.54 × 3.54 mm, with 0 % (hollow, one contour) or
    /// 100 % infill, in its pose, sliced and measured by the slicer with the study's process
    /// ([`super::calibration_parts`]): the same wall measure as every predicted part.
    pub fn calibration_cuboid(full_infill: bool, pose: CuboidPose) -> PartGeometry {
        super::calibration_parts::cuboid(full_infill, pose)
    }

    /// A part given by its infill fraction and one wall thickness (command-line input).
    /// Without `wall_mm`: a hollow part (infill 0) has one 0.6 mm contour; an infilled part the
    /// 100 % calibration cuboid's middle layers as the slicer measures them, 1.63 mm
    /// (`slicer::wall_measure`: the square section's mean local thickness radius).
    pub fn from_infill_and_wall(
        infill_fraction: f64,
        wall_mm: Option<f64>,
    ) -> Result<PartGeometry> {
        if !infill_fraction.is_finite() || !(0.0..=1.0).contains(&infill_fraction) {
            return Err(Error::input(
                "--infill",
                format!("{infill_fraction} is not a fraction in 0..1"),
                "give the infill density as a fraction, e.g. --infill 0.5 for 50 %",
            ));
        }
        let infilled = infill_fraction > 0.0;
        let thickness = match wall_mm {
            Some(t) => t,
            None if infilled => FULL_CUBOID_WALL_MM,
            None => STUDY_BEAD_WIDTH_MM,
        };
        let p = PartGeometry {
            label: format!(
                "{:.0} % infill, {thickness} mm {}",
                infill_fraction * 100.0,
                if infilled { "wall" } else { "hollow wall" }
            ),
            infill_fraction,
            solid_fraction: None,
            walls: vec![WallClass {
                thickness_mm: thickness,
                volume_fraction: 1.0,
                infilled,
            }],
            volume_mm3: None,
            surface_mm2: None,
        };
        p.validate("--wall-mm")?;
        Ok(p)
    }

    /// The TGA specimen: a solid 2 mm piece of 1.75 mm filament; its wall is the slab with its
    /// mean distance to the surface ([`super::calibration_parts::cylinder_slab_mm`]), the
    /// measure the slicer takes on printed parts.
    pub fn filament_piece() -> PartGeometry {
        let r = FILAMENT_DIAMETER_MM / 2.0;
        let l = FILAMENT_PIECE_LENGTH_MM;
        PartGeometry {
            label: "TGA specimen: 2 mm piece of 1.75 mm filament".into(),
            infill_fraction: 1.0,
            solid_fraction: Some(1.0),
            walls: vec![WallClass {
                thickness_mm: super::calibration_parts::cylinder_slab_mm(r, l),
                volume_fraction: 1.0,
                infilled: true,
            }],
            volume_mm3: Some(std::f64::consts::PI * r * r * l),
            surface_mm2: Some(2.0 * std::f64::consts::PI * r * (l + r)),
        }
    }

    /// The study's printed tetrahedron (SPEC §1–2) at 50 % infill, sliced with the study
    /// process ([`super::calibration_parts::study_tetrahedron`]): the rising rods hollow, the
    /// base ring infilled.
    pub fn study_tetrahedron() -> PartGeometry {
        super::calibration_parts::study_tetrahedron()
            .print
            .part
            .clone()
    }

    /// Weight of the fully infilled calibration in the shrinkage interpolation, 0..1: the
    /// infill density times the share of material in infilled classes (0 for the hollow
    /// cuboid, 1 for the 100 % one).
    pub fn infill_weight(&self) -> f64 {
        let infilled: f64 = self
            .walls
            .iter()
            .filter(|w| w.infilled)
            .map(|w| w.volume_fraction)
            .sum();
        (self.infill_fraction * infilled).clamp(0.0, 1.0) + 0.0
    }

    /// Checks the numbers; `what` names the source in errors.
    pub fn validate(&self, what: &str) -> Result<()> {
        if !self.infill_fraction.is_finite() || !(0.0..=1.0).contains(&self.infill_fraction) {
            return Err(Error::input(
                format!("{what}: infill_fraction"),
                format!("{} is not a fraction in 0..1", self.infill_fraction),
                "give the infill density as a fraction",
            ));
        }
        if let Some(s) = self.solid_fraction
            && (!s.is_finite() || s <= 0.0 || s > 1.0)
        {
            return Err(Error::input(
                format!("{what}: solid_fraction"),
                format!("{s} is not a fraction in (0, 1]"),
                "give the printed share of the enclosed volume",
            ));
        }
        if self.walls.is_empty() {
            return Err(Error::input(
                what,
                "the part has no wall classes",
                "give at least one wall thickness",
            ));
        }
        let mut sum = 0.0;
        for (i, w) in self.walls.iter().enumerate() {
            if !w.thickness_mm.is_finite() || w.thickness_mm < 0.01 || w.thickness_mm > 500.0 {
                return Err(Error::input(
                    format!("{what}: wall class {} thickness_mm", i + 1),
                    format!("{} mm is outside 0.01..500 mm", w.thickness_mm),
                    "give the diffusion path in mm (bead width × perimeters, or half the solid section)",
                ));
            }
            if !w.volume_fraction.is_finite() || w.volume_fraction < 0.0 {
                return Err(Error::input(
                    format!("{what}: wall class {} volume_fraction", i + 1),
                    format!("{} is not a non-negative fraction", w.volume_fraction),
                    "give the share of material in this class",
                ));
            }
            sum += w.volume_fraction;
        }
        if (sum - 1.0).abs() > 1e-6 {
            return Err(Error::input(
                format!("{what}: volume_fraction"),
                format!("the wall classes' shares sum to {sum}, not 1"),
                "make the volume fractions add up to 1",
            ));
        }
        for (name, v) in [
            ("volume_mm3", self.volume_mm3),
            ("surface_mm2", self.surface_mm2),
        ] {
            if let Some(v) = v
                && (!v.is_finite() || v <= 0.0)
            {
                return Err(Error::input(
                    format!("{what}: {name}"),
                    format!("{v} is not positive"),
                    "leave it out when unknown",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sliced_cuboids_have_the_slicer_s_walls() {
        // Hollow: one 0.6 mm contour, every layer. 100 %: the square section's local thickness
        // in the middle (src/slicer/wall_measure.rs), thinner end layers.
        let h = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
        assert_eq!(h.walls.len(), 1);
        assert!((h.walls[0].thickness_mm - 0.6).abs() < 1e-9);
        assert_eq!(h.infill_weight(), 0.0);
        for pose in [CuboidPose::Upright, CuboidPose::Recumbent] {
            let f = PartGeometry::calibration_cuboid(true, pose);
            assert_eq!(f.infill_weight(), 1.0);
            let mean: f64 = f
                .walls
                .iter()
                .map(|w| w.thickness_mm * w.volume_fraction)
                .sum();
            assert!(
                mean > 0.8 * FULL_CUBOID_WALL_MM && mean < 1.02 * FULL_CUBOID_WALL_MM,
                "{pose:?}: {mean}"
            );
            f.validate("f").unwrap();
        }
        h.validate("h").unwrap();
        PartGeometry::filament_piece().validate("p").unwrap();
    }

    #[test]
    fn command_line_part_is_checked() {
        assert!(PartGeometry::from_infill_and_wall(f64::NAN, None).is_err());
        assert!(PartGeometry::from_infill_and_wall(1.5, None).is_err());
        assert!(PartGeometry::from_infill_and_wall(0.5, Some(0.0)).is_err());
        assert!(PartGeometry::from_infill_and_wall(0.5, Some(-1.0)).is_err());
        let p = PartGeometry::from_infill_and_wall(0.5, None).unwrap();
        assert_eq!(p.infill_weight(), 0.5);
        assert_eq!(p.walls[0].thickness_mm, FULL_CUBOID_WALL_MM);
        let p = PartGeometry::from_infill_and_wall(0.0, Some(0.1)).unwrap();
        assert_eq!(p.walls[0].thickness_mm, 0.1);
    }
}
