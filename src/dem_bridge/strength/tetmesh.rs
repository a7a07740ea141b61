//! A tetrahedral volume mesh of a union of capsules, from a structured grid clipped to the
//! union's signed distance.
//!
//! Why our own: the Rust tetrahedralisers are either 2-D (spade), wrappers of TetGen (AGPL, and
//! a C++ build), or need a closed input surface and then a constrained Delaunay step that the
//! union's sharp re-entrant edges make fragile. A grid mesh clipped to the signed distance is
//! what isosurface stuffing (Labelle & Shewchuk, SIGGRAPH 2007) and most voxel-based FE of
//! particles do: robust for any capsule cluster, sized by one cell length, deterministic.
//!
//! Method: cubes of side `h` over the union's bounding box, each cut into the six Kuhn
//! (Freudenthal) tetrahedra along its main diagonal (conforming across cubes); a tetrahedron is
//! kept when its centroid is inside the union. The staircase boundary is then snapped onto the
//! surface: each boundary vertex moves to its projection on the zero set of the signed distance
//! (Newton steps `p ← p − d ∇d`), shortened (¾, ½, ¼, none) where the move would leave an
//! incident tetrahedron with an interior vertex with less than a tenth of its initial volume;
//! tetrahedra with all four vertices on the boundary that the snapping flattens are dropped. The union's re-entrant edges are
//! thereby rounded at the scale of `h`: the FE peak stress there is that of a fillet of radius
//! ≈ h, and is measured against `h` in docs/strength.md.

use crate::error::{Error, Result};
use crate::geometry::{Capsule, Vec3};
use std::collections::HashMap;

/// A linear tetrahedral mesh, mm. Invariants: every tetrahedron positively oriented with at
/// least a tenth of `h³/6` volume; one connected piece (face-connected).
#[derive(Clone, Debug)]
pub struct TetMesh {
    pub nodes_mm: Vec<Vec3>,
    pub tets: Vec<[u32; 4]>,
    pub cell_mm: f64,
}

/// Largest grid the mesher accepts (vertices), to refuse a cell size far too small.
pub const MAX_GRID_VERTICES: usize = 20_000_000;

