//! STL in: validation and safe repair before slicing.
//!
//! What is checked, and what happens:
//! - an empty, truncated or lying file, or junk in ASCII: refused by [`crate::geometry::stl`];
//! - NaN or infinite coordinates: refused, with the count;
//! - vertices with identical coordinates: merged (the indexed mesh is rebuilt from the soup);
//! - zero-area faces (repeated vertex, collinear vertices): dropped, with the count;
//! - duplicate faces (same three vertices, either winding): all but one dropped, with the count;
//! - open edges (holes) and non-manifold edges (3+ faces on an edge): refused, with the counts
//!   (closing holes or splitting fans changes the part; that is a modelling decision);
//! - inconsistent winding: re-oriented face by face across edges (safe on a closed manifold
//!   mesh), then the whole mesh flipped if it encloses a negative volume; a non-orientable mesh
//!   is refused;
//! - stored facet normals that disagree with the winding: counted and ignored (the winding rules);
//! - a mesh enclosing no volume: refused.

use crate::error::{Error, Result};
use crate::geometry::Mesh;
use crate::geometry::stl::{StlData, StlFormat, read_stl_file};
use rustc_hash::FxHashMap;
use serde::Serialize;
use std::path::Path;

/// What validation found and repaired. Counts are of triangles unless named otherwise.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MeshReport {
    pub format: String,
    pub triangles_read: usize,
    pub vertices: usize,
    pub triangles: usize,
    pub dropped_degenerate: usize,
    pub dropped_duplicate: usize,
    pub reoriented: usize,
    pub flipped_inside_out: bool,
    pub normals_disagreeing: usize,
    pub bodies: usize,
    pub volume_mm3: f64,
}

impl MeshReport {
    /// One line per repair made, for the user.
    pub fn repairs(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.dropped_degenerate > 0 {
            out.push(format!(
                "dropped {} zero-area face(s)",
                self.dropped_degenerate
            ));
        }
        if self.dropped_duplicate > 0 {
            out.push(format!(
                "dropped {} duplicate face(s)",
                self.dropped_duplicate
            ));
        }
        if self.reoriented > 0 {
            out.push(format!(
                "re-oriented {} face(s) wound against their neighbours",
                self.reoriented
            ));
        }
        if self.flipped_inside_out {
            out.push("the mesh was inside out: flipped every face".into());
        }
        if self.normals_disagreeing > 0 {
            out.push(format!(
                "ignored {} stored facet normal(s) that disagree with the vertex order",
                self.normals_disagreeing
            ));
        }
        out
    }
}

/// Per-face edge ids of a closed manifold mesh: `face_edges[t][i]` is the edge from vertex `i`
/// to vertex `(i+1)%3` of triangle `t`; every edge id is shared by exactly two faces.
#[derive(Clone, Debug, Default)]
pub struct EdgeIndex {
    pub face_edges: Vec<[u32; 3]>,
    pub edge_count: usize,
}

/// A validated, consistently outward-oriented closed manifold mesh with its edge index.
#[derive(Clone, Debug)]
pub struct SolidMesh {
    pub mesh: Mesh,
    pub edges: EdgeIndex,
    pub report: MeshReport,
}

/// Reads, validates and repairs an STL file; errors name the file, the defect and the count.
pub fn load_stl(path: &Path) -> Result<SolidMesh> {
    let data = read_stl_file(path)?;
    validate_soup(&data).map_err(|(problem, fix)| {
        Error::input(
            path.display().to_string(),
            problem,
            fix.unwrap_or_else(|| {
                "repair the mesh (e.g. `admesh --exact --fill-holes`, or re-export it watertight from the CAD tool)".into()
            }),
        )
    })
}

