//! Glued-sphere bodies: a capsule cluster approximated by overlapping spheres, as LAMMPS's
//! `fix rigid/small` + granular pair styles need them.
//!
//! **Layout.** Each capsule of a template carries `k` spheres of the capsule's radius, centred
//! at equal spacing along its axis *including both cap centres* (`k ≥ 2`); a capsule with
//! coincident cap centres (a sphere) carries one. Spheres that coincide with an earlier one
//! (the shared centre of a tetrapod's arms, the vertices of a tetrahedron shared by three edges)
//! are kept once. Every sphere lies inside its capsule, so the glued body is inside the capsule
//! union: its volume is smaller and its surface is bumpy between the spheres
//! ([`Departure`] measures both, exactly, with the union quadrature of
//! [`crate::geometry::metrics::integrate_union`]: spheres are zero-length capsules).
//!
//! **Mass and inertia.** LAMMPS gives a rigid body the *sum* of its spheres' masses (each
//! `density · 4/3 π r³`), its centre of mass and inertia from the spheres (point masses plus
//! `0.4 m r²` each, for finite-size spheres), double-counting the overlaps. The body's true
//! figures are those of the capsule union (SPEC §4). We therefore choose each sphere's mass
//! (written as a per-atom density) so that the spheres reproduce, in this order of priority,
//! (1) the union's mass, (2) its centre of mass, (3) its inertia tensor: the masses closest
//! (least squares) to a uniform density that meet these ten linear conditions, accepted when
//! every mass stays positive; otherwise the same with (1)–(2) only; otherwise the uniform
//! density (mass exact). [`GluedTemplate::fit`] records which level was reached and the
//! inertia error left, which is what `rigid/small` will integrate with.

use crate::dem::{BodyCapsule, BodyTemplate, Vec3};
use crate::error::{Error, Result};
use crate::geometry::{self, Capsule, Resolution};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Fewest spheres per capsule: both cap centres.
pub const MIN_SPHERES_PER_CAPSULE: usize = 2;
/// Most spheres per capsule accepted (far beyond any useful resolution).
pub const MAX_SPHERES_PER_CAPSULE: usize = 1000;

/// One sphere of a glued body, in the template's body frame (principal frame about the COM of
/// the capsule union), at scale 1. SI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GluedSphere {
    pub centre_m: Vec3,
    pub radius_m: f64,
    /// The mass LAMMPS will give this sphere, kg (see the module notes).
    pub mass_kg: f64,
}

impl GluedSphere {
    /// The per-atom density that gives [`GluedSphere::mass_kg`], kg/m³.
    pub fn density_kg_per_m3(&self) -> f64 {
        self.mass_kg / (4.0 / 3.0 * PI * self.radius_m.powi(3))
    }
}

/// How far the sphere masses reproduce the union's mass properties.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MassFit {
    /// Mass, centre of mass and inertia tensor of the union (to the least-squares residual
    /// when the sphere layout cannot carry the inertia exactly).
    MassComInertia,
    /// Mass and centre of mass; inertia as the spheres give it.
    MassCom,
    /// A uniform density scaled to the union's mass.
    Mass,
}

/// A template as glued spheres, with the figures of its approximation.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GluedTemplate {
    /// Index of the template in the scene.
    pub template: u32,
    pub spheres_per_capsule: usize,
    pub spheres: Vec<GluedSphere>,
    /// Mass of the capsule union, kg (= Σ sphere masses).
    pub mass_kg: f64,
    pub fit: MassFit,
    /// Inertia of the sphere set about the union's COM in the body frame, kg·m² (row-major 3×3,
    /// as `rigid/small` computes it from the atoms).
    pub inertia_spheres_kg_m2: [[f64; 3]; 3],
    /// Principal moments of the union, kg·m² (the template's).
    pub inertia_union_kg_m2: [f64; 3],
    /// Largest |I_spheres − I_union| entry over the largest principal moment of the union.
    pub inertia_rel_error: f64,
    /// The same for a uniform sphere density (what LAMMPS does without the correction).
    pub inertia_rel_error_uniform: f64,
    /// Distance between the spheres' centre of mass and the union's, m.
    pub com_offset_m: f64,
    /// Smallest sphere mass over the uniform-density mass of that sphere.
    pub min_mass_ratio: f64,
}

