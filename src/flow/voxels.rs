//! The solid/fluid field of a section on a uniform grid, straight from the capsules' signed
//! distance (no mesh): a cell is solid where its centre is inside a capsule (or on its surface).
//!
//! The grid holds the section plus a one-cell wall around it (the container's cylinder, or the
//! box's four side faces) and, along z, free-fluid buffers below (inlet) and above (outlet) the
//! sample, as the study placed its 120 mm section in a 150 mm cylinder (SPEC §4b).

use super::bed::Bed;
use super::lbm::LatticeGeometry;
use super::lbm::lattice::{C, Q};
use super::section::Section;
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::Serialize;

/// Cell states.
pub const FLUID: u8 = 0;
/// Inside an aggregate.
pub const PARTICLE: u8 = 1;
/// Outside the container (or the box): a wall.
pub const WALL: u8 = 2;

/// Most cells a grid may have (the fluid-node table addresses cells with 32 bits).
pub const MAX_CELLS: usize = 2_000_000_000;

/// A voxelised section.
///
/// Invariants: `state.len() == nx·ny·nz`, cell (x, y, z) at `(z·ny + y)·nx + x`, its centre at
/// `origin_m + (i + ½)·dx_m`; planes `sample_z[0]..sample_z[1]` hold the section, the
/// `buffer_cells` planes on either side are free fluid inside the walls; every plane has the
/// same `open_cells` non-wall cells.
#[derive(Clone, Debug, Serialize)]
pub struct Voxels {
    pub dx_m: f64,
    pub dims: [usize; 3],
    pub origin_m: [f64; 3],
    #[serde(skip)]
    pub state: Vec<u8>,
    pub sample_z: [usize; 2],
    pub buffer_cells: usize,
    pub open_cells: usize,
    /// The section as voxelised: its height (and a box's sides) rounded to whole cells.
    pub section: Section,
}

impl Voxels {
    pub fn index(&self, x: usize, y: usize, z: usize) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// Centre of cell (x, y, z), m.
    pub fn centre(&self, x: usize, y: usize, z: usize) -> [f64; 3] {
        [x, y, z]
            .map(|v| v as f64 + 0.5)
            .iter()
            .enumerate()
            .fold([0.0; 3], |mut c, (a, v)| {
                c[a] = self.origin_m[a] + v * self.dx_m;
                c
            })
    }

    /// Fluid share of each plane's non-wall cells (buffers included: 1).
    pub fn plane_porosities(&self) -> Vec<f64> {
        let plane = self.dims[0] * self.dims[1];
        self.state
            .chunks(plane)
            .map(|p| p.iter().filter(|s| **s == FLUID).count() as f64 / self.open_cells as f64)
            .collect()
    }

    /// Cells of the sample (its planes, walls excluded), and how many of them are fluid.
    pub fn sample_counts(&self) -> (usize, usize) {
        let plane = self.dims[0] * self.dims[1];
        let cells = &self.state[self.sample_z[0] * plane..self.sample_z[1] * plane];
        let fluid = cells.iter().filter(|s| **s == FLUID).count();
        let open = self.open_cells * (self.sample_z[1] - self.sample_z[0]);
        (open, fluid)
    }

    /// Porosity of the voxels: fluid over non-wall cells of the sample.
    pub fn porosity(&self) -> f64 {
        let (open, fluid) = self.sample_counts();
        fluid as f64 / open as f64
    }

    /// Fluid cells connected to the inlet or outlet face through D3Q19 links: the pore space
    /// that can carry flow. Returns the mask and the number of fluid cells left out.
    pub fn connected_fluid(&self) -> (Vec<bool>, usize) {
        let [nx, ny, nz] = self.dims;
        let mut seen = vec![false; self.state.len()];
        let mut stack: Vec<u32> = Vec::new();
        for z in [0, nz - 1] {
            for c in z * nx * ny..(z + 1) * nx * ny {
                if self.state[c] == FLUID && !seen[c] {
                    seen[c] = true;
                    stack.push(c as u32);
                }
            }
        }
        while let Some(c) = stack.pop() {
            let c = c as usize;
            let (x, y, z) = (
                (c % nx) as i64,
                ((c / nx) % ny) as i64,
                (c / (nx * ny)) as i64,
            );
            for d in C.iter().take(Q).skip(1) {
                let (a, b, e) = (x + d[0] as i64, y + d[1] as i64, z + d[2] as i64);
                if a < 0 || b < 0 || e < 0 || a >= nx as i64 || b >= ny as i64 || e >= nz as i64 {
                    continue;
                }
                let m = self.index(a as usize, b as usize, e as usize);
                if self.state[m] == FLUID && !seen[m] {
                    seen[m] = true;
                    stack.push(m as u32);
                }
            }
        }
        let total = self.state.iter().filter(|s| **s == FLUID).count();
        let kept = seen.iter().filter(|s| **s).count();
        (seen, total - kept)
    }

    /// The lattice the solver runs on: the connected fluid, open at both z faces.
    pub fn lattice(&self, fluid: Vec<bool>, periodic_z: bool) -> LatticeGeometry {
        LatticeGeometry {
            dims: self.dims,
            fluid,
            periodic: [false, false, periodic_z],
        }
    }
}