/// Validates a triangle soup as read from STL. On failure returns (problem, fix).
pub fn validate_soup(data: &StlData) -> std::result::Result<SolidMesh, (String, Option<String>)> {
    let mut report = MeshReport {
        format: match data.format {
            StlFormat::Binary => "binary".into(),
            StlFormat::Ascii => "ASCII".into(),
        },
        triangles_read: data.triangles.len(),
        ..Default::default()
    };
    let bad: Vec<usize> = data
        .triangles
        .iter()
        .enumerate()
        .filter(|(_, t)| t.iter().flatten().any(|c| !c.is_finite()))
        .map(|(i, _)| i)
        .collect();
    if let Some(first) = bad.first() {
        return Err((
            format!(
                "{} triangle(s) have NaN or infinite coordinates (first: triangle {first}); they cannot be sliced",
                bad.len()
            ),
            Some(
                "re-export the mesh from the CAD tool; a coordinate must be a finite number".into(),
            ),
        ));
    }
    let mut mesh = weld(&data.triangles);
    // Zero-area faces: a repeated index, or collinear vertices (cross product exactly zero).
    let before = mesh.triangles.len();
    let verts = &mesh.vertices;
    mesh.triangles.retain(|t| !is_degenerate(verts, t));
    report.dropped_degenerate = before - mesh.triangles.len();
    // Duplicates: same vertex set, whichever winding.
    let mut seen: FxHashMap<[u32; 3], ()> = FxHashMap::default();
    seen.reserve(mesh.triangles.len());
    let before = mesh.triangles.len();
    mesh.triangles.retain(|t| {
        let mut k = *t;
        k.sort_unstable();
        seen.insert(k, ()).is_none()
    });
    drop(seen);
    report.dropped_duplicate = before - mesh.triangles.len();
    if mesh.triangles.is_empty() {
        return Err((
            format!(
                "all {} triangle(s) have zero area: nothing to slice",
                report.triangles_read
            ),
            None,
        ));
    }
    let (edges, open, non_manifold) = index_edges(&mesh);
    if open > 0 || non_manifold > 0 {
        let mut parts = Vec::new();
        if open > 0 {
            parts.push(format!("{open} open edge(s) (the mesh has holes)"));
        }
        if non_manifold > 0 {
            parts.push(format!(
                "{non_manifold} non-manifold edge(s) (shared by 3 or more faces)"
            ));
        }
        return Err((
            format!(
                "not a closed solid: {} of {} faces; the inside of the part is undefined",
                parts.join(" and "),
                mesh.triangles.len()
            ),
            None,
        ));
    }
    let mut edges = edges;
    let (reoriented, bodies) = orient_consistently(&mut mesh, &mut edges).map_err(|p| (p, None))?;
    report.reoriented = reoriented;
    report.bodies = bodies;
    let mut volume = mesh.signed_volume_mm3();
    if volume < 0.0 {
        for (t, fe) in mesh.triangles.iter_mut().zip(&mut edges.face_edges) {
            t.swap(1, 2);
            fe.swap(0, 2);
        }
        volume = -volume;
        report.flipped_inside_out = true;
    }
    let scale = mesh.aabb().map(|(lo, hi)| (hi - lo).norm()).unwrap_or(0.0);
    if !(volume > 1e-12 * scale.powi(3)) || !volume.is_finite() {
        return Err((
            format!("the closed mesh encloses no volume ({volume:e} mm³): it is flat"),
            None,
        ));
    }
    report.volume_mm3 = volume;
    report.normals_disagreeing = count_disagreeing_normals(data);
    report.vertices = mesh.vertices.len();
    report.triangles = mesh.triangles.len();
    Ok(SolidMesh {
        mesh,
        edges,
        report,
    })
}

/// Validates an in-memory mesh (e.g. one aggfab built) the same way as an STL soup.
pub fn validate_mesh(mesh: &Mesh) -> Result<SolidMesh> {
    let soup: Vec<[[f32; 3]; 3]> = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| mesh.vertices[i as usize].map(|c| c as f32)))
        .collect();
    let n = soup.len();
    let data = StlData {
        format: StlFormat::Binary,
        triangles: soup,
        normals: vec![[0.0; 3]; n],
    };
    validate_soup(&data).map_err(|(p, f)| {
        Error::input(
            "mesh",
            p,
            f.unwrap_or_else(|| "build a closed, manifold mesh".into()),
        )
    })
}

/// Builds the indexed mesh, merging vertices with bit-identical coordinates (`-0 == +0`).
fn weld(triangles: &[[[f32; 3]; 3]]) -> Mesh {
    let mut index: FxHashMap<[u32; 3], u32> = FxHashMap::default();
    index.reserve(triangles.len() / 2 + 3);
    let mut mesh = Mesh {
        vertices: Vec::with_capacity(triangles.len() / 2 + 3),
        triangles: Vec::with_capacity(triangles.len()),
    };
    for tri in triangles {
        let ids = tri.map(|v| {
            let key = v.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
            *index.entry(key).or_insert_with(|| {
                mesh.vertices.push(v.map(|c| c as f64));
                (mesh.vertices.len() - 1) as u32
            })
        });
        mesh.triangles.push(ids);
    }
    mesh
}

