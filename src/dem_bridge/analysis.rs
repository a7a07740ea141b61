//! Everything SPEC §4 measures on a packing, computed from the DEM's plain output.

use super::forces::{ForceDistribution, force_distribution};
use super::stress::{
    ContactForce, ParticleStress, StressDistribution, particle_stresses, stress_distribution,
};
use super::structure::{
    CylinderRegion, Rdf, carman_kozeny_m2, coordination_number, radial_distribution, tortuosity,
};
use crate::dem::Packing;
use serde::Serialize;

/// The analysis of one packing. SI units unless a name says otherwise.
#[derive(Clone, Debug, Serialize)]
pub struct PackingAnalysis {
    pub bodies: usize,
    pub contacts: usize,
    pub particle_contacts: usize,
    pub wall_contacts: usize,
    pub porosity: f64,
    /// Porosity at least one particle length from the walls and the bed top (NaN for beds
    /// too small to have such a region; the permeability then uses `porosity`).
    pub porosity_interior: f64,
    /// Mean particle–particle contacts per body (each contact counted for both bodies).
    pub coordination: f64,
    /// Bodies whose centre is at least one bounding radius inside every wall and the bed top.
    pub core_bodies: usize,
    /// Which bodies P(i) covers: "core", or "all" when the core holds fewer than
    /// [`MIN_CORE_BODIES`] loaded bodies (small packings).
    pub stress_region: &'static str,
    pub forces: Option<ForceDistribution>,
    pub stress: Option<StressDistribution>,
    pub rdf: Rdf,
    /// Carman–Kozeny estimate on the core porosity, m².
    pub permeability_m2: f64,
    pub tortuosity: f64,
    /// Sphericity and volume-equivalent diameter used in the permeability estimate.
    pub sphericity: f64,
    pub equivalent_diameter_m: f64,
    /// Per-body stresses (indexed like `Packing::bodies`).
    #[serde(skip)]
    pub particle_stresses: Vec<ParticleStress>,
    #[serde(skip)]
    pub core: Vec<bool>,
}

/// Porosity of the part of the bed at least `margin_m` from the side wall, the floor and the
/// bed's top. Bodies crossing the region's boundary count by the share of their interior
/// sample points inside it. `NaN` when the bed is too small to have such a region.
pub fn central_porosity(packing: &Packing, margin_m: f64) -> f64 {
    let c = &packing.container;
    let (r, z_lo, z_hi) = (
        c.radius_m - margin_m,
        c.floor_z_m + margin_m,
        c.floor_z_m + packing.stats.bed_height_m - margin_m,
    );
    if r <= 0.0 || z_hi <= z_lo {
        return f64::NAN;
    }
    let mut samples: Vec<Option<Vec<crate::dem::Vec3>>> = vec![None; packing.templates.len()];
    let mut solid = 0.0;
    for b in &packing.bodies {
        let t = &packing.templates[b.template as usize];
        let br = t.bounding_radius_m * b.scale;
        let p = b.position_m;
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        if rho - br >= r || p.z + br <= z_lo || p.z - br >= z_hi {
            continue;
        }
        if rho + br <= r && p.z - br >= z_lo && p.z + br <= z_hi {
            solid += b.volume_m3;
            continue;
        }
        let pts = samples[b.template as usize].get_or_insert_with(|| t.interior_samples(4000));
        let rm = b.orientation.matrix();
        let inside = pts
            .iter()
            .filter(|q| {
                let x = p + crate::dem::rotation::mat_vec(&rm, &(**q * b.scale));
                (x.x * x.x + x.y * x.y).sqrt() < r && x.z > z_lo && x.z < z_hi
            })
            .count();
        solid += b.volume_m3 * inside as f64 / pts.len().max(1) as f64;
    }
    1.0 - solid / (std::f64::consts::PI * r * r * (z_hi - z_lo))
}

/// Fewest loaded core bodies for P(i) on the core alone.
pub const MIN_CORE_BODIES: usize = 20;