/// Voxelises `section` of `bed` at spacing `dx_m` with `buffer_m` of free fluid at each end.
/// `dx_flag` names the flag that set dx, for the error messages.
pub fn voxelise(
    bed: &Bed,
    section: &Section,
    dx_m: f64,
    buffer_m: f64,
    dx_flag: &str,
) -> Result<Voxels> {
    crate::error::require_positive(dx_flag, dx_m * 1e3, "mm")?;
    if !(buffer_m.is_finite() && buffer_m >= 0.0) {
        return Err(Error::input(
            "--buffer-mm",
            format!("{} mm is not a length ≥ 0", buffer_m * 1e3),
            "give a buffer length in mm, e.g. 5",
        ));
    }
    if dx_m > bed.dp_min_m {
        return Err(Error::input(
            dx_flag,
            format!(
                "the cell size {:.3} mm is larger than the smallest capsule diameter {:.3} mm: the capsules would fall between cell centres",
                dx_m * 1e3,
                bed.dp_min_m * 1e3
            ),
            format!(
                "give a cell size of at most {:.3} mm (at least 4 cells per diameter: {:.3} mm)",
                bed.dp_min_m * 1e3,
                bed.dp_min_m * 250.0
            ),
        ));
    }
    let cells_of = |len: f64| ((len / dx_m).round() as usize).max(1);
    let mut sec = *section;
    let (nx, ny, ox, oy) = match section.box_xy_m {
        None => {
            let n = (2.0 * section.radius_m / dx_m).ceil() as usize + 2;
            (n, n, -(n as f64) * dx_m / 2.0, -(n as f64) * dx_m / 2.0)
        }
        Some([x0, x1, y0, y1]) => {
            let (cx, cy) = (cells_of(x1 - x0), cells_of(y1 - y0));
            sec.box_xy_m = Some([x0, x0 + cx as f64 * dx_m, y0, y0 + cy as f64 * dx_m]);
            (cx + 2, cy + 2, x0 - dx_m, y0 - dx_m)
        }
    };
    let ns = cells_of(section.height_m());
    sec.z_hi_m = sec.z_lo_m + ns as f64 * dx_m;
    let nb = (buffer_m / dx_m).ceil() as usize;
    let nz = ns + 2 * nb;
    let cells = nx as u128 * ny as u128 * nz as u128;
    if cells > MAX_CELLS as u128 {
        return Err(Error::input(
            dx_flag,
            format!(
                "{cells} cells at {:.3} mm exceed the {MAX_CELLS} a grid may have",
                dx_m * 1e3
            ),
            "coarsen the cell size, cut a smaller section, or write a --palabos-deck for MPI",
        ));
    }
    let origin = [ox, oy, sec.z_lo_m - nb as f64 * dx_m];
    let plane = nx * ny;
    // The wall pattern of one plane.
    let mut wall_plane = vec![FLUID; plane];
    for y in 0..ny {
        for x in 0..nx {
            let (cx, cy) = (ox + (x as f64 + 0.5) * dx_m, oy + (y as f64 + 0.5) * dx_m);
            let inside = match sec.box_xy_m {
                None => cx * cx + cy * cy < sec.radius_m * sec.radius_m,
                Some(_) => x > 0 && y > 0 && x + 1 < nx && y + 1 < ny,
            };
            if !inside {
                wall_plane[y * nx + x] = WALL;
            }
        }
    }
    let open_cells = wall_plane.iter().filter(|s| **s == FLUID).count();
    // Capsules by sample plane: the planes whose cell centres their z-extent covers.
    let z_centre = |k: usize| origin[2] + (k as f64 + 0.5) * dx_m;
    let mut by_plane: Vec<Vec<u32>> = vec![Vec::new(); nz];
    for (i, c) in bed.capsules.iter().enumerate() {
        let (lo, hi) = c.aabb();
        let k0 = (((lo[2] - origin[2]) / dx_m - 0.5).ceil().max(nb as f64)) as usize;
        let k1f = ((hi[2] - origin[2]) / dx_m - 0.5).floor();
        if k1f < nb as f64 {
            continue;
        }
        let k1 = (k1f as usize).min(nb + ns - 1);
        for list in by_plane.iter_mut().take(k1 + 1).skip(k0) {
            list.push(i as u32);
        }
    }
    let mut state = vec![FLUID; plane * nz];
    state
        .par_chunks_mut(plane)
        .enumerate()
        .for_each(|(k, cells)| {
            cells.copy_from_slice(&wall_plane);
            let zc = z_centre(k);
            for &ci in &by_plane[k] {
                let c = &bed.capsules[ci as usize];
                let (lo, hi) = c.aabb();
                // Cells whose centre lies within the capsule's bounding box.
                let first = |v: f64, o: f64| ((v - o) / dx_m - 0.5).ceil().max(0.0) as i64;
                let last = |v: f64, o: f64, n: usize| {
                    ((v - o) / dx_m - 0.5).floor().min(n as f64 - 1.0) as i64
                };
                let (x0, x1) = (first(lo[0], ox), last(hi[0], ox, nx));
                let (y0, y1) = (first(lo[1], oy), last(hi[1], oy, ny));
                if x1 < x0 || y1 < y0 {
                    continue;
                }
                let (x0, y0) = (x0 as usize, y0 as usize);
                for y in y0..=y1 as usize {
                    let cy = oy + (y as f64 + 0.5) * dx_m;
                    for x in x0..=x1 as usize {
                        let s = &mut cells[y * nx + x];
                        if *s == FLUID && c.contains([ox + (x as f64 + 0.5) * dx_m, cy, zc]) {
                            *s = PARTICLE;
                        }
                    }
                }
            }
        });
    Ok(Voxels {
        dx_m,
        dims: [nx, ny, nz],
        origin_m: origin,
        state,
        sample_z: [nb, nb + ns],
        buffer_cells: nb,
        open_cells,
        section: sec,
    })
}
