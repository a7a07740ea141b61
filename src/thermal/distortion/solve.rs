//! The grid's elasticity problem with an eigenstrain, `K u = f`, solved without assembling K:
//! brick by brick matrix-vector products inside a preconditioned conjugate-gradient loop
//! (nodal 3 × 3 block-Jacobi preconditioner).
//!
//! The part is free (it sinters on a bed it does not stick to), so K has the six rigid modes in
//! its null space; the eigenstrain load is self-equilibrated, the system consistent, and CG
//! converges to one solution; the rigid part is removed afterwards ([`remove_rigid`]).

use super::grid::Grid;
use super::hex8::{Brick, CORNERS};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};

/// Relative residual `|K u − f| / |f|` at which CG stops.
pub const CG_RTOL: f64 = 1e-7;
/// CG iterations allowed per degree of freedom... capped (see [`Operator::solve`]).
pub const CG_MAX_ITERATIONS: usize = 20_000;
fn rtol() -> f64 {
    std::env::var("AGG_RTOL")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(CG_RTOL)
}

/// One active brick: its nodes' DOF bases, weight, brick type.
#[derive(Clone, Copy, Debug)]
struct Element {
    dof: [u32; 8],
    weight: f64,
    rho: f64,
    brick: u16,
}

/// The assembled-free operator of a grid.
pub struct Operator {
    elements: Vec<Element>,
    bricks: Vec<Brick>,
    /// Each brick type's stiffness, row-major, for the hot loop.
    flat_k: Vec<[f64; 576]>,
    /// DOF base (3 per node) of each grid node, `u32::MAX` where no brick is active.
    pub node_dof: Vec<u32>,
    pub dofs: usize,
    /// Inverse nodal 3 × 3 diagonal blocks of K.
    block_inv: Vec<Matrix3<f64>>,
}

/// What a solve took.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct SolveStats {
    pub iterations: usize,
    pub relative_residual: f64,
}

impl Operator {
    /// The operator of `g` with Poisson's ratio `nu`.
    pub fn new(g: &Grid, nu: f64) -> Result<Operator> {
        let mut node_dof = vec![u32::MAX; g.nodes()];
        let mut dofs = 0usize;
        let mut elements = Vec::new();
        let mut bricks: Vec<Brick> = Vec::new();
        let mut heights: Vec<f64> = Vec::new();
        for k in 0..g.n[2] {
            let hz = g.z_mm[k + 1] - g.z_mm[k];
            let bid = match heights.iter().position(|&h| (h - hz).abs() < 1e-9) {
                Some(b) => b,
                None => {
                    heights.push(hz);
                    bricks.push(Brick::new([g.h_mm[0], g.h_mm[1], hz], nu));
                    bricks.len() - 1
                }
            };
            for j in 0..g.n[1] {
                for i in 0..g.n[0] {
                    let b = g.brick(i, j, k);
                    if g.weight[b] <= 0.0 {
                        continue;
                    }
                    let mut dof = [0u32; 8];
                    for (a, c) in CORNERS.iter().enumerate() {
                        let nid = g.node(
                            i + (c[0] > 0.0) as usize,
                            j + (c[1] > 0.0) as usize,
                            k + (c[2] > 0.0) as usize,
                        );
                        if node_dof[nid] == u32::MAX {
                            node_dof[nid] = (3 * dofs) as u32;
                            dofs += 1;
                        }
                        dof[a] = node_dof[nid];
                    }
                    elements.push(Element {
                        dof,
                        weight: g.weight[b],
                        rho: g.rho[b],
                        brick: bid as u16,
                    });
                }
            }
        }
        if elements.is_empty() {
            return Err(Error::input(
                "print regions",
                "no brick of the strain field holds material",
                "slice a part that prints at least one bead",
            ));
        }
        let mut blocks = vec![Matrix3::<f64>::zeros(); dofs];
        for e in &elements {
            let k = &bricks[e.brick as usize].k;
            for a in 0..8 {
                let n = e.dof[a] as usize / 3;
                for r in 0..3 {
                    for c in 0..3 {
                        blocks[n][(r, c)] += e.weight * k[(3 * a + r, 3 * a + c)];
                    }
                }
            }
        }
        let flat_k = bricks
            .iter()
            .map(|b| {
                let mut f = [0.0; 576];
                for r in 0..24 {
                    for c in 0..24 {
                        f[24 * r + c] = b.k[(r, c)];
                    }
                }
                f
            })
            .collect();
        let block_inv = blocks
            .iter()
            .map(|m| m.try_inverse().unwrap_or_else(Matrix3::identity))
            .collect();
        Ok(Operator {
            elements,
            bricks,
            flat_k,
            node_dof,
            dofs: 3 * dofs,
            block_inv,
        })
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        let mut ue = [0.0f64; 24];
        for e in &self.elements {
            for a in 0..8 {
                let d = e.dof[a] as usize;
                ue[3 * a..3 * a + 3].copy_from_slice(&x[d..d + 3]);
            }
            let k = &self.flat_k[e.brick as usize];
            for a in 0..8 {
                let d = e.dof[a] as usize;
                for c in 0..3 {
                    let row = &k[24 * (3 * a + c)..24 * (3 * a + c) + 24];
                    let mut acc = 0.0;
                    for (kv, uv) in row.iter().zip(&ue) {
                        acc += kv * uv;
                    }
                    y[d + c] += e.weight * acc;
                }
            }
        }
    }