/// Sphere centres and radii (body frame, m) of capsules `(a, b, r)` with `k` spheres per
/// capsule; coincident spheres kept once.
pub fn sphere_layout(capsules: &[(Vec3, Vec3, f64)], k: usize) -> Result<Vec<(Vec3, f64)>> {
    check_k(k)?;
    let mut out: Vec<(Vec3, f64)> = Vec::new();
    for &(a, b, r) in capsules {
        let len = (b - a).norm();
        let n = if len <= 1e-12 * r { 1 } else { k };
        for i in 0..n {
            let c = if n == 1 {
                a
            } else {
                a + (b - a) * (i as f64 / (n - 1) as f64)
            };
            let tol = 1e-9 * r;
            if !out
                .iter()
                .any(|(p, s)| (p - c).norm() <= tol && (s - r).abs() <= tol)
            {
                out.push((c, r));
            }
        }
    }
    Ok(out)
}

fn check_k(k: usize) -> Result<()> {
    if !(MIN_SPHERES_PER_CAPSULE..=MAX_SPHERES_PER_CAPSULE).contains(&k) {
        return Err(Error::input(
            "--lammps-spheres",
            format!("{k} spheres per capsule"),
            format!(
                "give {MIN_SPHERES_PER_CAPSULE} to {MAX_SPHERES_PER_CAPSULE} (both cap centres carry a sphere; docs/lammps.md tabulates the shape error per k)"
            ),
        ));
    }
    Ok(())
}

/// Inertia of point masses with sphere inertia `0.4 m r²` about the origin.
fn sphere_inertia(spheres: &[(Vec3, f64)], masses: &[f64]) -> [[f64; 3]; 3] {
    let mut i = [[0.0; 3]; 3];
    for ((c, r), m) in spheres.iter().zip(masses) {
        let own = 0.4 * r * r;
        let d2 = c.norm_squared();
        for a in 0..3 {
            for b in 0..3 {
                let delta = if a == b { d2 + own } else { 0.0 };
                i[a][b] += m * (delta - c[a] * c[b]);
            }
        }
    }
    i
}

fn inertia_error(i: &[[f64; 3]; 3], target: &Vec3) -> f64 {
    let scale = target.max().max(1e-300);
    let mut e: f64 = 0.0;
    for a in 0..3 {
        for b in 0..3 {
            let t = if a == b { target[a] } else { 0.0 };
            e = e.max((i[a][b] - t).abs());
        }
    }
    e / scale
}

/// Masses closest to `m0` (least squares) with `A m = rhs` over the first `rows` conditions.
fn constrained_masses(a: &DMatrix<f64>, rhs: &DVector<f64>, m0: &DVector<f64>) -> DVector<f64> {
    let resid = rhs - a * m0;
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let dm = svd
        .solve(&resid, 1e-10 * smax.max(1e-300))
        .unwrap_or_else(|_| DVector::zeros(m0.len()));
    m0 + dm
}

/// Template `t` as aggfab bodies of glued spheres: `k` zero-length capsules per capsule
/// ([`sphere_layout`]) in `t`'s body frame, with the union's mass, inertia and volume (what
/// the deck's fitted sphere masses carry to `rigid/small`). Run by aggfab's own DEM, it has
/// LAMMPS's contact geometry with aggfab's engine: `aggfab validate --glued-spheres`
/// (docs/lammps.md, "Where the porosity bias comes from").
pub fn glued_body_template(t: &BodyTemplate, k: usize) -> Result<BodyTemplate> {
    let caps: Vec<(Vec3, Vec3, f64)> = t
        .capsules
        .iter()
        .map(|c| (c.a_m, c.b_m, c.radius_m))
        .collect();
    let capsules = sphere_layout(&caps, k)?
        .into_iter()
        .map(|(c, r)| BodyCapsule {
            a_m: c,
            b_m: c,
            radius_m: r,
        })
        .collect();
    Ok(BodyTemplate {
        name: format!("{} (glued spheres, k = {k})", t.name),
        capsules,
        ..t.clone()
    })
}