/// The contact forces of a packing as the stress analysis sees them (force on body i).
pub fn contact_forces(packing: &Packing) -> Vec<ContactForce> {
    packing
        .contacts
        .iter()
        .map(|c| {
            let (n, ft) = (c.normal, c.ft_n);
            let force_on_i = match c.body_j {
                // Pair: `normal` points from i to j and `ft_n` acts on j.
                Some(_) => -(n * c.fn_n + ft),
                // Wall: `normal` points from the wall into i and `ft_n` acts on i.
                None => n * c.fn_n + ft,
            };
            ContactForce {
                body_i: c.body_i as usize,
                body_j: c.body_j.map(|j| j as usize),
                point_m: [c.point_m.x, c.point_m.y, c.point_m.z],
                force_on_i_n: [force_on_i.x, force_on_i.y, force_on_i.z],
            }
        })
        .collect()
}

/// The region the bodies occupy: the container's cylinder from the floor to the bed top.
pub fn bed_region(packing: &Packing) -> CylinderRegion {
    let c = &packing.container;
    CylinderRegion {
        radius_m: c.radius_m,
        z_min_m: c.floor_z_m,
        z_max_m: c.floor_z_m + packing.stats.bed_height_m,
    }
}

/// How far g(r) reaches: five volume-equivalent diameters (the first shells and their decay),
/// but never more than 40 % of the bed's radius or half-height. Origins keep r_max from every
/// wall (no edge correction), so a shallow fast-preset bed (1 D tall) would otherwise have no
/// origin at all; the shorter range still shows the contact shell.
fn rdf_range_m(region: &CylinderRegion, d_eq_m: f64) -> f64 {
    let half_height = 0.5 * (region.z_max_m - region.z_min_m);
    (5.0 * d_eq_m.max(1e-9))
        .min(0.4 * region.radius_m.min(half_height))
        .max(1e-9)
}

/// Analyses a packing. `sphericity` is the sintered shape's Ψ (for the permeability estimate).
pub fn analyse(packing: &Packing, sphericity: f64) -> PackingAnalysis {
    let n = packing.bodies.len();
    let centres: Vec<[f64; 3]> = packing
        .bodies
        .iter()
        .map(|b| [b.position_m.x, b.position_m.y, b.position_m.z])
        .collect();
    let volumes: Vec<f64> = packing.bodies.iter().map(|b| b.volume_m3).collect();
    let forces = contact_forces(packing);
    let stresses = particle_stresses(&centres, &volumes, &forces);
    let region = bed_region(packing);
    let margin = packing
        .templates
        .iter()
        .map(|t| t.bounding_radius_m)
        .fold(0.0, f64::max)
        * packing.bodies.iter().map(|b| b.scale).fold(1.0, f64::max);
    let core: Vec<bool> = centres
        .iter()
        .map(|p| region.contains_with_margin(p, margin))
        .collect();
    let particle_fn: Vec<f64> = packing
        .contacts
        .iter()
        .filter(|c| c.body_j.is_some())
        .map(|c| c.fn_n)
        .collect();
    let particle_contacts = particle_fn.len();
    let mean_volume = if n > 0 {
        volumes.iter().sum::<f64>() / n as f64
    } else {
        0.0
    };
    let d_eq = (6.0 * mean_volume / std::f64::consts::PI).cbrt();
    // The central region keeps one particle length L from every wall and from the bed top.
    let length = packing
        .templates
        .iter()
        .map(|t| t.length_m)
        .fold(0.0, f64::max);
    let porosity_interior = central_porosity(packing, length);
    let eps = if porosity_interior.is_finite() {
        porosity_interior
    } else {
        packing.stats.porosity
    };
    let (stress, stress_region) = match stress_distribution(&stresses, &core) {
        Some(d) if d.particles >= MIN_CORE_BODIES => (Some(d), "core"),
        _ => (stress_distribution(&stresses, &vec![true; n]), "all"),
    };
    PackingAnalysis {
        bodies: n,
        contacts: packing.contacts.len(),
        particle_contacts,
        wall_contacts: packing.contacts.len() - particle_contacts,
        porosity: packing.stats.porosity,
        porosity_interior,
        coordination: coordination_number(n, particle_contacts),
        core_bodies: core.iter().filter(|c| **c).count(),
        forces: force_distribution(&particle_fn),
        stress_region,
        stress,
        rdf: radial_distribution(&centres, &region, rdf_range_m(&region, d_eq), 50),
        permeability_m2: carman_kozeny_m2(sphericity, d_eq, eps),
        tortuosity: tortuosity(eps),
        sphericity,
        equivalent_diameter_m: d_eq,
        particle_stresses: stresses,
        core,
    }
}
