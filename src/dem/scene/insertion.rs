//! Where bodies enter a scene: the pour's batches and the compression's lattice, drawn from
//! the run's seeded random streams. The DEM run and the LAMMPS deck planner
//! ([`crate::dem_bridge::lammps::plan`]) both insert through these functions, so that a deck
//! replays aggfab's scene body for body.

use super::BodySpec;
use super::profile::SceneConfig;
use crate::dem::{Quat, Vec3};
use crate::error::{Error, Result};
use rand_core::{Rng, SeedableRng};

/// The random stream `stream` of a run seeded `seed` (also used by the LAMMPS deck writer, so
/// that its insertions are the same as aggfab's).
pub(crate) fn rng_for(seed: u64, stream: u64) -> rand_pcg::Pcg64Mcg {
    // SplitMix64 of (seed, stream): independent, reproducible streams per batch.
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    rand_pcg::Pcg64Mcg::seed_from_u64(z ^ (z >> 31))
}

/// A uniform draw in [0, 1) with 53 random bits.
pub(crate) fn uniform(rng: &mut rand_pcg::Pcg64Mcg) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The template a uniform draw `u` picks, by the spec's weights.
pub(crate) fn pick_template(spec: &BodySpec, u: f64) -> usize {
    let total: f64 = spec.weights.iter().sum();
    let mut acc = 0.0;
    for (i, w) in spec.weights.iter().enumerate() {
        acc += w / total;
        if u < acc {
            return i;
        }
    }
    spec.weights.len() - 1
}

/// One body as drawn for insertion: template, size factor, place, orientation, velocity.
pub struct Draw {
    pub template: usize,
    pub scale: f64,
    pub position_m: Vec3,
    pub orientation: Quat,
    pub velocity_m_per_s: Vec3,
}

/// The `n` bodies of pour batch `batch` (SPEC §4: a square grid at the insertion height when it
/// fits, else random non-overlapping places in a slab above it), clear of the bodies already
/// in the container (`existing_m`, centres). `first_body` only names the body in the error.
/// The DEM run and the LAMMPS deck writer both insert through this, so they draw the same
/// bodies from the same seed.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pour_batch(
    cfg: &SceneConfig,
    spec: &BodySpec,
    seed: u64,
    batch: u64,
    first_body: usize,
    n: usize,
    container_radius_m: f64,
    existing_m: &[Vec3],
) -> Result<Vec<Draw>> {
    let Some(p) = cfg.pour() else {
        return Err(Error::Internal(
            "pour_batch of a scene that is not a pour".into(),
        ));
    };
    let poly = cfg.particles.polydispersity;
    let g = p.batch_grid as usize;
    let mut rng = rng_for(seed, batch);
    let rb = spec
        .templates
        .iter()
        .map(|t| t.bounding_radius_m)
        .fold(0.0, f64::max)
        * (1.0 + poly);
    let rc = container_radius_m;
    let z0 = p.insertion_height_mm * 1e-3;
    let gap = 0.05 * rb;
    let s = 2.0 * rb + gap;
    let half = 0.5 * (g as f64 - 1.0);
    let fits = half * s * std::f64::consts::SQRT_2 + rb <= rc - gap;
    let top = cfg.container.height_mm.unwrap_or(f64::INFINITY) * 1e-3;
    let existing: Vec<&Vec3> = existing_m.iter().filter(|x| x.z > z0 - 4.0 * rb).collect();
    let lim = (2.0 * rb + gap) * (2.0 * rb + gap);
    let free = |c: &Vec3, placed: &[Vec3]| {
        placed
            .iter()
            .chain(existing.iter().copied())
            .all(|q| (c - q).norm_squared() >= lim)
    };
    let mut placed: Vec<Vec3> = Vec::with_capacity(n);
    for k in 0..n {
        let mut site = None;
        if fits {
            let (i, j) = (k % g, k / g);
            let c = Vec3::new((i as f64 - half) * s, (j as f64 - half) * s, z0);
            if free(&c, &placed) {
                site = Some(c);
            }
        }
        let mut slab = 4.0 * rb;
        let mut tries = 0;
        while site.is_none() {
            let rr = (rc - rb - gap) * uniform(&mut rng).sqrt();
            let th = std::f64::consts::TAU * uniform(&mut rng);
            let c = Vec3::new(rr * th.cos(), rr * th.sin(), z0 + slab * uniform(&mut rng));
            if free(&c, &placed) {
                site = Some(c);
            }
            tries += 1;
            if tries % 500 == 0 {
                slab += 2.0 * rb;
            }
            if z0 + slab > top + 20.0 * rb {
                return Err(Error::input(
                    "[pour]",
                    format!(
                        "no free place for body {} near the insertion height {:.0} mm: the container is full",
                        first_body + k,
                        z0 * 1e3
                    ),
                    "lower --count, widen the container or raise insertion_height_mm",
                ));
            }
        }
        placed.push(site.expect("placed"));
    }
    let vmax = p.horizontal_speed_max_m_per_s;
    Ok(placed
        .into_iter()
        .map(|x| {
            let template = pick_template(spec, uniform(&mut rng));
            let scale = 1.0 + poly * (2.0 * uniform(&mut rng) - 1.0);
            let orientation =
                Quat::uniform(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng));
            let velocity_m_per_s = Vec3::new(
                vmax * (2.0 * uniform(&mut rng) - 1.0),
                vmax * (2.0 * uniform(&mut rng) - 1.0),
                0.0,
            );
            Draw {
                template,
                scale,
                position_m: x,
                orientation,
                velocity_m_per_s,
            }
        })
        .collect())
}