impl GluedTemplate {
    /// Glues `k` spheres per capsule onto template `t` (index `index` in its scene).
    pub fn build(index: u32, t: &BodyTemplate, k: usize) -> Result<GluedTemplate> {
        let caps: Vec<(Vec3, Vec3, f64)> = t
            .capsules
            .iter()
            .map(|c| (c.a_m, c.b_m, c.radius_m))
            .collect();
        let spheres = sphere_layout(&caps, k)?;
        let n = spheres.len();
        let mass = t.mass_kg;
        let vols: Vec<f64> = spheres.iter().map(|(_, r)| r.powi(3)).collect();
        let vsum: f64 = vols.iter().sum();
        let uniform = DVector::from_iterator(n, vols.iter().map(|v| mass * v / vsum));
        // Conditions, each row scaled to O(1): mass; COM (3); inertia xx, yy, zz, xy, xz, yz.
        let l = t.bounding_radius_m.max(1e-12);
        let mut a = DMatrix::zeros(10, n);
        for (s, (c, r)) in spheres.iter().enumerate() {
            let own = 0.4 * r * r;
            a[(0, s)] = 1.0;
            for d in 0..3 {
                a[(1 + d, s)] = c[d] / l;
            }
            a[(4, s)] = (c.y * c.y + c.z * c.z + own) / (l * l);
            a[(5, s)] = (c.x * c.x + c.z * c.z + own) / (l * l);
            a[(6, s)] = (c.x * c.x + c.y * c.y + own) / (l * l);
            a[(7, s)] = -c.x * c.y / (l * l);
            a[(8, s)] = -c.x * c.z / (l * l);
            a[(9, s)] = -c.y * c.z / (l * l);
        }
        let i_u = t.inertia_kg_m2;
        let rhs = DVector::from_vec(vec![
            mass,
            0.0,
            0.0,
            0.0,
            i_u.x / (l * l),
            i_u.y / (l * l),
            i_u.z / (l * l),
            0.0,
            0.0,
            0.0,
        ]);
        let accept = |m: &DVector<f64>| m.iter().zip(uniform.iter()).all(|(m, u)| *m >= 1e-3 * u);
        let full = constrained_masses(&a, &rhs, &uniform);
        let com_only = constrained_masses(
            &a.rows(0, 4).into_owned(),
            &rhs.rows(0, 4).into_owned(),
            &uniform,
        );
        let (fit, masses) = if n > 1 && accept(&full) {
            (MassFit::MassComInertia, full)
        } else if n > 1 && accept(&com_only) {
            (MassFit::MassCom, com_only)
        } else {
            (MassFit::Mass, uniform.clone())
        };
        // Exact mass whatever the level (round-off of the solve).
        let total: f64 = masses.iter().sum();
        let masses: Vec<f64> = masses.iter().map(|m| m * mass / total).collect();
        let com = spheres
            .iter()
            .zip(&masses)
            .fold(Vec3::zeros(), |acc, ((c, _), m)| acc + c * *m)
            / mass;
        let inertia = sphere_inertia(&spheres, &masses);
        let inertia_uniform = sphere_inertia(&spheres, uniform.as_slice());
        let min_mass_ratio = masses
            .iter()
            .zip(uniform.iter())
            .map(|(m, u)| m / u)
            .fold(f64::INFINITY, f64::min);
        Ok(GluedTemplate {
            template: index,
            spheres_per_capsule: k,
            spheres: spheres
                .iter()
                .zip(&masses)
                .map(|((c, r), m)| GluedSphere {
                    centre_m: *c,
                    radius_m: *r,
                    mass_kg: *m,
                })
                .collect(),
            mass_kg: mass,
            fit,
            inertia_spheres_kg_m2: inertia,
            inertia_union_kg_m2: [i_u.x, i_u.y, i_u.z],
            inertia_rel_error: inertia_error(&inertia, &i_u),
            inertia_rel_error_uniform: inertia_error(&inertia_uniform, &i_u),
            com_offset_m: com.norm(),
            min_mass_ratio,
        })
    }