/// The union's signed distance and its gradient (of the nearest capsule).
pub fn sdf_grad(capsules: &[Capsule], p: &Vec3) -> (f64, Vec3) {
    let mut best = (f64::INFINITY, Vec3::z());
    for c in capsules {
        let (a, b) = (c.a(), c.b());
        let ab = b - a;
        let l2 = ab.norm_squared();
        let t = if l2 > 0.0 {
            ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = a + ab * t;
        let d = p - q;
        let dist = d.norm();
        let s = dist - c.radius_mm;
        if s < best.0 {
            let g = if dist > 0.0 { d / dist } else { Vec3::z() };
            best = (s, g);
        }
    }
    best
}

/// The projection of `p` on the union's surface (Newton steps on the signed distance).
pub fn project_to_surface(capsules: &[Capsule], p: &Vec3) -> Vec3 {
    let mut q = *p;
    for _ in 0..6 {
        let (d, g) = sdf_grad(capsules, &q);
        q -= g * d;
        if d.abs() < 1e-12 {
            break;
        }
    }
    q
}

fn tet_volume(p: &[Vec3; 4]) -> f64 {
    (p[1] - p[0]).cross(&(p[2] - p[0])).dot(&(p[3] - p[0])) / 6.0
}

/// Meshes the union of `capsules` (mm) with cubes of side `cell_mm`.
pub fn mesh(capsules: &[Capsule], cell_mm: f64) -> Result<TetMesh> {
    crate::error::require_positive("FE cell size", cell_mm, "mm")?;
    let sdf = |p: &Vec3| {
        capsules
            .iter()
            .map(|c| c.sdf(p))
            .fold(f64::INFINITY, f64::min)
    };
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for c in capsules {
        let (a, b) = c.aabb();
        lo = lo.inf(&a);
        hi = hi.sup(&b);
    }
    let h = cell_mm;
    lo -= Vec3::repeat(h);
    let n: Vec<usize> = (0..3)
        .map(|k| ((hi[k] + h - lo[k]) / h).ceil() as usize + 1)
        .collect();
    if n.iter().product::<usize>() > MAX_GRID_VERTICES {
        return Err(Error::input(
            "FE cell size",
            format!(
                "{h} mm gives a grid of {} × {} × {} vertices",
                n[0], n[1], n[2]
            ),
            "use a larger cell (a few per capsule diameter)",
        ));
    }
    let id = |i: usize, j: usize, k: usize| (i + n[0] * (j + n[1] * k)) as u32;
    let pos = |v: u32| {
        let v = v as usize;
        let (i, j, k) = (v % n[0], (v / n[0]) % n[1], v / (n[0] * n[1]));
        lo + Vec3::new(i as f64, j as f64, k as f64) * h
    };
    let mut corner_sdf = HashMap::new();
    let mut tets_grid: Vec<[u32; 4]> = Vec::new();
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let reach = h * 3f64.sqrt();
    for k in 0..n[2] - 1 {
        for j in 0..n[1] - 1 {
            for i in 0..n[0] - 1 {
                let centre = lo + Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * h;
                if sdf(&centre) > reach {
                    continue;
                }
                for p in perms {
                    let mut c = [0usize; 3];
                    let mut ids = [id(i, j, k); 4];
                    for (s, &axis) in p.iter().enumerate() {
                        c[axis] = 1;
                        ids[s + 1] = id(i + c[0], j + c[1], k + c[2]);
                    }
                    let cen = ids.iter().map(|&v| pos(v)).sum::<Vec3>() / 4.0;
                    if sdf(&cen) < 0.0 {
                        for &v in &ids {
                            corner_sdf.entry(v).or_insert_with(|| sdf(&pos(v)));
                        }
                        tets_grid.push(ids);
                    }
                }
            }
        }
    }
    if tets_grid.is_empty() {
        return Err(Error::input(
            "FE cell size",
            format!(
                "{h} mm is too coarse for capsules of radius {:.3} mm",
                capsules
                    .iter()
                    .map(|c| c.radius_mm)
                    .fold(f64::INFINITY, f64::min)
            ),
            "use cells of at most a third of the capsule diameter",
        ));
    }
    // Compact the vertex numbering (in grid order: deterministic).
    let mut used: Vec<u32> = tets_grid.iter().flatten().copied().collect();
    used.sort_unstable();
    used.dedup();
    let index: HashMap<u32, u32> = used
        .iter()
        .enumerate()
        .map(|(i, &v)| (v, i as u32))
        .collect();
    let mut nodes: Vec<Vec3> = used.iter().map(|&v| pos(v)).collect();
    let mut tets: Vec<[u32; 4]> = tets_grid.iter().map(|t| t.map(|v| index[&v])).collect();
    for t in tets.iter_mut() {
        let p = t.map(|v| nodes[v as usize]);
        if tet_volume(&p) < 0.0 {
            t.swap(2, 3);
        }
    }
    let tets = largest_component(tets, &nodes, h)?;
    let tets = snap_boundary(capsules, &mut nodes, &tets, h);
    let tets = largest_component(tets, &nodes, h)?;
    // Drop nodes no tetrahedron uses (after keeping one component).
    let mut keep = vec![u32::MAX; nodes.len()];
    let mut out_nodes = Vec::new();
    let mut out = tets;
    for t in out.iter_mut() {
        for v in t.iter_mut() {
            if keep[*v as usize] == u32::MAX {
                keep[*v as usize] = out_nodes.len() as u32;
                out_nodes.push(nodes[*v as usize]);
            }
            *v = keep[*v as usize];
        }
    }
    Ok(TetMesh {
        nodes_mm: out_nodes,
        tets: out,
        cell_mm: h,
    })
}

fn sorted_face(t: &[u32; 4], skip: usize) -> [u32; 3] {
    let mut f = [0u32; 3];
    let mut k = 0;
    for (i, &v) in t.iter().enumerate() {
        if i != skip {
            f[k] = v;
            k += 1;
        }
    }
    f.sort_unstable();
    f
}

/// Boundary faces (sorted vertex triples with the owning tetrahedron and its opposite vertex).
pub fn boundary_faces(tets: &[[u32; 4]]) -> Vec<([u32; 3], usize, usize)> {
    let mut count: HashMap<[u32; 3], (u32, usize, usize)> = HashMap::new();
    for (e, t) in tets.iter().enumerate() {
        for s in 0..4 {
            let entry = count.entry(sorted_face(t, s)).or_insert((0, e, s));
            entry.0 += 1;
        }
    }
    let mut out: Vec<_> = count
        .into_iter()
        .filter(|(_, (c, _, _))| *c == 1)
        .map(|(f, (_, e, s))| (f, e, s))
        .collect();
    out.sort_unstable();
    out
}

/// Keeps the face-connected piece with the most volume; refuses a mesh that falls apart.
fn largest_component(tets: Vec<[u32; 4]>, nodes: &[Vec3], h: f64) -> Result<Vec<[u32; 4]>> {
    let mut parent: Vec<usize> = (0..tets.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut first: HashMap<[u32; 3], usize> = HashMap::new();
    for (e, t) in tets.iter().enumerate() {
        for s in 0..4 {
            if let Some(&o) = first.get(&sorted_face(t, s)) {
                let (a, b) = (root(&mut parent, e), root(&mut parent, o));
                parent[a] = b;
            } else {
                first.insert(sorted_face(t, s), e);
            }
        }
    }
    let mut volume: HashMap<usize, f64> = HashMap::new();
    for (e, t) in tets.iter().enumerate() {
        let r = root(&mut parent, e);
        *volume.entry(r).or_default() += tet_volume(&t.map(|v| nodes[v as usize]));
    }
    let total: f64 = volume.values().sum();
    let (&best, &v) = volume
        .iter()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(a.0)))
        .expect("non-empty");
    if v < 0.99 * total {
        return Err(Error::input(
            "FE cell size",
            format!(
                "{h} mm leaves the particle's mesh in pieces ({:.1} % outside the largest)",
                100.0 * (1.0 - v / total)
            ),
            "use a smaller cell (a sixth of the capsule diameter or less)",
        ));
    }
    Ok(tets
        .into_iter()
        .enumerate()
        .filter(|(e, _)| root(&mut parent, *e) == best)
        .map(|(_, t)| t)
        .collect())
}

