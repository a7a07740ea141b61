//! The sintered shape: the designed (or printed) shape after anisotropic shrinkage, mapped back
//! to capsules for the DEM.
//!
//! Sintering shrinks the part by `s_LD` in the layer plane and `s_PD` along the print direction
//! (thermal stage). The linear map `S = k_LD·I + (k_PD − k_LD)·p pᵀ` (`k = 1 − s`, `p` = PD)
//! turns a capsule (segment ⊕ ball) into its segment image ⊕ an ellipsoid: a rod of elliptic
//! section. The DEM needs capsules, so each capsule keeps its axis mapped exactly by `S` and
//! all radii are scaled by one common factor chosen so that the *union* keeps the exact sintered
//! volume `det(S)·V`. What that approximation costs is reported: the relative volume error (zero
//! by construction, up to the quadrature tolerance) and the relative surface error against the
//! exact sintered surface `∮ det(S)·|S⁻ᵀn| dA` (an exact identity for linear maps, integrated
//! with the geometry stage's union quadrature).
//!
//! Mass properties of the DEM body are those of the exact sintered union (`det S·V`, `S·com`,
//! second moments `det(S)·S M Sᵀ`), not of the approximation.

use crate::error::{Error, Result};
use crate::geometry::metrics::{MassProperties, integrate_union, surface_integral};
use crate::geometry::{Capsule, Resolution, Shape, Vec3};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// Linear shrinkage of a part, as scale factors in its print frame.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct AnisotropicScale {
    /// Sintered/printed length ratio in the layer plane (1 − s_LD).
    pub scale_ld: f64,
    /// Sintered/printed length ratio along the print direction (1 − s_PD).
    pub scale_pd: f64,
    /// Print direction (unit vector) in the shape's frame.
    pub pd: [f64; 3],
}

impl AnisotropicScale {
    /// From total linear shrinkages in percent (positive = shrinks).
    pub fn from_shrinkage_pct(
        shrinkage_ld_pct: f64,
        shrinkage_pd_pct: f64,
        pd: [f64; 3],
    ) -> Result<Self> {
        for (name, s) in [
            ("shrinkage_ld_pct", shrinkage_ld_pct),
            ("shrinkage_pd_pct", shrinkage_pd_pct),
        ] {
            if !s.is_finite() || s >= 100.0 || s <= -100.0 {
                return Err(Error::input(
                    name,
                    format!("{s} % is not a usable linear shrinkage"),
                    "give a shrinkage between -100 and 100 %",
                ));
            }
        }
        Ok(AnisotropicScale {
            scale_ld: 1.0 - shrinkage_ld_pct / 100.0,
            scale_pd: 1.0 - shrinkage_pd_pct / 100.0,
            pd: crate::geometry::shape::unit_pd(pd)?,
        })
    }

    /// No shrinkage (a compensated print comes out at nominal size).
    pub fn identity() -> Self {
        AnisotropicScale {
            scale_ld: 1.0,
            scale_pd: 1.0,
            pd: [0.0, 0.0, 1.0],
        }
    }

    pub fn matrix(&self) -> Matrix3<f64> {
        let p = Vec3::from(self.pd).normalize();
        Matrix3::identity() * self.scale_ld + p * p.transpose() * (self.scale_pd - self.scale_ld)
    }
}

/// The DEM-ready sintered shape and the cost of approximating it with capsules.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SinteredShape {
    /// Capsules: axes mapped exactly, radii scaled by `radius_factor`.
    pub capsules: Vec<Capsule>,
    pub radius_factor: f64,
    /// Exact sintered volume det(S)·V, mm³.
    pub exact_volume_mm3: f64,
    /// Exact sintered surface ∮ det(S)|S⁻ᵀn| dA, mm².
    pub exact_surface_mm2: f64,
    pub approx_volume_mm3: f64,
    pub approx_surface_mm2: f64,
    /// (approx − exact)/exact.
    pub volume_rel_error: f64,
    pub surface_rel_error: f64,
    /// Mass properties of the exact sintered union (unit density).
    pub mass: MassProperties,
    pub scale: AnisotropicScale,
}

/// Maps `shape` through the shrinkage `scale`.
pub fn sinter(shape: &Shape, scale: &AnisotropicScale, res: Resolution) -> Result<SinteredShape> {
    let s = scale.matrix();
    let det = s.determinant();
    if !(det.is_finite() && det > 0.0 && scale.scale_ld > 0.0 && scale.scale_pd > 0.0) {
        return Err(Error::input(
            "shrinkage",
            format!(
                "scale factors LD {} PD {} do not give a proper solid",
                scale.scale_ld, scale.scale_pd
            ),
            "use shrinkages below 100 %",
        ));
    }
    let quad = res.quadrature(shape.min_radius_mm());
    let original = integrate_union(&shape.capsules, quad);
    let inv_t = s
        .try_inverse()
        .ok_or_else(|| Error::Internal("singular shrinkage map".into()))?
        .transpose();
    let exact_surface = surface_integral(&shape.capsules, quad, |_, n| det * (inv_t * n).norm());
    let exact_volume = det * original.volume_mm3;
    let mut mass = map_mass(&original, &s);
    mass.surface_mm2 = exact_surface;

    let axes: Vec<(Vec3, Vec3, f64)> = shape
        .capsules
        .iter()
        .map(|c| (s * c.a(), s * c.b(), c.radius_mm))
        .collect();
    let build = |factor: f64| -> Vec<Capsule> {
        axes.iter()
            .map(|(a, b, r)| Capsule::new(*a, *b, r * factor))
            .collect()
    };
    let quad_scaled = |factor: f64| res.quadrature(shape.min_radius_mm() * factor);
    let volume_at = |factor: f64| integrate_union(&build(factor), quad_scaled(factor)).volume_mm3;
    // The union's volume grows monotonically with the common radius factor; bracket generously.
    let k_min = scale.scale_ld.min(scale.scale_pd);
    let k_max = scale.scale_ld.max(scale.scale_pd);
    let (mut lo, mut hi) = (0.5 * k_min, 1.5 * k_max);
    while volume_at(lo) > exact_volume && lo > 1e-6 {
        lo *= 0.5;
    }
    while volume_at(hi) < exact_volume && hi < 1e6 {
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if volume_at(mid) < exact_volume {
            lo = mid
        } else {
            hi = mid
        }
        if hi - lo < 1e-10 * hi {
            break;
        }
    }
    let factor = 0.5 * (lo + hi);
    let capsules = build(factor);
    let approx = integrate_union(&capsules, quad_scaled(factor));
    Ok(SinteredShape {
        capsules,
        radius_factor: factor,
        exact_volume_mm3: exact_volume,
        exact_surface_mm2: exact_surface,
        approx_volume_mm3: approx.volume_mm3,
        approx_surface_mm2: approx.surface_mm2,
        volume_rel_error: approx.volume_mm3 / exact_volume - 1.0,
        surface_rel_error: approx.surface_mm2 / exact_surface - 1.0,
        mass,
        scale: *scale,
    })
}

