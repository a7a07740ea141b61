//! The `paper` model: linear elasticity of the particle on a tetrahedral mesh.
//!
//! Elements: straight-sided 10-node quadratic tetrahedra (the default; linear strain in each
//! element, so bending is resolved with a few elements across a capsule) or 4-node linear ones
//! (constant strain: stiff in bending, kept to measure the difference). Node order is VTK's
//! (corners, then the mid-edges 01, 12, 20, 03, 13, 23). Stiffness by the 4-point Gauss rule
//! (exact for the quadratic element's quadratic integrand), assembled into the lower triangle of
//! a sparse matrix and factored by faer's sparse Cholesky (supernodal, fill-reducing ordering):
//! faer is pure Rust, maintained, and the factorisation is direct, so a particle costs one
//! factorisation with no iteration count to tune.
//!
//! A free particle under a balanced load has six rigid-body modes; they are removed by fixing a
//! statically determinate set of six displacement components (3-2-1 at three corner nodes). The
//! loads are first balanced by inertia relief (a body force `−ρ(a + α × r)` over the mesh,
//! integrated by the same Gauss rule, which makes the total force and moment of the nodal loads
//! exactly those of the field), so the six reactions vanish and the stresses do not depend on
//! where the particle is held. Contact forces are spread over a patch of the surface (see
//! [`FeOptions::patch_cells`]). Units: mm, N, MPa.

use super::loads::ContactLoad;
use super::tetmesh::{self, TetMesh};
use crate::error::{Error, Result};
use crate::geometry::{Capsule, Vec3};
use faer::linalg::solvers::Solve;
use nalgebra::Matrix3;
use serde::Serialize;
use std::collections::HashMap;

/// Element order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Order {
    Linear,
    Quadratic,
}

/// Mesh and load options of the FE model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct FeOptions {
    /// Grid cell, as a fraction of the smallest capsule diameter (cell = dp × this).
    pub cell_dp: f64,
    pub order: Order,
    /// Radius of the surface patch a contact force is spread over, in cells (the mesh resolves
    /// a patch of a few faces; the Hertz contact radius is far smaller).
    pub patch_cells: f64,
    /// Radius of the contact zone reported apart from the bulk, in smallest capsule diameters
    /// (at least two patch radii).
    pub contact_zone_dp: f64,
}

/// The default: quadratic elements, cells of dp/6, patches of one cell, contact zones of half a
/// diameter (measured in docs/strength.md: at dp/6 the cantilever's bending stress within 4 %,
/// the three-point bend within 2 %, a sphere's tension 3 % under Hiramatsu–Oka; larger patches
/// lower the sphere's tension, smaller zones let the patch's own edge stress through).
pub const DEFAULT_FE: FeOptions = FeOptions {
    cell_dp: 1.0 / 6.0,
    order: Order::Quadratic,
    patch_cells: 1.0,
    contact_zone_dp: 0.5,
};

/// How the particle is held.
#[derive(Clone, Debug)]
pub enum Supports {
    /// Free: inertia relief and a 3-2-1 support (the reactions vanish).
    Free,
    /// Nodes whose position satisfies the predicate are clamped (tests: cantilevers).
    Clamped(fn(&Vec3) -> bool),
}

/// Mid-edge local pairs of the 10-node element (VTK order).
pub const EDGES: [(usize, usize); 6] = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)];

/// 4-point Gauss rule on a tetrahedron, degree 2 (barycentric a, b, b, b; weights ¼).
pub fn gauss4() -> [[f64; 4]; 4] {
    let (a, b) = (0.585_410_196_624_968_5, 0.138_196_601_125_010_5);
    [[a, b, b, b], [b, a, b, b], [b, b, a, b], [b, b, b, a]]
}

/// The FE mesh: nodes (corners then mid-edges) and elements of 4 or 10 nodes.
#[derive(Clone, Debug)]
pub struct FeMesh {
    pub nodes_mm: Vec<Vec3>,
    pub elements: Vec<[u32; 10]>,
    pub order: Order,
    pub corners: usize,
    pub cell_mm: f64,
    /// Boundary faces: corner triple (positively seen from outside not guaranteed), mid-edge nodes.
    pub faces: Vec<([u32; 3], [u32; 3])>,
}

