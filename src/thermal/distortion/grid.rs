//! The print as a voxel grid of bricks: one brick layer per print layer (so a brick never
//! straddles two layers' structures), `cell_mm` square in the layer plane, in the bed frame.
//!
//! Each brick samples its layer's regions on a 3 × 3 grid of points at its centre plane: the
//! share of samples inside material times the regions' printed share (perimeter beads + infill)
//! is its stiffness weight, and the share-weighted infill weight of those regions (0 contour
//! only, ρ for a grid at density ρ) is where its strain lies between the two calibration
//! structures. A finite-cell approximation: partly covered bricks at the surface count by
//! their covered part. Empty bricks next to material get a token weight ([`DILATION_WEIGHT`])
//! and the strain of their stiffest neighbour, so that every point of the part's surface lies
//! in a brick the field is defined on; they carry no load worth the name.

use crate::error::{Error, Result};
use crate::slicer::PrintRegions;

/// Sample points per brick edge in the layer plane.
pub const SUBSAMPLES: usize = 3;
/// Stiffness weight of the empty bricks around the part (relative to solid material).
pub const DILATION_WEIGHT: f64 = 1e-3;
/// Largest number of bricks a grid may have (memory and time guard).
pub const MAX_BRICKS: usize = 4_000_000;

/// The grid and what each brick holds.
///
/// Invariants: `z` strictly increasing with `n[2] + 1` planes; `weight`, `rho`, `material` have
/// `n[0]·n[1]·n[2]` entries (brick `i + n0·(j + n1·k)`); `weight ≥ 0` (0: outside the field),
/// `rho` in 0..=1.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Bed-frame position of node (0, 0), mm.
    pub origin_mm: [f64; 2],
    /// Brick size in the layer plane, mm.
    pub h_mm: [f64; 2],
    /// Node planes along the build axis (layer boundaries), mm.
    pub z_mm: Vec<f64>,
    /// Bricks per axis.
    pub n: [usize; 3],
    pub weight: Vec<f64>,
    pub rho: Vec<f64>,
    /// Whether the brick holds printed material (false for the dilation shell).
    pub material: Vec<bool>,
}

impl Grid {
    pub fn brick(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }

    pub fn node(&self, i: usize, j: usize, k: usize) -> usize {
        i + (self.n[0] + 1) * (j + (self.n[1] + 1) * k)
    }

    pub fn nodes(&self) -> usize {
        (self.n[0] + 1) * (self.n[1] + 1) * (self.n[2] + 1)
    }

    /// Bed-frame position of node (i, j, k).
    pub fn node_position(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [
            self.origin_mm[0] + i as f64 * self.h_mm[0],
            self.origin_mm[1] + j as f64 * self.h_mm[1],
            self.z_mm[k],
        ]
    }

    /// The brick containing `p` (clamped to the grid) and `p`'s local coordinates in it, in
    /// [−1, 1]³ inside.
    pub fn locate(&self, p: [f64; 3]) -> ([usize; 3], [f64; 3]) {
        let mut idx = [0usize; 3];
        let mut loc = [0.0; 3];
        for a in 0..2 {
            let t = (p[a] - self.origin_mm[a]) / self.h_mm[a];
            let i = (t.floor().max(0.0) as usize).min(self.n[a] - 1);
            idx[a] = i;
            loc[a] = 2.0 * (t - i as f64) - 1.0;
        }
        let k = self.z_mm.partition_point(|&z| z <= p[2]).saturating_sub(1);
        let k = k.min(self.n[2] - 1);
        idx[2] = k;
        loc[2] = 2.0 * (p[2] - self.z_mm[k]) / (self.z_mm[k + 1] - self.z_mm[k]) - 1.0;
        (idx, loc)
    }