/// Mass properties after the linear map `s` (exact).
fn map_mass(m: &MassProperties, s: &Matrix3<f64>) -> MassProperties {
    let det = s.determinant();
    let inertia = Matrix3::from_fn(|r, c| m.inertia_mm5[r][c]);
    // Second moment about the centre of mass: M = tr(I)/2·1 − I, and it maps as det(S)·S M Sᵀ.
    let second = Matrix3::identity() * (inertia.trace() / 2.0) - inertia;
    let mapped = s * second * s.transpose() * det;
    let mapped_inertia = Matrix3::identity() * mapped.trace() - mapped;
    let com = s * Vec3::from(m.com_mm);
    let mut inertia_mm5 = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            inertia_mm5[r][c] = mapped_inertia[(r, c)];
        }
    }
    MassProperties {
        volume_mm3: m.volume_mm3 * det,
        // Not a linear image of the area: the caller sets the exact mapped surface.
        surface_mm2: 0.0,
        com_mm: [com.x, com.y, com.z],
        inertia_mm5,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{ShapeKind, measure};

    #[test]
    fn isotropic_shrinkage_is_exact_similarity() {
        // With k_LD = k_PD = k the map is a similarity: capsules scale exactly, no error.
        let shape = Shape::build(ShapeKind::Tetrapod, 4.5, 4.0).unwrap();
        let scale = AnisotropicScale::from_shrinkage_pct(17.0, 17.0, [0.0, 0.0, 1.0]).unwrap();
        let s = sinter(&shape, &scale, Resolution::Coarse).unwrap();
        // Within the coarse quadrature's accuracy (1e-4, docs/geometry-resolution.md): the cell
        // counts of the scaled part may round differently.
        assert!((s.radius_factor - 0.83).abs() < 1e-4, "{}", s.radius_factor);
        assert!(s.volume_rel_error.abs() < 1e-4);
        assert!(s.surface_rel_error.abs() < 1e-5, "{}", s.surface_rel_error);
        let m = measure(&shape, Resolution::Coarse);
        assert!((s.exact_volume_mm3 / (m.volume_mm3 * 0.83f64.powi(3)) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn anisotropic_sphere_surface_matches_the_spheroid_formula() {
        // A sphere scaled by (a, a, c) with c < a is an oblate spheroid of known area:
        // A = 2πa²(1 + (1−e²)/e · atanh(e)), e² = 1 − c²/a².
        let shape = Shape::build(ShapeKind::Sphere, 1.0, 2.0).unwrap();
        let scale = AnisotropicScale::from_shrinkage_pct(17.2, 19.5, [0.0, 0.0, 1.0]).unwrap();
        let s = sinter(&shape, &scale, Resolution::Standard).unwrap();
        let (a, c): (f64, f64) = (0.828, 0.805);
        let e = (1.0 - c * c / (a * a)).sqrt();
        let exact = 2.0 * std::f64::consts::PI * a * a * (1.0 + (1.0 - e * e) / e * e.atanh());
        assert!(
            (s.exact_surface_mm2 / exact - 1.0).abs() < 1e-4,
            "{} vs {exact}",
            s.exact_surface_mm2
        );
        // A sphere of equal volume has slightly less area than the spheroid: tiny negative error.
        assert!(
            s.surface_rel_error < 0.0 && s.surface_rel_error > -1e-3,
            "{}",
            s.surface_rel_error
        );
    }

    #[test]
    fn study_shrinkage_on_the_tetrahedron_keeps_volume_and_reports_a_small_surface_error() {
        // SPEC §3 totals at 0 % infill: LD 17.2 %, PD 19.5 %.
        let shape = Shape::build(ShapeKind::Tetrahedron, 20.0 / 3.0 + 1.0, 3.0).unwrap();
        let scale = AnisotropicScale::from_shrinkage_pct(17.2, 19.5, [0.0, 0.0, 1.0]).unwrap();
        let s = sinter(&shape, &scale, Resolution::Coarse).unwrap();
        assert!(s.volume_rel_error.abs() < 1e-4);
        assert!(s.surface_rel_error.abs() < 5e-3, "{}", s.surface_rel_error);
        // The inclined rods shorten by less than 19.5 % and more than 17.2 %.
        let rod = &s.capsules[3];
        let len = rod.axis_length_mm() / 20.0;
        assert!(len > 0.805 && len < 0.828, "{len}");
    }
}