fn is_degenerate(v: &[[f64; 3]], t: &[u32; 3]) -> bool {
    if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
        return true;
    }
    let [a, b, c] = t.map(|i| v[i as usize]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    n == [0.0, 0.0, 0.0]
}

/// Assigns edge ids by sorting the 3·n directed half-edges by their undirected key.
/// Returns the index and the counts of open and non-manifold edges.
fn index_edges(mesh: &Mesh) -> (EdgeIndex, usize, usize) {
    let n = mesh.triangles.len();
    let mut half: Vec<(u64, u32)> = Vec::with_capacity(3 * n);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = (tri[i], tri[(i + 1) % 3]);
            let key = ((a.min(b) as u64) << 32) | a.max(b) as u64;
            half.push((key, (t as u32) * 3 + i as u32));
        }
    }
    use rayon::slice::ParallelSliceMut;
    half.par_sort_unstable_by_key(|h| h.0);
    let mut face_edges = vec![[u32::MAX; 3]; n];
    let (mut open, mut non_manifold, mut edge_count) = (0, 0, 0usize);
    let mut i = 0;
    while i < half.len() {
        let mut j = i + 1;
        while j < half.len() && half[j].0 == half[i].0 {
            j += 1;
        }
        match j - i {
            1 => open += 1,
            2 => {}
            _ => non_manifold += 1,
        }
        for h in &half[i..j] {
            face_edges[(h.1 / 3) as usize][(h.1 % 3) as usize] = edge_count as u32;
        }
        edge_count += 1;
        i = j;
    }
    (
        EdgeIndex {
            face_edges,
            edge_count,
        },
        open,
        non_manifold,
    )
}

/// Makes neighbouring faces traverse their shared edge in opposite directions (flood fill per
/// connected body; within a body the majority winding is kept). Bodies are not flipped one by
/// one: a separate shell wound opposite to the others is a cavity when it is nested, and the
/// slicer's non-zero fill rule treats it correctly either way. Returns (faces flipped, bodies).
fn orient_consistently(
    mesh: &mut Mesh,
    edges: &mut EdgeIndex,
) -> std::result::Result<(usize, usize), String> {
    let n = mesh.triangles.len();
    // edge id -> the two faces on it
    let mut on_edge = vec![[u32::MAX; 2]; edges.edge_count];
    for (t, fe) in edges.face_edges.iter().enumerate() {
        for &e in fe {
            let slot = &mut on_edge[e as usize];
            if slot[0] == u32::MAX {
                slot[0] = t as u32;
            } else {
                slot[1] = t as u32;
            }
        }
    }
    let directed = |tri: &[u32; 3], i: usize| (tri[i], tri[(i + 1) % 3]);
    let mut state = vec![0u8; n]; // 0 unseen, 1 kept, 2 flipped
    let mut flipped = 0;
    let mut bodies = 0;
    let mut stack = Vec::new();
    let mut body_faces = Vec::new();
    for seed in 0..n {
        if state[seed] != 0 {
            continue;
        }
        bodies += 1;
        state[seed] = 1;
        stack.push(seed as u32);
        body_faces.clear();
        while let Some(t) = stack.pop() {
            let t = t as usize;
            body_faces.push(t as u32);
            let raw_t = mesh.triangles[t];
            for i in 0..3 {
                let e = edges.face_edges[t][i] as usize;
                let [f0, f1] = on_edge[e];
                let u = if f0 as usize == t { f1 } else { f0 } as usize;
                // This face's raw edge i, in the direction the face now traverses it.
                let (a, b) = if state[t] == 2 {
                    let (x, y) = directed(&raw_t, i);
                    (y, x)
                } else {
                    directed(&raw_t, i)
                };
                let raw = mesh.triangles[u];
                // Orientation of u that traverses (b, a): keep if raw has b->a.
                let has_ba = (0..3).any(|k| directed(&raw, k) == (b, a));
                let want = if has_ba { 1 } else { 2 };
                if state[u] == 0 {
                    state[u] = want;
                    stack.push(u as u32);
                } else if state[u] != want {
                    return Err(format!(
                        "the mesh is not orientable (a Möbius-like surface at face {u}): it has no inside"
                    ));
                }
            }
        }
        // Trust the majority of the body's faces: flip the fewer.
        let flips = body_faces
            .iter()
            .filter(|&&t| state[t as usize] == 2)
            .count();
        if 2 * flips > body_faces.len() {
            for &t in &body_faces {
                state[t as usize] = 3 - state[t as usize];
            }
        }
    }
    for t in 0..n {
        if state[t] == 2 {
            // (a,b,c) -> (a,c,b): edge a->b becomes edge 2 (b->a), c->a becomes edge 0.
            mesh.triangles[t].swap(1, 2);
            edges.face_edges[t].swap(0, 2);
            flipped += 1;
        }
    }
    Ok((flipped, bodies))
}