    /// Largest distance from the COM to a sphere's surface, m (scale 1).
    pub fn extent_m(&self) -> f64 {
        self.spheres
            .iter()
            .map(|s| s.centre_m.norm() + s.radius_m)
            .fold(0.0, f64::max)
    }
}

/// How far a glued-sphere body departs from its capsule union.
#[derive(Clone, Debug, Serialize)]
pub struct Departure {
    pub spheres_per_capsule: usize,
    pub spheres: usize,
    pub capsule_volume_mm3: f64,
    pub glued_volume_mm3: f64,
    /// Glued volume / capsule volume (≤ 1: the spheres lie inside the capsules).
    pub volume_ratio: f64,
    pub capsule_sphericity: f64,
    pub glued_sphericity: f64,
    /// Glued Ψ − capsule Ψ.
    pub sphericity_change: f64,
    /// Largest depth of the grooves between neighbouring spheres of a capsule, over dp:
    /// `(r − sqrt(r² − (s/2)²)) / 2r` for spacing `s < 2r`; 0.5 when the spheres do not touch.
    pub groove_depth_dp: f64,
}

/// Volume and sphericity of `k` glued spheres per capsule against the capsule union itself,
/// both by the exact union quadrature at `res`.
pub fn departure(capsules_mm: &[Capsule], k: usize, res: Resolution) -> Result<Departure> {
    if capsules_mm.is_empty() {
        return Err(Error::input(
            "capsules",
            "the list is empty",
            "give at least one capsule",
        ));
    }
    let caps: Vec<(Vec3, Vec3, f64)> = capsules_mm
        .iter()
        .map(|c| (c.a(), c.b(), c.radius_mm))
        .collect();
    let layout = sphere_layout(&caps, k)?;
    let rmin = capsules_mm
        .iter()
        .map(|c| c.radius_mm)
        .fold(f64::INFINITY, f64::min);
    let quad = res.quadrature(rmin);
    let union = geometry::metrics::integrate_union(capsules_mm, quad);
    let spheres: Vec<Capsule> = layout
        .iter()
        .map(|(c, r)| Capsule::new(*c, *c, *r))
        .collect();
    let glued = geometry::metrics::integrate_union(&spheres, quad);
    let psi_c = geometry::metrics::sphericity(union.volume_mm3, union.surface_mm2);
    let psi_g = geometry::metrics::sphericity(glued.volume_mm3, glued.surface_mm2);
    let groove = capsules_mm
        .iter()
        .filter(|c| c.axis_length_mm() > 1e-12 * c.radius_mm)
        .map(|c| {
            let s = c.axis_length_mm() / (k - 1) as f64;
            let r = c.radius_mm;
            if s >= 2.0 * r {
                0.5
            } else {
                (r - (r * r - 0.25 * s * s).sqrt()) / (2.0 * r)
            }
        })
        .fold(0.0, f64::max);
    Ok(Departure {
        spheres_per_capsule: k,
        spheres: layout.len(),
        capsule_volume_mm3: union.volume_mm3,
        glued_volume_mm3: glued.volume_mm3,
        volume_ratio: glued.volume_mm3 / union.volume_mm3,
        capsule_sphericity: psi_c,
        glued_sphericity: psi_g,
        sphericity_change: psi_g - psi_c,
        groove_depth_dp: groove,
    })
}
