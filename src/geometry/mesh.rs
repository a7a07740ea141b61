//! Indexed triangle meshes and their topology checks.

use super::Vec3;
use serde::Serialize;
use std::collections::HashMap;

/// An indexed triangle mesh, mm.
///
/// Triangles are counter-clockwise seen from outside (outward normals by the right-hand rule).
/// A mesh made by aggfab is closed and manifold; a mesh read from a file may be anything, and
/// [`Mesh::topology`] says what it is.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Edge-level facts about a mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Topology {
    /// Edges used by exactly one triangle (holes).
    pub open_edges: usize,
    /// Edges used by three or more triangles.
    pub non_manifold_edges: usize,
    /// Edges shared by two triangles that traverse it in the same direction (flipped faces).
    pub inconsistent_edges: usize,
    /// Triangles with a repeated vertex index or zero area.
    pub degenerate_triangles: usize,
}

impl Topology {
    /// Closed, manifold and consistently oriented.
    pub fn is_closed_manifold(&self) -> bool {
        self.open_edges == 0
            && self.non_manifold_edges == 0
            && self.inconsistent_edges == 0
            && self.degenerate_triangles == 0
    }
}

/// The 12 outward triangles of a box whose 8 corners are numbered by bits (x = bit 0,
/// y = bit 1, z = bit 2).
pub const CUBOID_TRIANGLES: [[u32; 3]; 12] = [
    [0, 2, 1],
    [1, 2, 3],
    [4, 5, 6],
    [5, 7, 6],
    [0, 1, 4],
    [1, 5, 4],
    [2, 6, 3],
    [3, 6, 7],
    [0, 4, 2],
    [2, 4, 6],
    [1, 3, 5],
    [3, 7, 5],
];

impl Mesh {
    /// An axis-aligned box from `min_mm` with sides `size_mm`, as 12 outward triangles: the
    /// calibration cuboids of SPEC §2–§3 and the fixtures of tests and benchmarks.
    pub fn cuboid(min_mm: [f64; 3], size_mm: [f64; 3]) -> Mesh {
        let vertices = (0..8)
            .map(|k| [0, 1, 2].map(|axis| min_mm[axis] + size_mm[axis] * ((k >> axis) & 1) as f64))
            .collect();
        Mesh {
            vertices,
            triangles: CUBOID_TRIANGLES.to_vec(),
        }
    }

    pub fn vertex(&self, i: u32) -> Vec3 {
        Vec3::from(self.vertices[i as usize])
    }

    pub fn triangle(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|i| self.vertex(i))
    }

    /// Signed volume enclosed (positive for outward-oriented closed meshes), mm³.
    pub fn signed_volume_mm3(&self) -> f64 {
        let c = self.centroid_of_vertices();
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, d] = self.triangle(t);
                (a - c).dot(&(b - c).cross(&(d - c))) / 6.0
            })
            .sum()
    }

    /// Total triangle area, mm².
    pub fn area_mm2(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle(t);
                (b - a).cross(&(c - a)).norm() / 2.0
            })
            .sum()
    }

    /// Axis-aligned bounding box (min, max), mm; `None` for an empty mesh.
    pub fn aabb(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.vertices.iter().map(|v| Vec3::from(*v));
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), v| (lo.inf(&v), hi.sup(&v))))
    }

    fn centroid_of_vertices(&self) -> Vec3 {
        if self.vertices.is_empty() {
            return Vec3::zeros();
        }
        self.vertices.iter().map(|v| Vec3::from(*v)).sum::<Vec3>() / self.vertices.len() as f64
    }

    /// Counts open, non-manifold and inconsistently oriented edges and degenerate triangles.
    pub fn topology(&self) -> Topology {
        // Per undirected edge: (uses a→b with a<b, uses b→a).
        let mut edges: HashMap<(u32, u32), (u32, u32)> =
            HashMap::with_capacity(self.triangles.len() * 3 / 2);
        let mut degenerate = 0;
        for (t, tri) in self.triangles.iter().enumerate() {
            let [a, b, c] = *tri;
            if a == b || b == c || a == c {
                degenerate += 1;
                continue;
            }
            let [p, q, r] = self.triangle(t);
            if (q - p).cross(&(r - p)).norm_squared() == 0.0 {
                degenerate += 1;
            }
            for (i, j) in [(a, b), (b, c), (c, a)] {
                let e = edges.entry((i.min(j), i.max(j))).or_default();
                if i < j {
                    e.0 += 1;
                } else {
                    e.1 += 1;
                }
            }
        }
        let mut topo = Topology {
            degenerate_triangles: degenerate,
            ..Default::default()
        };
        for (fwd, back) in edges.values() {
            match fwd + back {
                1 => topo.open_edges += 1,
                2 if *fwd != 1 => topo.inconsistent_edges += 1,
                2 => {}
                _ => topo.non_manifold_edges += 1,
            }
        }
        topo
    }

    /// Builds an indexed mesh from a triangle soup, merging vertices with identical coordinates.
    pub fn from_soup(triangles: &[[[f32; 3]; 3]]) -> Mesh {
        let mut index: HashMap<[u32; 3], u32> = HashMap::with_capacity(triangles.len() / 2);
        let mut mesh = Mesh {
            vertices: Vec::new(),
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

    /// The mesh with every vertex mapped by `f`. A map with negative determinant (a mirror)
    /// would turn the faces inside out, so faces are flipped when `mirror` is true.
    pub fn mapped(&self, f: impl Fn(Vec3) -> Vec3, mirror: bool) -> Mesh {
        let vertices = self.vertices.iter().map(|v| {
            let p = f(Vec3::from(*v));
            [p.x, p.y, p.z]
        });
        let triangles = self
            .triangles
            .iter()
            .map(|t| if mirror { [t[0], t[2], t[1]] } else { *t });
        Mesh {
            vertices: vertices.collect(),
            triangles: triangles.collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube as 12 outward triangles.
    pub fn cube() -> Mesh {
        Mesh::cuboid([0.0; 3], [1.0; 3])
    }

    #[test]
    fn cube_is_closed_with_unit_volume() {
        let m = cube();
        assert!(m.topology().is_closed_manifold(), "{:?}", m.topology());
        assert!((m.signed_volume_mm3() - 1.0).abs() < 1e-12);
        assert!((m.area_mm2() - 6.0).abs() < 1e-12);
    }

    #[test]
    fn topology_finds_holes_flips_and_fans() {
        let mut m = cube();
        m.triangles.pop();
        assert_eq!(m.topology().open_edges, 3);
        let mut m = cube();
        m.triangles[0] = [0, 1, 2];
        assert!(m.topology().inconsistent_edges > 0);
        let mut m = cube();
        m.triangles.push([0, 2, 1]);
        assert!(m.topology().non_manifold_edges > 0);
        let mut m = cube();
        m.triangles.push([0, 0, 1]);
        assert_eq!(m.topology().degenerate_triangles, 1);
    }
}