/// Snaps the boundary vertices onto the surface and drops the slivers that flattens.
///
/// A tetrahedron whose four vertices are all on the boundary may flatten onto the surface when
/// they are snapped; such a sliver carries no volume and is removed (its inner faces become
/// boundary faces whose vertices are already on the surface). A tetrahedron with an interior
/// vertex must keep a tenth of its volume: the move is shortened (¾, ½, ¼, none) otherwise.
fn snap_boundary(
    capsules: &[Capsule],
    nodes: &mut [Vec3],
    tets: &[[u32; 4]],
    h: f64,
) -> Vec<[u32; 4]> {
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); nodes.len()];
    for (e, t) in tets.iter().enumerate() {
        for &v in t {
            incident[v as usize].push(e);
        }
    }
    let mut on_boundary = vec![false; nodes.len()];
    for (f, _, _) in boundary_faces(tets) {
        for v in f {
            on_boundary[v as usize] = true;
        }
    }
    let min_volume = 0.1 * h * h * h / 6.0;
    let guarded = |e: usize| tets[e].iter().any(|&k| !on_boundary[k as usize]);
    for v in 0..nodes.len() {
        if !on_boundary[v] {
            continue;
        }
        let start = nodes[v];
        let target = project_to_surface(capsules, &start);
        for frac in [1.0, 0.75, 0.5, 0.25] {
            nodes[v] = start + (target - start) * frac;
            let ok = incident[v]
                .iter()
                .filter(|&&e| guarded(e))
                .all(|&e| tet_volume(&tets[e].map(|k| nodes[k as usize])) >= min_volume);
            if ok {
                break;
            }
            nodes[v] = start;
        }
    }
    tets.iter()
        .enumerate()
        .filter(|(e, t)| guarded(*e) || tet_volume(&t.map(|k| nodes[k as usize])) >= min_volume)
        .map(|(_, t)| *t)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_capsule_mesh_converges_to_the_capsule_volume_from_below() {
        // Capsule r 2, axis 8: V = π r² 8 + 4/3 π r³ = 134.04 mm³. Straight-edged tetrahedra
        // under a curved surface cut chords: the deficit is about twice the sagitta over the
        // radius, h²/(4 r²) (h = dp/6: 2.8 %, dp/8: 1.6 %).
        let c = [Capsule::new(Vec3::zeros(), Vec3::new(8.0, 0.0, 0.0), 2.0)];
        let want = c[0].volume_mm3();
        let mut last = f64::INFINITY;
        for h in [4.0 / 6.0, 0.5] {
            let m = mesh(&c, h).unwrap();
            let v: f64 = m
                .tets
                .iter()
                .map(|t| tet_volume(&t.map(|k| m.nodes_mm[k as usize])))
                .sum();
            let deficit = 1.0 - v / want;
            let chordal = h * h / (4.0 * 4.0);
            assert!(
                deficit > 0.0 && deficit < 1.5 * chordal,
                "h {h}: deficit {deficit} vs chordal {chordal}"
            );
            assert!(deficit < last);
            last = deficit;
            assert!(
                m.tets
                    .iter()
                    .all(|t| tet_volume(&t.map(|k| m.nodes_mm[k as usize])) > 0.0)
            );
            // Most boundary vertices lie on the surface; the quality guard holds the others back
            // (measured: 100 % at dp/6, 97 % at dp/8).
            let on: Vec<f64> = boundary_faces(&m.tets)
                .iter()
                .flat_map(|(f, _, _)| *f)
                .map(|k| c[0].sdf(&m.nodes_mm[k as usize]).abs())
                .collect();
            let near = on.iter().filter(|d| **d < 1e-6).count() as f64 / on.len() as f64;
            assert!(near > 0.95, "h {h}: {near}");
        }
    }
}
