//! The Hertz check at the contact points: the contact pressure and the radial tensile stress
//! round the contact circle, where ring and cone cracks start in brittle solids.
//!
//! Each contact is taken as sphere on sphere of the capsules' radius (crossed equal cylinders
//! give the same; parallel cylinders would give a line contact and less pressure), or sphere on
//! a steel wall. Johnson, *Contact Mechanics* (1985), §4.2: `a = (3 F R*/(4 E*))^{1/3}`,
//! `p₀ = 3F/(2π a²)`, and at the edge of the contact the radial stress is tensile,
//! `σ_r = (1 − 2ν)/3 · p₀` (eq. 3.44), the largest tension of the Hertz field.
//!
//! Why this is a separate figure and not part of the particle's failure probability: the ring
//! stress decays over a few contact radii (tens of µm here), where fracture is governed by the
//! size of the flaws relative to that zone (Auerbach's law: the critical load of a ring crack
//! grows with the sphere radius, not with the stress) rather than by the volume statistics of
//! bulk fracture (Lawn, J. Am. Ceram. Soc. 81 (1998) 1977). Point contacts of hard spheres
//! reach GPa pressures at a few newtons, so the ring stress exceeds any bulk strength at almost
//! every contact of a loaded packing without telling whether the particle breaks: it is
//! reported (pressure, ring tension, contact radius), and the verdict is the Weibull failure
//! probability of the particle's own stress field.

use super::frame::{axis_parameter, nearest_capsule};
use super::loads::ContactLoad;
use super::material::Material;
use crate::geometry::{Capsule, Vec3};
use serde::Serialize;

/// Steel walls (the DEM's floor, cylinder and piston): E 210 GPa, ν 0.3 (structural steel,
/// EN 1993-1-1 §3.2.6).
pub const WALL_YOUNGS_MPA: f64 = 210e3;
pub const WALL_POISSON: f64 = 0.3;

/// The most severe contact of a particle.
#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct HertzCheck {
    /// Largest Hertz pressure p₀, MPa.
    pub max_contact_pressure_mpa: f64,
    /// Largest radial tension at a contact edge, `(1 − 2ν)/3 · p₀`, MPa.
    pub max_ring_tensile_stress_mpa: f64,
    /// Contact radius of that contact, mm.
    pub contact_radius_mm: f64,
    /// Which load (index into the load list).
    pub contact: usize,
}

/// Normal force of a load (N, ≥ 0), pressing into the capsule it touches.
pub fn normal_force(capsules: &[Capsule], l: &ContactLoad) -> f64 {
    let p = l.point();
    let c = &capsules[nearest_capsule(capsules, &p)];
    let axis = c.a() + (c.b() - c.a()) * axis_parameter(c, &p);
    let d = p - axis;
    let f = l.force();
    if d.norm() < 1e-9 * c.radius_mm {
        return f.norm();
    }
    (-f.dot(&d.normalize())).max(0.0)
}

/// Hertz contact radius (mm) and pressure (MPa) of a normal force `fn_n` on a capsule of
/// radius `r_mm` against an equal capsule or a wall.
pub fn contact(material: &Material, r_mm: f64, fn_n: f64, wall: bool) -> (f64, f64) {
    let (e, nu) = (material.youngs_modulus_mpa, material.poissons_ratio);
    let own = (1.0 - nu * nu) / e;
    let (inv_e, inv_r) = if wall {
        (
            own + (1.0 - WALL_POISSON * WALL_POISSON) / WALL_YOUNGS_MPA,
            1.0 / r_mm,
        )
    } else {
        (2.0 * own, 2.0 / r_mm)
    };
    let a = (3.0 * fn_n / (inv_r * 4.0 / inv_e)).cbrt();
    let p0 = if a > 0.0 {
        3.0 * fn_n / (2.0 * std::f64::consts::PI * a * a)
    } else {
        0.0
    };
    (a, p0)
}

/// The check over a particle's loads; `None` without a pressing contact.
pub fn check(
    capsules: &[Capsule],
    loads: &[ContactLoad],
    material: &Material,
) -> Option<HertzCheck> {
    let mut best: Option<HertzCheck> = None;
    for (i, l) in loads.iter().enumerate() {
        let fnorm = normal_force(capsules, l);
        if fnorm <= 0.0 {
            continue;
        }
        let r = capsules[nearest_capsule(capsules, &l.point())].radius_mm;
        let (a, p0) = contact(material, r, fnorm, l.wall);
        let ring = (1.0 - 2.0 * material.poissons_ratio) / 3.0 * p0;
        if best.is_none_or(|b| p0 > b.max_contact_pressure_mpa) {
            best = Some(HertzCheck {
                max_contact_pressure_mpa: p0,
                max_ring_tensile_stress_mpa: ring,
                contact_radius_mm: a,
                contact: i,
            });
        }
    }
    best
}

/// The direction from the axis to a contact point (unit), or `None` on the axis.
pub fn outward_normal(capsules: &[Capsule], p: &Vec3) -> Option<Vec3> {
    let c = &capsules[nearest_capsule(capsules, p)];
    let axis = c.a() + (c.b() - c.a()) * axis_parameter(c, p);
    let d = p - axis;
    (d.norm() > 1e-9 * c.radius_mm).then(|| d.normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hertz_sphere_on_sphere_matches_johnson() {
        // Two alumina spheres of R = 2 mm, F = 10 N, E 383 GPa, ν 0.23:
        // E* = E/(2(1−ν²)), R* = 1 mm, a = (3 F R*/(4E*))^{1/3}, p₀ = 3F/(2πa²).
        let m = Material {
            weibull_modulus: 10.0,
            sigma0_mpa: 60.0,
            v0_mm3: 11.9,
            youngs_modulus_mpa: 383e3,
            poissons_ratio: 0.23,
            density_kg_per_m3: 3800.0,
            powder_bed: false,
        };
        let (a, p0) = contact(&m, 2.0, 10.0, false);
        let estar = 383e3 / (2.0 * (1.0 - 0.23f64.powi(2)));
        let want_a = (3.0 * 10.0 * 1.0 / (4.0 * estar)).cbrt();
        assert!((a / want_a - 1.0).abs() < 1e-12);
        assert!((p0 - 3.0 * 10.0 / (2.0 * std::f64::consts::PI * want_a * want_a)).abs() < 1e-6);
        // The mean pressure F/(πa²) is 2/3 of p₀.
        assert!((10.0 / (std::f64::consts::PI * a * a) / p0 - 2.0 / 3.0).abs() < 1e-12);
    }
}