/// The compression scene's start: every body on a square lattice (free gap `lattice_gap_dp`·dp
/// between sites spaced by the particle length, and never closer than twice the reach of a body
/// from its centre of mass), layers stacked from the floor, random orientations and velocities
/// from the run's lattice stream.
pub struct LatticeFill {
    pub draws: Vec<Draw>,
    /// Highest point any body can reach from its site, m (sets the settle time).
    pub top_m: f64,
    /// Site spacing, m.
    pub spacing_m: f64,
    /// Sites per layer: draw `k` sits in layer `k / layer_len`.
    pub layer_len: usize,
    /// Farthest a body reaches from its centre of mass (largest size), m.
    pub reach_m: f64,
    /// Free gap between neighbouring sites' reach spheres, m.
    pub gap_m: f64,
}

/// The lattice fill of a compression scene (the DEM run and the LAMMPS deck writer both start
/// from it, so they start from the same bodies).
pub fn lattice_fill(
    cfg: &SceneConfig,
    spec: &BodySpec,
    seed: u64,
    container_radius_m: f64,
) -> Result<LatticeFill> {
    let Some(c) = cfg.compress() else {
        return Err(Error::Internal(
            "lattice_fill of a scene that is not a compression".into(),
        ));
    };
    let mut rng = rng_for(seed, u64::MAX);
    let poly = cfg.particles.polydispersity;
    let len = spec
        .templates
        .iter()
        .map(|t| t.length_m)
        .fold(0.0, f64::max)
        * (1.0 + poly);
    let dp = spec
        .templates
        .iter()
        .map(|t| t.dp_min_m)
        .fold(f64::INFINITY, f64::min);
    // A body reaches its bounding radius from its centre of mass in any orientation, which for
    // non-convex or lopsided shapes (a tetrahedron frame) is more than half its length.
    let reach = spec
        .templates
        .iter()
        .map(|t| t.bounding_radius_m)
        .fold(0.0, f64::max)
        * (1.0 + poly);
    let a = len.max(2.0 * reach) + c.lattice_gap_dp * dp;
    let rc = container_radius_m;
    let m = (rc / a).ceil() as i64 + 1;
    let mut layer = Vec::new();
    for j in -m..=m {
        for i in -m..=m {
            let (x, y) = (i as f64 * a, j as f64 * a);
            if (x * x + y * y).sqrt() + reach + 0.25 * c.lattice_gap_dp * dp <= rc {
                layer.push((x, y));
            }
        }
    }
    if layer.is_empty() {
        return Err(Error::input(
            "[container]",
            "no lattice site fits in the cylinder",
            "make the container wider",
        ));
    }
    let mut top: f64 = 0.0;
    let mut draws = Vec::with_capacity(spec.count);
    for k in 0..spec.count {
        let (x, y) = layer[k % layer.len()];
        let z = reach + 0.5 * c.lattice_gap_dp * dp + (k / layer.len()) as f64 * a;
        top = top.max(z + reach);
        let template = pick_template(spec, uniform(&mut rng));
        let scale = 1.0 + poly * (2.0 * uniform(&mut rng) - 1.0);
        let orientation = Quat::uniform(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng));
        let vm = c.speed_max_m_per_s;
        let velocity_m_per_s = Vec3::new(
            vm * (2.0 * uniform(&mut rng) - 1.0),
            vm * (2.0 * uniform(&mut rng) - 1.0),
            vm * (2.0 * uniform(&mut rng) - 1.0),
        );
        draws.push(Draw {
            template,
            scale,
            position_m: Vec3::new(x, y, z),
            orientation,
            velocity_m_per_s,
        });
    }
    Ok(LatticeFill {
        draws,
        top_m: top,
        spacing_m: a,
        layer_len: layer.len(),
        reach_m: reach,
        gap_m: c.lattice_gap_dp * dp,
    })
}
