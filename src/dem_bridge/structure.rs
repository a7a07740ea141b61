//! Structure of a packing: radial distribution of the centres, coordination, and the
//! permeability and tortuosity estimates of SPEC §4.

use serde::Serialize;

/// A cylindrical container region, SI.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CylinderRegion {
    /// Axis along z through (x, y) = (0, 0).
    pub radius_m: f64,
    pub z_min_m: f64,
    pub z_max_m: f64,
}

impl CylinderRegion {
    pub fn volume_m3(&self) -> f64 {
        std::f64::consts::PI * self.radius_m * self.radius_m * (self.z_max_m - self.z_min_m)
    }

    /// Whether `p` lies at least `margin` inside every wall of the region.
    pub fn contains_with_margin(&self, p: &[f64; 3], margin: f64) -> bool {
        (p[0] * p[0] + p[1] * p[1]).sqrt() <= self.radius_m - margin
            && p[2] >= self.z_min_m + margin
            && p[2] <= self.z_max_m - margin
    }
}

/// The radial distribution function g(r) of body centres.
#[derive(Clone, Debug, Serialize)]
pub struct Rdf {
    pub r_m: Vec<f64>,
    pub g: Vec<f64>,
    /// Centres used as origins (at least `r_max` from every wall).
    pub reference_bodies: usize,
}

/// g(r) up to `r_max_m` in `bins` shells. Origins are the centres at least `r_max_m` from the
/// walls, so every shell lies inside the packing (no edge correction needed); the density is
/// that of all centres in `region`.
pub fn radial_distribution(
    centres_m: &[[f64; 3]],
    region: &CylinderRegion,
    r_max_m: f64,
    bins: usize,
) -> Rdf {
    let dr = r_max_m / bins as f64;
    let inside: Vec<&[f64; 3]> = centres_m
        .iter()
        .filter(|p| region.contains_with_margin(p, 0.0))
        .collect();
    let density = inside.len() as f64 / region.volume_m3();
    let origins: Vec<&[f64; 3]> = inside
        .iter()
        .copied()
        .filter(|p| region.contains_with_margin(p, r_max_m))
        .collect();
    let mut counts = vec![0usize; bins];
    // A uniform grid of cell r_max keeps this O(N) for large packings.
    let cell = r_max_m.max(1e-12);
    let key = |p: &[f64; 3]| {
        [
            (p[0] / cell).floor() as i64,
            (p[1] / cell).floor() as i64,
            (p[2] / cell).floor() as i64,
        ]
    };
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> =
        std::collections::HashMap::new();
    for (i, p) in inside.iter().enumerate() {
        grid.entry(key(p)).or_default().push(i);
    }
    for o in &origins {
        let k = key(o);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                        continue;
                    };
                    for &j in list {
                        let q = inside[j];
                        let d =
                            ((q[0] - o[0]).powi(2) + (q[1] - o[1]).powi(2) + (q[2] - o[2]).powi(2))
                                .sqrt();
                        if d > 0.0 && d < r_max_m {
                            counts[((d / dr) as usize).min(bins - 1)] += 1;
                        }
                    }
                }
            }
        }
    }
    let r_m: Vec<f64> = (0..bins).map(|b| (b as f64 + 0.5) * dr).collect();
    let g = (0..bins)
        .map(|b| {
            let (r0, r1) = (b as f64 * dr, (b + 1) as f64 * dr);
            let shell = 4.0 / 3.0 * std::f64::consts::PI * (r1.powi(3) - r0.powi(3));
            let expected = origins.len() as f64 * density * shell;
            if expected > 0.0 {
                counts[b] as f64 / expected
            } else {
                0.0
            }
        })
        .collect();
    Rdf {
        r_m,
        g,
        reference_bodies: origins.len(),
    }
}

// The Carman–Kozeny and tortuosity correlations live in `crate::flow::correlations`.
pub use crate::flow::correlations::{carman_kozeny_m2, tortuosity_correlation as tortuosity};

/// Mean number of particle–particle contacts per body, counting each contact for both bodies.
pub fn coordination_number(bodies: usize, particle_contacts: usize) -> f64 {
    if bodies == 0 {
        0.0
    } else {
        2.0 * particle_contacts as f64 / bodies as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rdf_of_a_simple_cubic_lattice_peaks_at_the_spacing() {
        let a = 0.01;
        let mut centres = Vec::new();
        for i in -12..=12 {
            for j in -12..=12 {
                for k in 0..25 {
                    let p = [i as f64 * a, j as f64 * a, k as f64 * a + a / 2.0];
                    if (p[0] * p[0] + p[1] * p[1]).sqrt() < 0.12 {
                        centres.push(p);
                    }
                }
            }
        }
        let region = CylinderRegion {
            radius_m: 0.12,
            z_min_m: 0.0,
            z_max_m: 0.25,
        };
        let rdf = radial_distribution(&centres, &region, 2.475 * a, 45);
        // Shells of 6 at a, 12 at √2·a, 8 at √3·a: g ∝ count/r², so the first two peaks are
        // equal (6/a²) and the third is 8/(3a²).
        let first = (0..45).find(|&b| rdf.g[b] > 0.0).unwrap();
        assert!(
            (rdf.r_m[first] - a).abs() < 0.06 * a,
            "first shell at {}",
            rdf.r_m[first]
        );
        let second = (0..45)
            .find(|&b| rdf.r_m[b] > 1.3 * a && rdf.g[b] > 0.0)
            .unwrap();
        assert!((rdf.r_m[second] - 2f64.sqrt() * a).abs() < 0.06 * a);
        assert!(
            (rdf.g[second] / rdf.g[first] - 1.0).abs() < 0.1,
            "{} vs {}",
            rdf.g[second],
            rdf.g[first]
        );
        // Nothing closer than the spacing.
        assert!(
            rdf.g
                .iter()
                .zip(&rdf.r_m)
                .filter(|(_, r)| **r < 0.9 * a)
                .all(|(g, _)| *g == 0.0)
        );
    }
}