impl FeMesh {
    pub fn nodes_per_element(&self) -> usize {
        match self.order {
            Order::Linear => 4,
            Order::Quadratic => 10,
        }
    }

    pub fn from_tets(t: &TetMesh, order: Order) -> FeMesh {
        let mut nodes = t.nodes_mm.clone();
        let corners = nodes.len();
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut elements = Vec::with_capacity(t.tets.len());
        for tet in &t.tets {
            let mut e = [u32::MAX; 10];
            e[..4].copy_from_slice(tet);
            if order == Order::Quadratic {
                for (k, &(i, j)) in EDGES.iter().enumerate() {
                    let key = (tet[i].min(tet[j]), tet[i].max(tet[j]));
                    let id = *mid.entry(key).or_insert_with(|| {
                        nodes.push((t.nodes_mm[key.0 as usize] + t.nodes_mm[key.1 as usize]) / 2.0);
                        (nodes.len() - 1) as u32
                    });
                    e[4 + k] = id;
                }
            }
            elements.push(e);
        }
        let faces = tetmesh::boundary_faces(&t.tets)
            .into_iter()
            .map(|(f, _, _)| {
                let m =
                    |a: u32, b: u32| mid.get(&(a.min(b), a.max(b))).copied().unwrap_or(u32::MAX);
                (f, [m(f[0], f[1]), m(f[1], f[2]), m(f[2], f[0])])
            })
            .collect();
        FeMesh {
            nodes_mm: nodes,
            elements,
            order,
            corners,
            cell_mm: t.cell_mm,
            faces,
        }
    }

    /// Gradients of the barycentric coordinates (constant) and the volume of element `e`.
    pub fn geometry(&self, e: usize) -> ([Vec3; 4], f64) {
        let p = |k: usize| self.nodes_mm[self.elements[e][k] as usize];
        let (d1, d2, d3) = (p(1) - p(0), p(2) - p(0), p(3) - p(0));
        let jac = Matrix3::from_columns(&[d1, d2, d3]);
        let vol = jac.determinant() / 6.0;
        let inv = jac.try_inverse().unwrap_or_else(Matrix3::zeros);
        // L_{1..3} = rows of J⁻¹ · (x − p0); L_0 = 1 − ΣL.
        let g1: Vec3 = inv.row(0).transpose();
        let g2: Vec3 = inv.row(1).transpose();
        let g3: Vec3 = inv.row(2).transpose();
        ([-(g1 + g2 + g3), g1, g2, g3], vol)
    }

    /// Shape function values at barycentric `l`.
    pub fn shape(&self, l: &[f64; 4]) -> Vec<f64> {
        match self.order {
            Order::Linear => l.to_vec(),
            Order::Quadratic => {
                let mut n: Vec<f64> = l.iter().map(|li| li * (2.0 * li - 1.0)).collect();
                n.extend(EDGES.iter().map(|&(i, j)| 4.0 * l[i] * l[j]));
                n
            }
        }
    }

    /// Shape function gradients at barycentric `l`, given the barycentric gradients `gl`.
    pub fn gradients(&self, l: &[f64; 4], gl: &[Vec3; 4]) -> Vec<Vec3> {
        match self.order {
            Order::Linear => gl.to_vec(),
            Order::Quadratic => {
                let mut g: Vec<Vec3> = (0..4).map(|i| gl[i] * (4.0 * l[i] - 1.0)).collect();
                g.extend(
                    EDGES
                        .iter()
                        .map(|&(i, j)| (gl[j] * l[i] + gl[i] * l[j]) * 4.0),
                );
                g
            }
        }
    }

    /// A point of element `e` at barycentric `l`.
    pub fn point(&self, e: usize, l: &[f64; 4]) -> Vec3 {
        (0..4)
            .map(|k| self.nodes_mm[self.elements[e][k] as usize] * l[k])
            .sum()
    }
}

