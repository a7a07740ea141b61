//! The wall thickness of infilled regions, measured in 3-D on the part: what the debinding
//! model's slab stands for.
//!
//! Binder leaves an infilled region through the part's surface, in 3-D: a horizontal rod vents
//! up and down as well as sideways, which no in-plane measure of a layer's island sees. The
//! measure is the **local thickness** of the solid (Hildebrand & Rüegsegger, J. Microsc. 185,
//! 1997; the standard thickness of porous and trabecular structures): at a point, the radius of
//! the largest ball inside the solid that contains it. Its radius is the diffusion path from the
//! deepest binder of that section to the surface; an island's wall is the mean over its area.
//! A rod of radius R gives R, a slab of thickness t vented on both faces t/2, a square prism of
//! side a about 0.47·a (a/2 where the inscribed circle reaches, less in the corners); a
//! junction of rods weighs what its area weighs.
//!
//! Computed on samples: each island of each layer is sampled on a grid at its slice plane, each
//! sample's distance to the mesh surface is taken (parry's BVH point query: the radius of the
//! largest ball centred there), and a sample's local thickness is the largest such radius among
//! the samples (of any layer) whose ball contains it. Hollow islands keep their perimeters'
//! width (the cavity vents poorly, SPEC §3's hollow cuboid), but their samples are ball centres
//! too (the solid is the mesh).

use super::slice::Layers;
use super::toolpath::Toolpaths;
use crate::error::{Error, Result};
use crate::geometry::Mesh;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::TriMesh;
use rayon::prelude::*;

/// Samples per island (at most; spacing at least [`MIN_SPACING_MM`]).
pub const SAMPLES_PER_ISLAND: f64 = 600.0;
/// Finest sample spacing, mm.
pub const MIN_SPACING_MM: f64 = 0.05;
/// Ball centres considered per layer (at most; thinned evenly beyond): bounds the cost on big
/// solid parts, where a few deep balls cover most samples anyway.
pub const CENTRES_MAX: usize = 30_000;

/// One sample: position (bed frame) and the radius of the largest ball centred there, mm.
#[derive(Clone, Copy)]
struct Sample {
    p: [f64; 3],
    r: f64,
}

/// Samples of one island at its slice plane, midpoints of whole cells across its box.
fn island_samples(isl: &super::polygon::Island, z: f64, surface: &TriMesh) -> Vec<Sample> {
    let area = isl.area_mm2();
    if !(area > 0.0) || isl.contour.len() < 3 {
        return Vec::new();
    }
    let h = MIN_SPACING_MM.max((area / SAMPLES_PER_ISLAND).sqrt());
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &isl.contour {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let nx = ((hi[0] - lo[0]) / h).ceil().max(1.0) as usize;
    let ny = ((hi[1] - lo[1]) / h).ceil().max(1.0) as usize;
    let (hx, hy) = ((hi[0] - lo[0]) / nx as f64, (hi[1] - lo[1]) / ny as f64);
    let mut out = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            let p = [lo[0] + (i as f64 + 0.5) * hx, lo[1] + (j as f64 + 0.5) * hy];
            if isl.contains(p) {
                let r = surface.distance_to_local_point(PVec::new(p[0], p[1], z), false);
                out.push(Sample {
                    p: [p[0], p[1], z],
                    r,
                });
            }
        }
    }
    out
}

/// Sets `slab_thickness_mm` of every infilled island of `tp` to its mean local thickness on
/// `mesh` (the placed mesh `layers` were cut from).
pub fn measure_infilled_walls(tp: &mut Toolpaths, layers: &Layers, mesh: &Mesh) -> Result<()> {
    let any = tp
        .layers
        .iter()
        .any(|l| l.islands.iter().any(|i| i.hollow.is_none()));
    if !any {
        return Ok(());
    }
    let verts: Vec<PVec> = mesh
        .vertices
        .iter()
        .map(|v| PVec::new(v[0], v[1], v[2]))
        .collect();
    let surface = TriMesh::new(verts, mesh.triangles.clone()).map_err(|e| {
        Error::Internal(format!(
            "the part's surface cannot be indexed for distances: {e}"
        ))
    })?;
    // Every island's samples (ball centres), per layer.
    let per_layer: Vec<Vec<Vec<Sample>>> = layers
        .layers
        .par_iter()
        .map(|l| {
            l.islands
                .iter()
                .map(|isl| island_samples(isl, l.slice_z_mm, &surface))
                .collect()
        })
        .collect();
    let r_max = per_layer
        .iter()
        .flatten()
        .flatten()
        .map(|s| s.r)
        .fold(0.0, f64::max);
    let z_of: Vec<f64> = layers.layers.iter().map(|l| l.slice_z_mm).collect();
    tp.layers.par_iter_mut().for_each(|lp| {
        let Some(own) = per_layer.get(lp.index) else {
            return;
        };
        let z = z_of[lp.index];
        // Ball centres that can reach this layer, largest first.
        let mut centres: Vec<Sample> = per_layer
            .iter()
            .zip(&z_of)
            .filter(|(_, zc)| (*zc - z).abs() <= r_max)
            .flat_map(|(l, _)| l.iter().flatten().copied())
            .collect();
        if centres.len() > CENTRES_MAX {
            let step = centres.len().div_ceil(CENTRES_MAX);
            centres = centres.into_iter().step_by(step).collect();
        }
        centres.sort_by(|a, b| b.r.total_cmp(&a.r));
        for (plan, samples) in lp.islands.iter_mut().zip(own) {
            if plan.hollow.is_some() || samples.is_empty() {
                continue;
            }
            let mut sum = 0.0;
            for s in samples {
                let mut best = s.r;
                for c in &centres {
                    if c.r <= best {
                        break;
                    }
                    let d2 = (0..3).map(|k| (c.p[k] - s.p[k]).powi(2)).sum::<f64>();
                    if d2 <= c.r * c.r {
                        best = c.r;
                        break;
                    }
                }
                sum += best;
            }
            plan.slab_thickness_mm = Some(sum / samples.len() as f64);
        }
    });
    Ok(())
}
