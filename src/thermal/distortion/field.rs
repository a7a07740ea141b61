//! The displacement field of a print's sintering, as four unit responses.
//!
//! A brick of infill weight ρ takes the strain `e = e_h + ρ·(e_s − e_h)` per direction (LD in
//! the layer plane, PD along the build axis), `e_h`/`e_s` the hollow/solid structures' total
//! engineering strains. The problem is linear, and a uniform strain is taken up stress-free by
//! the affine field `u = e·(x − c)` whatever the stiffness, so
//! `u = e_hLD·A_LD + e_hPD·A_PD + (e_sLD − e_hLD)·φ_LD + (e_sPD − e_hPD)·φ_PD`, with `A` affine
//! and `φ` the solved response to the eigenstrain `ρ·ε*` (two solves, whatever the program or
//! calibration). The displacement per unit strain of each of the four calibration numbers,
//! `U_hLD = A_LD − φ_LD`, `U_hPD = A_PD − φ_PD`, `U_sLD = φ_LD`, `U_sPD = φ_PD`, is what the
//! uncertainty propagation needs.

use super::grid::Grid;
use super::hex8::CORNERS;
use super::solve::{Operator, SolveStats, remove_rigid};
use crate::error::{Error, Result};
use crate::geometry::Vec3;

/// Index of each calibration number in the strain vectors: hollow LD, hollow PD, solid LD,
/// solid PD.
pub const HOLLOW_LD: usize = 0;
pub const HOLLOW_PD: usize = 1;
pub const SOLID_LD: usize = 2;
pub const SOLID_PD: usize = 3;

/// A warm start: the two responses at a bed-frame point (see [`StrainField::solve`]).
pub type WarmStart<'a> = dyn Fn(Vec3) -> Option<[Vec3; 2]> + Sync + 'a;

/// The solved field of one print.
pub struct StrainField {
    pub grid: Grid,
    op: Operator,
    /// Nodal responses to `ρ·ε*` in the layer plane and along the build axis, rigid motion
    /// removed.
    phi: [Vec<f64>; 2],
    /// Centre of the affine parts (the material's centroid), bed frame, mm.
    pub centre: [f64; 3],
    pub stats: [SolveStats; 2],
}

impl StrainField {
    /// Solves the two responses of `grid` (Poisson's ratio `nu`), from `warm` where given: the
    /// responses (layer plane, build axis) at a bed-frame node position, from a similar print's
    /// field (a compensated print solved after its nominal, a pre-distortion round after the
    /// previous one); `None` for a node it does not cover.
    pub fn solve(grid: Grid, nu: f64, warm: Option<&WarmStart>) -> Result<StrainField> {
        let op = Operator::new(&grid, nu)?;
        let centre = material_centroid(&grid);
        let rho_bar = op.mean_rho();
        // Initial guess: the affine response to the mean infill weight (exact where ρ is
        // uniform: a part of one structure converges at once).
        let guess = |dir: usize| {
            let mut u = vec![0.0; op.dofs];
            for k in 0..=grid.n[2] {
                for j in 0..=grid.n[1] {
                    for i in 0..=grid.n[0] {
                        let d = op.node_dof[grid.node(i, j, k)];
                        if d == u32::MAX {
                            continue;
                        }
                        let p = grid.node_position(i, j, k);
                        let d = d as usize;
                        if let Some(v) = warm.and_then(|w| w(Vec3::from(p))) {
                            u[d..d + 3].copy_from_slice(v[dir].as_slice());
                        } else if dir == 0 {
                            u[d] = rho_bar * (p[0] - centre[0]);
                            u[d + 1] = rho_bar * (p[1] - centre[1]);
                        } else {
                            u[d + 2] = rho_bar * (p[2] - centre[2]);
                        }
                    }
                }
            }
            u
        };
        let run = |dir: usize| -> Result<(Vec<f64>, SolveStats)> {
            let f = op.infill_load(dir);
            let mut u = guess(dir);
            let st = op.solve(&f, &mut u)?;
            remove_rigid(&grid, &op, centre, &mut u);
            Ok((u, st))
        };
        let (a, b) = rayon::join(|| run(0), || run(1));
        let ((phi_ld, st_ld), (phi_pd, st_pd)) = (a?, b?);
        Ok(StrainField {
            grid,
            op,
            phi: [phi_ld, phi_pd],
            centre,
            stats: [st_ld, st_pd],
        })
    }

    /// Degrees of freedom of the solve.
    pub fn dofs(&self) -> usize {
        self.op.dofs
    }