/// Stored normals pointing against their face's winding (zero normals are not counted).
fn count_disagreeing_normals(data: &StlData) -> usize {
    // The soup and the cleaned mesh no longer match face for face: compare the soup's stored
    // normals with the soup's own winding.
    let mut count = 0;
    for (t, n) in data.triangles.iter().zip(&data.normals) {
        if n.iter().all(|c| *c == 0.0) {
            continue;
        }
        let [a, b, c] = t.map(|v| v.map(|x| x as f64));
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let cr = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let d = cr[0] * n[0] as f64 + cr[1] * n[1] as f64 + cr[2] * n[2] as f64;
        if d < 0.0 {
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube_soup() -> StlData {
        let v = |k: usize| [(k & 1) as f32, ((k >> 1) & 1) as f32, ((k >> 2) & 1) as f32];
        let t = crate::geometry::mesh::CUBOID_TRIANGLES.map(|f| f.map(|k| k as usize));
        StlData {
            format: StlFormat::Binary,
            triangles: t.iter().map(|t| t.map(v)).collect(),
            normals: vec![[0.0; 3]; 12],
        }
    }

    #[test]
    fn clean_cube_passes_with_unit_volume() {
        let s = validate_soup(&cube_soup()).unwrap();
        assert!((s.report.volume_mm3 - 1.0).abs() < 1e-12);
        assert_eq!(s.report.vertices, 8);
        assert_eq!(s.edges.edge_count, 18);
        assert!(s.report.repairs().is_empty());
    }

    #[test]
    fn repairs_are_counted() {
        let mut d = cube_soup();
        // flip two faces, invert nothing else; add a duplicate and a zero-area face
        d.triangles[0].swap(1, 2);
        d.triangles[5].swap(1, 2);
        d.triangles.push(d.triangles[3]);
        d.triangles
            .push([[0.0; 3], [1.0, 0.0, 0.0], [0.5, 0.0, 0.0]]);
        d.normals.extend([[0.0; 3]; 2]);
        let s = validate_soup(&d).unwrap();
        assert_eq!(s.report.reoriented, 2);
        assert_eq!(s.report.dropped_duplicate, 1);
        assert_eq!(s.report.dropped_degenerate, 1);
        assert!((s.mesh.signed_volume_mm3() - 1.0).abs() < 1e-12);
        // inside out
        let mut d = cube_soup();
        for t in &mut d.triangles {
            t.swap(1, 2);
        }
        let s = validate_soup(&d).unwrap();
        assert!(s.report.flipped_inside_out);
        assert!((s.mesh.signed_volume_mm3() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn holes_fans_and_nan_are_refused_with_counts() {
        let mut d = cube_soup();
        d.triangles.pop();
        let (p, _) = validate_soup(&d).unwrap_err();
        assert!(p.contains("3 open edge"), "{p}");
        let mut d = cube_soup();
        d.triangles
            .push([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, -1.0]]);
        let (p, _) = validate_soup(&d).unwrap_err();
        assert!(p.contains("non-manifold"), "{p}");
        let mut d = cube_soup();
        d.triangles[4][1][2] = f32::NAN;
        let (p, _) = validate_soup(&d).unwrap_err();
        assert!(p.contains("NaN"), "{p}");
    }
}
