//! Local, direction-resolved sintering strains and the sintered shape they make (SPEC §3:
//! "shrinkage is a property of the material where it was laid down").
//!
//! Each printed region (an island of a layer, from the slicer's region map,
//! [`crate::slicer::PrintRegions`]) shrinks by the strains of its own structure: contour only
//! like the hollow calibration cuboid, infilled at density ρ as the linear mix
//! `(1 − ρ)·hollow + ρ·solid` of the two cuboids (bloating of the 100 % one included), each
//! transversely isotropic about the build axis (LD in the layer plane, PD along the build
//! axis). Those strains differ from region to region and cannot all be taken up freely; the
//! shape that results is computed by the **inherent-strain method** of additive-manufacturing
//! distortion tools (Ueda's inherent strains; the method behind the metal-AM and
//! binder-jetting distortion predictors): linear elasticity with the regions' strains as
//! eigenstrains, on a voxel grid of the print ([`grid`]: one brick layer per print layer), by
//! finite elements ([`hex8`], [`solve`]). The mesh's vertices move with the field
//! ([`field`]), so the sintered mesh keeps its topology (watertight in, watertight out).
//!
//! Why a voxel field rather than a beam model of the capsules: it needs nothing but the print
//! (any STL, capsule part or not, any region map a slicer gives), it places the strain where
//! the slicer put the material (the hollow rising rods and the infilled base ring of the
//! tetrahedron meet in junctions that belong to neither rod), and capsule lengths follow from
//! it anyway (the field at each capsule's cap centres, [`dimensions`]).
//!
//! Choices (docs/thermal.md): the linear (small-strain) problem with engineering eigenstrains
//! `e = −s` reproduces a uniform part's shrinkage exactly (x' = (1 + e)·x); the sintering body's
//! Poisson's ratio is [`SINTERING_POISSON_RATIO`]; stiffness follows each region's printed
//! share; the rigid motion is fixed by the same rule as the affine compensation (the part
//! stays on the bed, centred: lowest point along PD and the layer-plane box centre kept).

pub mod dimensions;
pub mod field;
pub mod grid;
pub mod hex8;
pub mod solve;

pub use dimensions::{CapsuleChange, Dimension, LocalPrediction};
pub use field::{StrainField, WarmStart};

use super::sintering::StructureStrains;
use crate::error::{Error, Result};
use crate::geometry::{Mesh, Vec3};
use crate::slicer::PrintRegions;
use nalgebra::Matrix3;
use serde::Serialize;

/// Viscous Poisson's ratio of the sintering body: 0.2–0.3 for alumina compacts at 60–90 %
/// relative density (Bordia & Scherer, Acta Metall. 36, 1988; Zuo, Aulbach & Rödel, Acta Mater.
/// 51, 2003); the middle of that range. It sets how a region resists its neighbours' strain.
pub const SINTERING_POISSON_RATIO: f64 = 0.25;

/// Numerical settings of the strain field.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct LocalSettings {
    /// Brick size in the layer plane, mm (bricks are one print layer tall).
    pub cell_mm: f64,
    pub poisson_ratio: f64,
}

impl Default for LocalSettings {
    fn default() -> Self {
        LocalSettings {
            cell_mm: 0.5,
            poisson_ratio: SINTERING_POISSON_RATIO,
        }
    }
}

/// From the part's file frame to the bed the slicer printed on: `bed = R·x + t`, `R` the
/// rotation taking the print direction onto +z, `t` the slicer's placement.
#[derive(Clone, Copy, Debug)]
pub struct PrintFrame {
    pub rotation: Matrix3<f64>,
    pub translation_mm: Vec3,
    /// Unit print direction in the part's frame.
    pub pd: Vec3,
}

impl PrintFrame {
    /// The frame of a part printed along `pd` (file frame) and placed by `placement_mm`.
    pub fn new(pd: Vec3, placement_mm: [f64; 3]) -> Result<PrintFrame> {
        let d = super::compensate::pd_unit(pd)?;
        let rotation = if (d - Vec3::z()).norm() < 1e-12 {
            Matrix3::identity()
        } else {
            crate::geometry::shape::rotation_taking_to_z(d)
        };
        Ok(PrintFrame {
            rotation,
            translation_mm: Vec3::from(placement_mm),
            pd: d,
        })
    }

    pub fn to_bed(&self, p: Vec3) -> Vec3 {
        self.rotation * p + self.translation_mm
    }

    pub fn to_part(&self, q: Vec3) -> Vec3 {
        self.rotation.transpose() * (q - self.translation_mm)
    }
}

/// A print's sintering: the solved field, the print frame and the calibration strains.
pub struct Sintering {
    pub field: StrainField,
    pub frame: PrintFrame,
    /// Engineering strains (negative = shrinks) of hollow LD, hollow PD, solid LD, solid PD
    /// ([`field::HOLLOW_LD`] …) and their calibration SDs.
    pub strains: [f64; 4],
    pub sds: [f64; 4],
    pub settings: LocalSettings,
    /// Wall time of the grid and solve, s (never in a serialized result: a stage result must
    /// be the same bytes on every run; the pipeline's cache and kill tests compare them).
    pub solve_s: f64,
}

