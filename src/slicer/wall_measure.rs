//! The wall thickness of infilled regions, measured in 3-D on the part: what the debinding
//! model's slab stands for.
//!
//! Binder leaves an infilled region through the part's surface, and in 3-D: a horizontal rod
//! vents up and down as well as sideways, which no in-plane measure of a layer's island sees.
//! Each infilled island is sampled on a grid at its layer's slice plane and every sample's
//! distance to the mesh surface is taken (parry's BVH point query); the island's wall is the
//! slab with the same mean diffusion distance, `L = 2·mean` (in a slab of thickness L vented at
//! one face the distance is uniform on [0, L]). A long square prism of side a gives a/3 (both
//! calibration-cuboid poses alike), a long rod of radius R gives 2R/3. Hollow islands keep
//! their perimeters' width (the cavity vents poorly, SPEC §3's hollow cuboid).

use super::slice::Layers;
use super::toolpath::Toolpaths;
use crate::error::{Error, Result};
use crate::geometry::Mesh;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::TriMesh;
use rayon::prelude::*;

/// Samples per island (at most; spacing at least [`MIN_SPACING_MM`]).
pub const SAMPLES_PER_ISLAND: f64 = 1500.0;
/// Finest sample spacing, mm.
pub const MIN_SPACING_MM: f64 = 0.05;

/// Sets `slab_thickness_mm` of every infilled island of `tp` from its 3-D distance to the
/// surface of `mesh` (the placed mesh `layers` were cut from).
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
        Error::Internal(format!("the part's surface cannot be indexed for distances: {e}"))
    })?;
    tp.layers.par_iter_mut().for_each(|lp| {
        let Some(layer) = layers.layers.get(lp.index) else {
            return;
        };
        for (plan, isl) in lp.islands.iter_mut().zip(&layer.islands) {
            if plan.hollow.is_some() {
                continue;
            }
            let area = isl.area_mm2();
            if !(area > 0.0) {
                continue;
            }
            let h = MIN_SPACING_MM.max((area / SAMPLES_PER_ISLAND).sqrt());
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for p in &isl.contour {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            // Whole cells across the island's box (midpoints of a grid that ends on its sides:
            // no boundary strip is left unsampled).
            let nx = ((hi[0] - lo[0]) / h).ceil().max(1.0) as usize;
            let ny = ((hi[1] - lo[1]) / h).ceil().max(1.0) as usize;
            let hx = (hi[0] - lo[0]) / nx as f64;
            let hy = (hi[1] - lo[1]) / ny as f64;
            let (mut sum, mut n) = (0.0, 0usize);
            for i in 0..nx {
                for j in 0..ny {
                    let p = [lo[0] + (i as f64 + 0.5) * hx, lo[1] + (j as f64 + 0.5) * hy];
                    if isl.contains(p) {
                        let q = PVec::new(p[0], p[1], layer.slice_z_mm);
                        sum += surface.distance_to_local_point(q, false);
                        n += 1;
                    }
                }
            }
            if n > 0 {
                plan.slab_thickness_mm = Some(2.0 * sum / n as f64);
            }
        }
    });
    Ok(())
}