    /// Displacement per unit of each calibration strain at bed-frame point `p`, mm (index
    /// [`HOLLOW_LD`] …). Points in a brick outside the field use the nearest active brick's
    /// trilinear field (extrapolated a fraction of a cell).
    pub fn unit_responses(&self, p: Vec3) -> Result<[Vec3; 4]> {
        let g = &self.grid;
        let (idx, _) = g.locate([p.x, p.y, p.z]);
        let brick = self.nearest_active(idx).ok_or_else(|| {
            Error::input(
                format!("point ({:.3}, {:.3}, {:.3}) mm", p.x, p.y, p.z),
                "lies outside the print's strain field: the mesh and the print do not overlap",
                "give the G-code sliced from this part (or let aggfab slice it)",
            )
        })?;
        let [i, j, k] = brick;
        let lo = g.node_position(i, j, k);
        let hz = g.z_mm[k + 1] - g.z_mm[k];
        let loc = [
            2.0 * (p.x - lo[0]) / g.h_mm[0] - 1.0,
            2.0 * (p.y - lo[1]) / g.h_mm[1] - 1.0,
            2.0 * (p.z - lo[2]) / hz - 1.0,
        ];
        let mut phi = [Vec3::zeros(); 2];
        for c in CORNERS.iter() {
            let n = (1.0 + c[0] * loc[0]) * (1.0 + c[1] * loc[1]) * (1.0 + c[2] * loc[2]) / 8.0;
            let nid = g.node(
                i + (c[0] > 0.0) as usize,
                j + (c[1] > 0.0) as usize,
                k + (c[2] > 0.0) as usize,
            );
            let d = self.op.node_dof[nid] as usize;
            for (dir, field) in self.phi.iter().enumerate() {
                phi[dir] += Vec3::new(field[d], field[d + 1], field[d + 2]) * n;
            }
        }
        let c = self.centre;
        let a_ld = Vec3::new(p.x - c[0], p.y - c[1], 0.0);
        let a_pd = Vec3::new(0.0, 0.0, p.z - c[2]);
        Ok([a_ld - phi[0], a_pd - phi[1], phi[0], phi[1]])
    }

    /// The two solved responses `φ_LD`, `φ_PD` at bed-frame point `p`, `None` outside the field.
    pub fn responses(&self, p: Vec3) -> Option<[Vec3; 2]> {
        let u = self.unit_responses(p).ok()?;
        Some([u[SOLID_LD], u[SOLID_PD]])
    }

    /// Displacement at `p` for the calibration strains `e` (engineering, negative = shrinks,
    /// indexed like [`HOLLOW_LD`]).
    pub fn displacement(&self, p: Vec3, e: &[f64; 4]) -> Result<Vec3> {
        let u = self.unit_responses(p)?;
        Ok(u[0] * e[0] + u[1] * e[1] + u[2] * e[2] + u[3] * e[3])
    }

    fn active(&self, i: usize, j: usize, k: usize) -> bool {
        self.grid.weight[self.grid.brick(i, j, k)] > 0.0
    }

    /// The active brick nearest to `idx` (itself if active), searching up to two bricks away.
    fn nearest_active(&self, idx: [usize; 3]) -> Option<[usize; 3]> {
        if self.active(idx[0], idx[1], idx[2]) {
            return Some(idx);
        }
        let n = self.grid.n;
        let mut best: Option<(i64, [usize; 3])> = None;
        for r in 1..=2i64 {
            for dk in -r..=r {
                for dj in -r..=r {
                    for di in -r..=r {
                        let q = [idx[0] as i64 + di, idx[1] as i64 + dj, idx[2] as i64 + dk];
                        if q.iter().zip(&n).any(|(v, m)| *v < 0 || *v >= *m as i64) {
                            continue;
                        }
                        let q = [q[0] as usize, q[1] as usize, q[2] as usize];
                        let d2 = di * di + dj * dj + dk * dk;
                        if self.active(q[0], q[1], q[2]) && best.is_none_or(|(b, _)| d2 < b) {
                            best = Some((d2, q));
                        }
                    }
                }
            }
            if best.is_some() {
                break;
            }
        }
        best.map(|(_, q)| q)
    }
}

/// Weighted centroid of the material bricks, bed frame.
fn material_centroid(g: &Grid) -> [f64; 3] {
    let mut s = [0.0; 3];
    let mut w = 0.0;
    for k in 0..g.n[2] {
        let zc = 0.5 * (g.z_mm[k] + g.z_mm[k + 1]);
        let hz = g.z_mm[k + 1] - g.z_mm[k];
        for j in 0..g.n[1] {
            for i in 0..g.n[0] {
                let b = g.brick(i, j, k);
                if !g.material[b] {
                    continue;
                }
                let v = g.weight[b] * hz;
                s[0] += v * (g.origin_mm[0] + (i as f64 + 0.5) * g.h_mm[0]);
                s[1] += v * (g.origin_mm[1] + (j as f64 + 0.5) * g.h_mm[1]);
                s[2] += v * zc;
                w += v;
            }
        }
    }
    if w > 0.0 {
        [s[0] / w, s[1] / w, s[2] / w]
    } else {
        [0.0; 3]
    }
}