impl Sintering {
    /// Solves the strain field of the print `regions` (printed along `pd` in the part's frame)
    /// for the structures' strains in this program.
    pub fn new(
        regions: &PrintRegions,
        pd: Vec3,
        structures: &StructureStrains,
        settings: &LocalSettings,
    ) -> Result<Sintering> {
        Self::new_warm(regions, pd, structures, settings, None)
    }

    /// [`Sintering::new`] warm-started from the field of a similar print, `map` taking a
    /// point of this print (part frame) to the corresponding point of `prior`'s print (part
    /// frame) and `scale` the factor of the responses between the two (the compensation's
    /// affine map in the print frame: a print scaled by M has responses scaled by M).
    pub fn new_warm(
        regions: &PrintRegions,
        pd: Vec3,
        structures: &StructureStrains,
        settings: &LocalSettings,
        prior: Option<(&Sintering, &(dyn Fn(Vec3) -> Vec3 + Sync), Vec3)>,
    ) -> Result<Sintering> {
        let t0 = std::time::Instant::now();
        if regions.count(crate::slicer::RegionKind::Hollow)
            + regions.count(crate::slicer::RegionKind::Infilled)
            == 0
        {
            return Err(Error::input(
                "print regions",
                "the print has no printed region",
                "slice a part that prints at least one bead",
            ));
        }
        let frame = PrintFrame::new(pd, regions.placement_mm)?;
        let grid = grid::Grid::from_regions(regions, settings.cell_mm)?;
        let warm = prior.map(|(old, map, scale)| {
            move |q: Vec3| {
                let x = map(frame.to_part(q));
                let v = old.field.responses(old.frame.to_bed(x))?;
                Some(v.map(|r| r.component_mul(&scale)))
            }
        });
        let field = StrainField::solve(
            grid,
            settings.poisson_ratio,
            warm.as_ref().map(|w| w as &WarmStart),
        )?;
        let st = structures;
        Ok(Sintering {
            field,
            frame,
            strains: [st.hollow[0], st.hollow[1], st.solid[0], st.solid[1]],
            sds: [
                st.hollow_sd[0],
                st.hollow_sd[1],
                st.solid_sd[0],
                st.solid_sd[1],
            ],
            settings: *settings,
            solve_s: t0.elapsed().as_secs_f64(),
        })
    }

    /// Bed-frame positions of `mesh`'s vertices (part frame) and of the same points sintered,
    /// before the rigid placement.
    fn sinter_points(&self, pts: &[Vec3]) -> Result<(Vec<Vec3>, Vec<Vec3>)> {
        let bed: Vec<Vec3> = pts.iter().map(|p| self.frame.to_bed(*p)).collect();
        let moved = bed
            .iter()
            .map(|q| Ok(q + self.field.displacement(*q, &self.strains)?))
            .collect::<Result<Vec<_>>>()?;
        Ok((bed, moved))
    }

    /// The rigid placement of sintered bed-frame points `moved` of the printed points `bed`:
    /// the translation that keeps the lowest point along PD and the layer-plane box centre.
    pub fn placement(bed: &[Vec3], moved: &[Vec3]) -> Vec3 {
        let bounds = |v: &[Vec3]| {
            v.iter().fold(
                (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
                |(lo, hi), p| (lo.inf(p), hi.sup(p)),
            )
        };
        let (lo0, hi0) = bounds(bed);
        let (lo1, hi1) = bounds(moved);
        Vec3::new(
            0.5 * (lo0.x + hi0.x) - 0.5 * (lo1.x + hi1.x),
            0.5 * (lo0.y + hi0.y) - 0.5 * (lo1.y + hi1.y),
            lo0.z - lo1.z,
        )
    }

    /// The sintered mesh of the printed `mesh` (part frame in, part frame out), and the rigid
    /// placement applied (bed frame).
    pub fn sintered_mesh(&self, mesh: &Mesh) -> Result<(Mesh, Vec3)> {
        let pts: Vec<Vec3> = mesh.vertices.iter().map(|v| Vec3::from(*v)).collect();
        let (bed, moved) = self.sinter_points(&pts)?;
        let t = Self::placement(&bed, &moved);
        let mut out = mesh.clone();
        for (v, m) in out.vertices.iter_mut().zip(&moved) {
            let p = self.frame.to_part(m + t);
            *v = [p.x, p.y, p.z];
        }
        Ok((out, t))
    }

    /// Sintered position (part frame) of printed point `p` (part frame), with the rigid
    /// placement `t` of [`Sintering::sintered_mesh`].
    pub fn map_point(&self, p: Vec3, t: Vec3) -> Result<Vec3> {
        let q = self.frame.to_bed(p);
        Ok(self
            .frame
            .to_part(q + self.field.displacement(q, &self.strains)? + t))
    }
}