    /// Builds the grid of `regions` with bricks of `cell_mm` in the layer plane.
    pub fn from_regions(regions: &PrintRegions, cell_mm: f64) -> Result<Grid> {
        if !(cell_mm.is_finite() && cell_mm > 0.0) {
            return Err(Error::input(
                "strain-field cell",
                format!("{cell_mm} mm is not a positive size"),
                "use a cell of 0.25–1 mm (the fidelity presets' values)",
            ));
        }
        let (lo, hi) = regions.bounds_mm().ok_or_else(|| {
            Error::input(
                "print regions",
                "the print has no printed region (nothing extruded)",
                "slice a part that prints at least one bead",
            )
        })?;
        let nx = ((hi[0] - lo[0]) / cell_mm).ceil().max(1.0) as usize + 2;
        let ny = ((hi[1] - lo[1]) / cell_mm).ceil().max(1.0) as usize + 2;
        let origin = [lo[0] - cell_mm, lo[1] - cell_mm];
        // Layer boundaries; a layer without regions between two with becomes an empty brick
        // layer, so z stays continuous.
        let mut z = vec![regions.layers[0].z_bottom_mm];
        let mut layer_of = Vec::new();
        for (li, l) in regions.layers.iter().enumerate() {
            let last = *z.last().unwrap_or(&l.z_bottom_mm);
            if l.z_bottom_mm > last + 1e-6 {
                z.push(l.z_bottom_mm);
                layer_of.push(None);
            }
            if !(l.z_top_mm > *z.last().unwrap_or(&f64::NEG_INFINITY)) {
                return Err(Error::input(
                    format!("print regions, layer {}", l.index),
                    format!(
                        "layer tops are not increasing ({} mm after {} mm)",
                        l.z_top_mm,
                        z.last().copied().unwrap_or(0.0)
                    ),
                    "re-slice the part with `aggfab slice`",
                ));
            }
            z.push(l.z_top_mm);
            layer_of.push(Some(li));
        }
        let nz = z.len() - 1;
        let total = nx.saturating_mul(ny).saturating_mul(nz);
        if total > MAX_BRICKS {
            return Err(Error::input(
                "strain-field cell",
                format!(
                    "{cell_mm} mm cells give {total} bricks for this part (limit {MAX_BRICKS})"
                ),
                "use a coarser cell (a lower --fidelity)",
            ));
        }
        let mut g = Grid {
            origin_mm: origin,
            h_mm: [cell_mm, cell_mm],
            z_mm: z,
            n: [nx, ny, nz],
            weight: vec![0.0; total],
            rho: vec![0.0; total],
            material: vec![false; total],
        };
        let per_brick = (SUBSAMPLES * SUBSAMPLES) as f64;
        for (k, li) in layer_of.iter().enumerate() {
            let Some(li) = li else { continue };
            let mut share = vec![0.0; nx * ny];
            let mut rho = vec![0.0; nx * ny];
            for r in &regions.layers[*li].regions {
                let (mut rlo, mut rhi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for p in &r.outline.contour {
                    for a in 0..2 {
                        rlo[a] = rlo[a].min(p[a]);
                        rhi[a] = rhi[a].max(p[a]);
                    }
                }
                let span = |a: usize| {
                    let i0 = ((rlo[a] - origin[a]) / cell_mm).floor().max(0.0) as usize;
                    let i1 = (((rhi[a] - origin[a]) / cell_mm).ceil() as usize).min(g.n[a]);
                    i0..i1
                };
                let w = r.infill_weight();
                for j in span(1) {
                    for i in span(0) {
                        let mut inside = 0usize;
                        for sj in 0..SUBSAMPLES {
                            for si in 0..SUBSAMPLES {
                                let p = [
                                    origin[0]
                                        + (i as f64 + (si as f64 + 0.5) / SUBSAMPLES as f64)
                                            * cell_mm,
                                    origin[1]
                                        + (j as f64 + (sj as f64 + 0.5) / SUBSAMPLES as f64)
                                            * cell_mm,
                                ];
                                if r.outline.contains(p) {
                                    inside += 1;
                                }
                            }
                        }
                        if inside > 0 {
                            let s = r.solid_share * inside as f64 / per_brick;
                            share[i + nx * j] += s;
                            rho[i + nx * j] += s * w;
                        }
                    }
                }
            }
            for c in 0..nx * ny {
                if share[c] > 0.0 {
                    let b = c + nx * ny * k;
                    g.weight[b] = share[c];
                    g.rho[b] = (rho[c] / share[c]).clamp(0.0, 1.0);
                    g.material[b] = true;
                }
            }
        }
        g.dilate();
        Ok(g)
    }

    /// Gives the empty bricks that touch material (faces, edges, corners) the token weight and
    /// their stiffest neighbour's strain.
    fn dilate(&mut self) {
        let [nx, ny, nz] = self.n;
        let mut add = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let b = self.brick(i, j, k);
                    if self.material[b] {
                        continue;
                    }
                    let mut best: Option<(f64, f64)> = None;
                    for dk in -1i64..=1 {
                        for dj in -1i64..=1 {
                            for di in -1i64..=1 {
                                if std::env::var("AGG_SIX").is_ok()
                                    && di.abs() + dj.abs() + dk.abs() > 1
                                {
                                    continue;
                                }
                                let (ii, jj, kk) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
                                if ii < 0 || jj < 0 || kk < 0 {
                                    continue;
                                }
                                let (ii, jj, kk) = (ii as usize, jj as usize, kk as usize);
                                if ii >= nx || jj >= ny || kk >= nz {
                                    continue;
                                }
                                let nb = self.brick(ii, jj, kk);
                                if self.material[nb]
                                    && best.is_none_or(|(w, _)| self.weight[nb] > w)
                                {
                                    best = Some((self.weight[nb], self.rho[nb]));
                                }
                            }
                        }
                    }
                    if let Some((_, rho)) = best {
                        add.push((b, rho));
                    }
                }
            }
        }
        for (b, rho) in add {
            self.weight[b] = std::env::var("AGG_DIL")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(DILATION_WEIGHT);
            self.rho[b] = rho;
        }
    }

    /// Volume of printed material each structure holds, mm³: (hollow-like, infilled-like),
    /// split by the bricks' infill weight.
    pub fn material_volumes_mm3(&self) -> (f64, f64) {
        let mut v = (0.0, 0.0);
        for k in 0..self.n[2] {
            let hz = self.z_mm[k + 1] - self.z_mm[k];
            for j in 0..self.n[1] {
                for i in 0..self.n[0] {
                    let b = self.brick(i, j, k);
                    if self.material[b] {
                        let vol = self.weight[b] * self.h_mm[0] * self.h_mm[1] * hz;
                        v.0 += vol * (1.0 - self.rho[b]);
                        v.1 += vol * self.rho[b];
                    }
                }
            }
        }
        v
    }
}