    /// The load of the eigenstrain `ρ·ε*` of every brick, `dir` 0 for the layer plane (1, 1, 0),
    /// 1 for the build axis (0, 0, 1).
    pub fn infill_load(&self, dir: usize) -> Vec<f64> {
        let mut f = vec![0.0; self.dofs];
        for e in &self.elements {
            let col = self.bricks[e.brick as usize].load.column(dir);
            let s = e.weight * e.rho;
            for a in 0..8 {
                let d = e.dof[a] as usize;
                for c in 0..3 {
                    f[d + c] += s * col[3 * a + c];
                }
            }
        }
        f
    }

    /// Volume-weighted mean infill weight of the bricks (the uniform part of the infill load).
    pub fn mean_rho(&self) -> f64 {
        let (mut s, mut w) = (0.0, 0.0);
        for e in &self.elements {
            s += e.weight * e.rho;
            w += e.weight;
        }
        if w > 0.0 { s / w } else { 0.0 }
    }

    /// Solves `K u = f` by block-Jacobi PCG from `u` (the initial guess, overwritten).
    pub fn solve(&self, f: &[f64], u: &mut [f64]) -> Result<SolveStats> {
        let n = self.dofs;
        let fnorm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
        if fnorm == 0.0 {
            return Ok(SolveStats::default());
        }
        let mut r = vec![0.0; n];
        self.apply(u, &mut r);
        for i in 0..n {
            r[i] = f[i] - r[i];
        }
        let precond = |r: &[f64], z: &mut [f64]| {
            for (b, m) in self.block_inv.iter().enumerate() {
                let v = m * Vector3::new(r[3 * b], r[3 * b + 1], r[3 * b + 2]);
                z[3 * b] = v.x;
                z[3 * b + 1] = v.y;
                z[3 * b + 2] = v.z;
            }
        };
        let mut z = vec![0.0; n];
        precond(&r, &mut z);
        let mut p = z.clone();
        let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let mut q = vec![0.0; n];
        let max_it = CG_MAX_ITERATIONS.min(10 * n + 100);
        for it in 0..max_it {
            let rnorm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if rnorm <= rtol() * fnorm {
                return Ok(SolveStats {
                    iterations: it,
                    relative_residual: rnorm / fnorm,
                });
            }
            self.apply(&p, &mut q);
            let pq: f64 = p.iter().zip(&q).map(|(a, b)| a * b).sum();
            if !(pq > 0.0) {
                break;
            }
            let alpha = rz / pq;
            for i in 0..n {
                u[i] += alpha * p[i];
                r[i] -= alpha * q[i];
            }
            precond(&r, &mut z);
            let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            let beta = rz_new / rz;
            rz = rz_new;
            for i in 0..n {
                p[i] = z[i] + beta * p[i];
            }
        }
        let rnorm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if rnorm <= 1e3 * CG_RTOL * fnorm {
            // Stagnated near the goal (round-off in the null space): accept, it is reported.
            return Ok(SolveStats {
                iterations: max_it,
                relative_residual: rnorm / fnorm,
            });
        }
        Err(Error::numerical(
            "strain-field solve",
            format!(
                "conjugate gradients stopped at relative residual {:.2e} after {max_it} iterations",
                rnorm / fnorm
            ),
            "use a coarser strain-field cell (a lower --fidelity); report the part if it persists",
        ))
    }
}

/// Removes the rigid motion (mean translation and rotation about `centre`, least squares over
/// the nodes) from the nodal field `u` of `g`.
pub fn remove_rigid(g: &Grid, op: &Operator, centre: [f64; 3], u: &mut [f64]) {
    let mut pts = Vec::new();
    for k in 0..=g.n[2] {
        for j in 0..=g.n[1] {
            for i in 0..=g.n[0] {
                let d = op.node_dof[g.node(i, j, k)];
                if d != u32::MAX {
                    let p = g.node_position(i, j, k);
                    pts.push((
                        d as usize,
                        Vector3::new(p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]),
                    ));
                }
            }
        }
    }
    if pts.is_empty() {
        return;
    }
    let n = pts.len() as f64;
    let mut t = Vector3::zeros();
    let mut c = Vector3::zeros();
    for (d, x) in &pts {
        t += Vector3::new(u[*d], u[d + 1], u[d + 2]);
        c += x;
    }
    t /= n;
    c /= n;
    // u ≈ t + ω × (x − c): least squares for ω, A ω = b with A = Σ(|r|²I − r rᵀ), b = Σ r × u.
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (d, x) in &pts {
        let r = x - c;
        let v = Vector3::new(u[*d], u[d + 1], u[d + 2]) - t;
        a += Matrix3::identity() * r.norm_squared() - r * r.transpose();
        b += r.cross(&v);
    }
    let omega = a.try_inverse().map_or(Vector3::zeros(), |ai| ai * b);
    for (d, x) in &pts {
        let corr = t + omega.cross(&(x - c));
        u[*d] -= corr.x;
        u[d + 1] -= corr.y;
        u[d + 2] -= corr.z;
    }
}
