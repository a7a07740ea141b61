//! The porosity of a section from the capsules themselves (no grid): the yardstick for the
//! voxels' porosity, whose error is the voxelisation's and must shrink with the cell size.
//!
//! A body wholly inside the section counts its union volume (the geometry stage's quadrature,
//! carried by the packing). A body cut by the section's boundary counts the part inside, by the
//! divergence theorem with `F = (0, 0, z − c)`: `V(U ∩ {z < c}) = ∮ (z − c) n_z dA` over the
//! union's surface below `c` — the cut face `z = c` adds nothing (F = 0 there) and neither do
//! vertical cuts (the container wall, a box's sides: F·n = 0), so the same surface quadrature
//! as the body's volume gives the cut volume. A cut by `z = c` is second order (the integrand
//! vanishes on the cut line); a vertical cut switches the integrand off along a line across the
//! surface patches, which is first order in the patch size (r/8 at `Resolution::Fine`):
//! −2 % of the cut part for planes through a sphere's centre (tests/it/flow_voxels.rs). Only
//! bodies crossing the container wall or a box's sides see it. Overlaps between bodies (the
//! DEM's contacts, ≲ 1 % of a diameter) are counted twice; that bias is below 1e-3 of the
//! solid volume for the overlaps the DEM allows.

use super::bed::Bed;
use super::section::Section;
use crate::geometry::{Capsule, Resolution, Vec3};
use rayon::prelude::*;

/// The section's porosity `1 − V_solid / (A·H)` from the capsules.
pub fn porosity(bed: &Bed, s: &Section) -> f64 {
    let solid: f64 = bed
        .bodies
        .par_iter()
        .map(|b| {
            let inside_z = b.lo_m[2] >= s.z_lo_m && b.hi_m[2] <= s.z_hi_m;
            let outside_z = b.hi_m[2] <= s.z_lo_m || b.lo_m[2] >= s.z_hi_m;
            let corners_in = [
                (b.lo_m[0], b.lo_m[1]),
                (b.lo_m[0], b.hi_m[1]),
                (b.hi_m[0], b.lo_m[1]),
                (b.hi_m[0], b.hi_m[1]),
            ]
            .iter()
            .all(|(x, y)| s.inside_xy(*x, *y));
            // A body clear of a box's sides holds no part of the section: skip its surface
            // quadrature (two passes at `Fine` per body), which would only sum zeros. Without
            // this every body in the section's height range paid it, which made the geometry
            // of a small box in a tetrapod bed take most of the run (docs/flow.md).
            let outside_xy = s.box_xy_m.is_some_and(|[x0, x1, y0, y1]| {
                b.hi_m[0] <= x0 || b.lo_m[0] >= x1 || b.hi_m[1] <= y0 || b.lo_m[1] >= y1
            });
            if outside_z || outside_xy {
                return 0.0;
            }
            if inside_z && corners_in {
                return b.volume_m3;
            }
            let caps: Vec<Capsule> = bed.capsules[b.first as usize..(b.first + b.count) as usize]
                .iter()
                .map(|c| {
                    Capsule::new(
                        Vec3::from(c.a_m) * 1e3,
                        Vec3::from(c.b_m) * 1e3,
                        c.radius_m * 1e3,
                    )
                })
                .collect();
            let r_min = caps
                .iter()
                .map(|c| c.radius_mm)
                .fold(f64::INFINITY, f64::min);
            let quad = Resolution::Fine.quadrature(r_min);
            let below = |c_m: f64| {
                let c = c_m * 1e3;
                crate::geometry::metrics::surface_integral(&caps, quad, |p, n| {
                    if p.z < c && s.inside_xy(p.x * 1e-3, p.y * 1e-3) {
                        (p.z - c) * n.z
                    } else {
                        0.0
                    }
                }) * 1e-9
            };
            below(s.z_hi_m) - below(s.z_lo_m)
        })
        // Summed in body order, so the figure does not depend on the thread count.
        .collect::<Vec<f64>>()
        .iter()
        .sum();
    1.0 - solid / (s.area_m2() * s.height_m())
}