/// Lamé constants (λ, μ), MPa.
pub fn lame(e: f64, nu: f64) -> (f64, f64) {
    (
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        e / (2.0 * (1.0 + nu)),
    )
}

/// A solved particle.
#[derive(Clone, Debug)]
pub struct FeSolution {
    pub mesh: FeMesh,
    pub displacement_mm: Vec<Vec3>,
    pub youngs_mpa: f64,
    pub poisson: f64,
    /// Contact points projected on the surface, and the patch radius used, mm.
    pub patches: Vec<(Vec3, f64)>,
    /// Radius of the contact zones (see [`FeOptions::contact_zone_dp`]), mm.
    pub contact_zone_mm: f64,
    pub residual_force_n: Vec3,
    pub residual_moment_n_mm: Vec3,
    pub centre_mm: Vec3,
    pub volume_mm3: f64,
    pub dofs: usize,
}

/// Meshes and solves the particle `capsules` under `loads`.
pub fn solve(
    capsules: &[Capsule],
    loads: &[ContactLoad],
    youngs_mpa: f64,
    poisson: f64,
    opts: &FeOptions,
    supports: &Supports,
) -> Result<FeSolution> {
    let dp = 2.0
        * capsules
            .iter()
            .map(|c| c.radius_mm)
            .fold(f64::INFINITY, f64::min);
    if !(opts.cell_dp > 0.0 && opts.cell_dp <= 0.5) {
        return Err(Error::input(
            "FE cell",
            format!("{} capsule diameters", opts.cell_dp),
            "give a cell of at most half a diameter (default 1/6)",
        ));
    }
    let tets = tetmesh::mesh(capsules, opts.cell_dp * dp)?;
    let mesh = FeMesh::from_tets(&tets, opts.order);
    let n = mesh.nodes_mm.len();
    let gp = gauss4();
    // Volume, centroid and geometric inertia of the mesh.
    let (mut vol, mut first) = (0.0, Vec3::zeros());
    let mut geo = Vec::with_capacity(mesh.elements.len());
    for e in 0..mesh.elements.len() {
        let g = mesh.geometry(e);
        vol += g.1;
        for l in &gp {
            first += mesh.point(e, l) * (0.25 * g.1);
        }
        geo.push(g);
    }
    let centre = first / vol;
    let mut f = vec![Vec3::zeros(); n];
    let mut patches = Vec::with_capacity(loads.len());
    let face_data: Vec<(Vec3, f64)> = mesh
        .faces
        .iter()
        .map(|(c, _)| {
            let p = c.map(|k| mesh.nodes_mm[k as usize]);
            (
                (p[0] + p[1] + p[2]) / 3.0,
                0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm(),
            )
        })
        .collect();
    let radius = opts.patch_cells * mesh.cell_mm;
    for l in loads {
        let ps = tetmesh::project_to_surface(capsules, &l.point());
        let mut w: Vec<(usize, f64)> = face_data
            .iter()
            .enumerate()
            .filter_map(|(i, (c, a))| {
                let d2 = (c - ps).norm_squared() / (radius * radius);
                (d2 < 1.0).then(|| (i, a * (1.0 - d2).sqrt()))
            })
            .collect();
        if w.is_empty() {
            let near = (0..face_data.len())
                .min_by(|&a, &b| {
                    (face_data[a].0 - ps)
                        .norm()
                        .total_cmp(&(face_data[b].0 - ps).norm())
                })
                .unwrap_or(0);
            w.push((near, 1.0));
        }
        let total: f64 = w.iter().map(|x| x.1).sum();
        for (i, wi) in w {
            let share = l.force() * (wi / total);
            let (corners, mids) = &mesh.faces[i];
            match mesh.order {
                // A uniform traction on a 6-node triangle loads only its mid-edge nodes (⅓ each).
                Order::Quadratic => mids.iter().for_each(|&k| f[k as usize] += share / 3.0),
                Order::Linear => corners.iter().for_each(|&k| f[k as usize] += share / 3.0),
            }
        }
        patches.push((ps, radius));
    }
    let (mut rf, mut rm) = (Vec3::zeros(), Vec3::zeros());
    for (k, fk) in f.iter().enumerate() {
        rf += fk;
        rm += (mesh.nodes_mm[k] - centre).cross(fk);
    }
    if let Supports::Free = supports {
        let mut j = Matrix3::<f64>::zeros();
        for (e, g) in geo.iter().enumerate() {
            for l in &gp {
                let r = mesh.point(e, l) - centre;
                j += (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * (0.25 * g.1);
            }
        }
        let alpha = j.try_inverse().unwrap_or_else(Matrix3::zeros) * rm;
        let acc = rf / vol;
        for (e, g) in geo.iter().enumerate() {
            for l in &gp {
                let x = mesh.point(e, l);
                let b = -(acc + alpha.cross(&(x - centre)));
                for (a, na) in mesh
                    .shape(l)
                    .iter()
                    .enumerate()
                    .take(mesh.nodes_per_element())
                {
                    f[mesh.elements[e][a] as usize] += b * (na * 0.25 * g.1);
                }
            }
        }
    }
    let fixed = fixed_dofs(&mesh, supports, &centre)?;
    let u = assemble_and_solve(&mesh, &geo, youngs_mpa, poisson, &f, &fixed)?;
    let dofs = fixed.iter().filter(|x| !**x).count();
    Ok(FeSolution {
        mesh,
        displacement_mm: u,
        youngs_mpa,
        poisson,
        contact_zone_mm: (opts.contact_zone_dp * dp).max(2.0 * radius),
        patches,
        residual_force_n: rf,
        residual_moment_n_mm: rm,
        centre_mm: centre,
        volume_mm3: vol,
        dofs,
    })
}

/// The fixed DOFs: a 3-2-1 set for a free particle, or the clamped nodes.
fn fixed_dofs(mesh: &FeMesh, supports: &Supports, centre: &Vec3) -> Result<Vec<bool>> {
    let n = mesh.nodes_mm.len();
    let mut fixed = vec![false; 3 * n];
    match supports {
        Supports::Clamped(pred) => {
            let mut any = false;
            for (k, p) in mesh.nodes_mm.iter().enumerate() {
                if pred(p) {
                    fixed[3 * k..3 * k + 3].iter_mut().for_each(|x| *x = true);
                    any = true;
                }
            }
            if !any {
                return Err(Error::Internal("clamp predicate selects no node".into()));
            }
        }
        Supports::Free => {
            let corners = &mesh.nodes_mm[..mesh.corners];
            let by = |f: &dyn Fn(&Vec3) -> f64| {
                (0..corners.len())
                    .max_by(|&a, &b| f(&corners[a]).total_cmp(&f(&corners[b])))
                    .unwrap()
            };
            let a = by(&|p| -(p - centre).norm());
            let b = by(&|p| (p - corners[a]).norm());
            let ab = (corners[b] - corners[a]).normalize();
            let c = by(&|p| (p - corners[a]).cross(&ab).norm());
            let (db, dc) = (corners[b] - corners[a], corners[c] - corners[a]);
            // Rotations about A are stopped by (ω × d)_j = ω · (d × e_j) = 0 for the chosen rows.
            let kb = (0..3)
                .max_by(|&i, &j| db[i].abs().total_cmp(&db[j].abs()))
                .unwrap();
            let jb: Vec<usize> = (0..3).filter(|&i| i != kb).collect();
            let row = |d: &Vec3, j: usize| d.cross(&Vec3::ith(j, 1.0));
            let kc = (0..3)
                .max_by(|&x, &y| {
                    let det = |k: usize| {
                        Matrix3::from_rows(&[
                            row(&db, jb[0]).transpose(),
                            row(&db, jb[1]).transpose(),
                            row(&dc, k).transpose(),
                        ])
                        .determinant()
                        .abs()
                    };
                    det(x).total_cmp(&det(y))
                })
                .unwrap();
            for i in 0..3 {
                fixed[3 * a + i] = true;
            }
            for &j in &jb {
                fixed[3 * b + j] = true;
            }
            fixed[3 * c + kc] = true;
        }
    }
    Ok(fixed)
}

fn assemble_and_solve(
    mesh: &FeMesh,
    geo: &[([Vec3; 4], f64)],
    e: f64,
    nu: f64,
    f: &[Vec3],
    fixed: &[bool],
) -> Result<Vec<Vec3>> {
    let n = mesh.nodes_mm.len();
    let npe = mesh.nodes_per_element();
    let mut free = vec![usize::MAX; 3 * n];
    let mut m = 0;
    for d in 0..3 * n {
        if !fixed[d] {
            free[d] = m;
            m += 1;
        }
    }
    // Node adjacency → lower-triangular CSC pattern over the free DOFs.
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for el in &mesh.elements {
        for &a in &el[..npe] {
            adj[a as usize].extend_from_slice(&el[..npe]);
        }
    }
    for a in adj.iter_mut() {
        a.sort_unstable();
        a.dedup();
    }
    let mut col_ptr = vec![0usize; m + 1];
    let mut row_idx: Vec<usize> = Vec::new();
    for node in 0..n {
        for ci in 0..3 {
            let c = free[3 * node + ci];
            if c == usize::MAX {
                continue;
            }
            for &nb in &adj[node] {
                for ri in 0..3 {
                    let r = free[3 * nb as usize + ri];
                    if r != usize::MAX && r >= c {
                        row_idx.push(r);
                    }
                }
            }
            col_ptr[c + 1] = row_idx.len();
        }
    }
    let mut val = vec![0.0f64; row_idx.len()];
    let (lambda, mu) = lame(e, nu);
    let gp = gauss4();
    let quad: Vec<[f64; 4]> = match mesh.order {
        Order::Linear => vec![[0.25; 4]],
        Order::Quadratic => gp.to_vec(),
    };
    let w = 1.0 / quad.len() as f64;
    for (ei, el) in mesh.elements.iter().enumerate() {
        let (gl, v) = &geo[ei];
        let grads: Vec<Vec<Vec3>> = quad.iter().map(|l| mesh.gradients(l, gl)).collect();
        for a in 0..npe {
            for b in 0..npe {
                let mut k = Matrix3::<f64>::zeros();
                for g in &grads {
                    let (ga, gb) = (g[a], g[b]);
                    k += (ga * gb.transpose() * lambda
                        + gb * ga.transpose() * mu
                        + Matrix3::identity() * (mu * ga.dot(&gb)))
                        * (w * v);
                }
                for i in 0..3 {
                    let r = free[3 * el[a] as usize + i];
                    if r == usize::MAX {
                        continue;
                    }
                    for j in 0..3 {
                        let c = free[3 * el[b] as usize + j];
                        if c == usize::MAX || r < c {
                            continue;
                        }
                        let col = &row_idx[col_ptr[c]..col_ptr[c + 1]];
                        let pos = col.binary_search(&r).expect("pattern holds every coupling");
                        val[col_ptr[c] + pos] += k[(i, j)];
                    }
                }
            }
        }
    }
    let sym =
        faer::sparse::SymbolicSparseColMat::<usize>::new_checked(m, m, col_ptr, None, row_idx);
    let k = faer::sparse::SparseColMat::<usize, f64>::new(sym, val);
    let llt = k.sp_cholesky(faer::Side::Lower).map_err(|err| {
        Error::numerical(
            "FE model",
            format!("the stiffness matrix could not be factored ({err})"),
            "use a finer FE cell or check the particle's capsules",
        )
    })?;
    let mut rhs = faer::Mat::<f64>::zeros(m, 1);
    for node in 0..n {
        for i in 0..3 {
            let d = free[3 * node + i];
            if d != usize::MAX {
                rhs[(d, 0)] = f[node][i];
            }
        }
    }
    llt.solve_in_place(rhs.as_mut());
    Ok((0..n)
        .map(|node| {
            Vec3::from_fn(|i, _| {
                let d = free[3 * node + i];
                if d == usize::MAX { 0.0 } else { rhs[(d, 0)] }
            })
        })
        .collect())
}
