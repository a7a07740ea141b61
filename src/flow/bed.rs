//! The solid that the flow sees: every capsule of a packing in world coordinates, the
//! container, and what Carman–Kozeny needs of the bodies (volume and surface).
//!
//! A [`Bed`] is plain data built from a [`Packing`] (what `aggfab pack -o` writes, or a LAMMPS
//! run read back), so the flow never depends on how the packing was made.

use crate::dem::Packing;
use crate::error::{Error, Result};
use crate::geometry::{Capsule, Resolution, Vec3};
use serde::Serialize;

/// A capsule in world coordinates, m, and the body it belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BedCapsule {
    pub a_m: [f64; 3],
    pub b_m: [f64; 3],
    pub radius_m: f64,
    pub body: u32,
}

impl BedCapsule {
    /// Squared distance from `p` to the axis segment, m².
    #[inline]
    pub fn axis_distance2(&self, p: [f64; 3]) -> f64 {
        let ab = [0, 1, 2].map(|k| self.b_m[k] - self.a_m[k]);
        let ap = [0, 1, 2].map(|k| p[k] - self.a_m[k]);
        let len2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
        let t = if len2 > 0.0 {
            ((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = [0, 1, 2].map(|k| ap[k] - t * ab[k]);
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    }

    /// Whether `p` is inside (closed: on the surface counts as inside).
    #[inline]
    pub fn contains(&self, p: [f64; 3]) -> bool {
        self.axis_distance2(p) <= self.radius_m * self.radius_m
    }

    /// Axis-aligned bounding box (min, max), m.
    pub fn aabb(&self) -> ([f64; 3], [f64; 3]) {
        let r = self.radius_m;
        (
            [0, 1, 2].map(|k| self.a_m[k].min(self.b_m[k]) - r),
            [0, 1, 2].map(|k| self.a_m[k].max(self.b_m[k]) + r),
        )
    }
}

/// One body: its volume and surface (of the union of its capsules) and its capsules.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BedBody {
    pub volume_m3: f64,
    pub surface_m2: f64,
    /// `Bed::capsules[first..first + count]`.
    pub first: u32,
    pub count: u32,
    /// Bounding box, m.
    pub lo_m: [f64; 3],
    pub hi_m: [f64; 3],
}

/// The packing as the flow sees it.
///
/// Invariants: ≥ 1 body; every capsule finite with radius > 0; the container's axis is the
/// z axis through x = y = 0, its radius > 0; `floor_z_m < top_z_m`.
#[derive(Clone, Debug, Serialize)]
pub struct Bed {
    pub capsules: Vec<BedCapsule>,
    pub bodies: Vec<BedBody>,
    /// Container radius, m.
    pub radius_m: f64,
    pub floor_z_m: f64,
    /// Top of the packing (highest capsule surface), m.
    pub top_z_m: f64,
    /// Smallest capsule diameter, m.
    pub dp_min_m: f64,
}

impl Bed {
    /// The bed of a packing. `what` names the packing file for error messages.
    pub fn from_packing(p: &Packing, what: &str) -> Result<Bed> {
        if p.bodies.is_empty() {
            return Err(Error::input(
                what,
                "the packing has no bodies",
                "give a packing written by `aggfab pack -o FILE.json`",
            ));
        }
        let c = &p.container;
        if !(c.radius_m.is_finite() && c.radius_m > 0.0 && c.floor_z_m.is_finite()) {
            return Err(Error::input(
                format!("{what}: container"),
                format!(
                    "radius_m {} / floor_z_m {} are not a usable cylinder",
                    c.radius_m, c.floor_z_m
                ),
                "give a packing written by `aggfab pack -o FILE.json`",
            ));
        }
        // One surface per template (from its first body), scaled by each body's size: the union's
        // surface by the same quadrature as the geometry metrics.
        let mut template_surface: Vec<Option<(f64, f64)>> = vec![None; p.templates.len().max(1)];
        let mut capsules = Vec::new();
        let mut bodies = Vec::with_capacity(p.bodies.len());
        for (i, b) in p.bodies.iter().enumerate() {
            if b.capsules.is_empty() {
                return Err(Error::input(
                    format!("{what}: body {i}"),
                    "has no capsules",
                    "give a complete packing",
                ));
            }
            let first = capsules.len() as u32;
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for (k, wc) in b.capsules.iter().enumerate() {
                let cap = BedCapsule {
                    a_m: [wc.a_m.x, wc.a_m.y, wc.a_m.z],
                    b_m: [wc.b_m.x, wc.b_m.y, wc.b_m.z],
                    radius_m: wc.radius_m,
                    body: i as u32,
                };
                let finite = cap.a_m.iter().chain(&cap.b_m).all(|v| v.is_finite());
                if !finite || !(cap.radius_m.is_finite() && cap.radius_m > 0.0) {
                    return Err(Error::input(
                        format!("{what}: body {i} capsule {k}"),
                        "has a non-finite coordinate or a radius that is not positive",
                        "give a packing written by `aggfab pack -o FILE.json`",
                    ));
                }
                let (l, h) = cap.aabb();
                for a in 0..3 {
                    lo[a] = lo[a].min(l[a]);
                    hi[a] = hi[a].max(h[a]);
                }
                capsules.push(cap);
            }
            let t = (b.template as usize).min(template_surface.len() - 1);
            let (s_ref, scale_ref) = *template_surface[t]
                .get_or_insert_with(|| (union_surface_m2(&capsules[first as usize..]), b.scale));
            let s = s_ref * (b.scale / scale_ref).powi(2);
            bodies.push(BedBody {
                volume_m3: b.volume_m3,
                surface_m2: s,
                first,
                count: b.capsules.len() as u32,
                lo_m: lo,
                hi_m: hi,
            });
        }
        let top = capsules
            .iter()
            .map(|c| c.a_m[2].max(c.b_m[2]) + c.radius_m)
            .fold(f64::NEG_INFINITY, f64::max);
        let dp_min = 2.0
            * capsules
                .iter()
                .map(|c| c.radius_m)
                .fold(f64::INFINITY, f64::min);
        if top <= c.floor_z_m {
            return Err(Error::input(
                what,
                "every body lies below the container floor",
                "give a packing written by `aggfab pack -o FILE.json`",
            ));
        }
        Ok(Bed {
            capsules,
            bodies,
            radius_m: c.radius_m,
            floor_z_m: c.floor_z_m,
            top_z_m: top,
            dp_min_m: dp_min,
        })
    }

    /// Bed height above the floor, m.
    pub fn height_m(&self) -> f64 {
        self.top_z_m - self.floor_z_m
    }

    /// `6 ΣV / ΣS`: the diameter Carman–Kozeny needs, `Ψ·d_eq` for equal bodies (Ψ d_eq =
    /// 6V/S), the surface-weighted (Sauter) form for mixed sizes. m.
    pub fn specific_surface_diameter_m(&self) -> f64 {
        let v: f64 = self.bodies.iter().map(|b| b.volume_m3).sum();
        let s: f64 = self.bodies.iter().map(|b| b.surface_m2).sum();
        6.0 * v / s
    }

    /// Mean volume-equivalent diameter, m, and the mean sphericity `Ψ = π^{1/3}(6V)^{2/3}/S`.
    pub fn equivalent_diameter_and_sphericity(&self) -> (f64, f64) {
        let n = self.bodies.len() as f64;
        let v = self.bodies.iter().map(|b| b.volume_m3).sum::<f64>() / n;
        let psi = self
            .bodies
            .iter()
            .map(|b| {
                std::f64::consts::PI.cbrt() * (6.0 * b.volume_m3).powf(2.0 / 3.0) / b.surface_m2
            })
            .sum::<f64>()
            / n;
        ((6.0 * v / std::f64::consts::PI).cbrt(), psi)
    }
}

/// Surface of the union of world capsules (m), by the geometry module's surface quadrature.
fn union_surface_m2(caps: &[BedCapsule]) -> f64 {
    let body = caps[0].body;
    let mm: Vec<Capsule> = caps
        .iter()
        .take_while(|c| c.body == body)
        .map(|c| {
            Capsule::new(
                Vec3::from(c.a_m) * 1e3,
                Vec3::from(c.b_m) * 1e3,
                c.radius_m * 1e3,
            )
        })
        .collect();
    let r_min = mm.iter().map(|c| c.radius_mm).fold(f64::INFINITY, f64::min);
    crate::geometry::metrics::integrate_union(&mm, Resolution::Standard.quadrature(r_min))
        .surface_mm2
        * 1e-6
}

/// A uniform grid of capsule indices for point queries ("is this point inside an aggregate?").
#[derive(Clone, Debug)]
pub struct CapsuleGrid {
    lo: [f64; 3],
    cell_m: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl CapsuleGrid {
    /// Indexes `capsules`; cells of about the largest capsule diameter.
    pub fn new(capsules: &[BedCapsule]) -> CapsuleGrid {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut r_max: f64 = 0.0;
        for c in capsules {
            let (l, h) = c.aabb();
            for a in 0..3 {
                lo[a] = lo[a].min(l[a]);
                hi[a] = hi[a].max(h[a]);
            }
            r_max = r_max.max(c.radius_m);
        }
        if capsules.is_empty() {
            return CapsuleGrid {
                lo: [0.0; 3],
                cell_m: 1.0,
                dims: [1, 1, 1],
                start: vec![0, 0],
                items: vec![],
            };
        }
        let span = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
        // At least the largest diameter, and no more than ~2 million cells.
        let cell_m = (2.0 * r_max).max(span / 128.0);
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell_m).floor() as usize + 1).max(1));
        let ncell = dims[0] * dims[1] * dims[2];
        let cell_range = |c: &BedCapsule| {
            let (l, h) = c.aabb();
            let f = |v: f64, a: usize| {
                (((v - lo[a]) / cell_m).floor().max(0.0) as usize).min(dims[a] - 1)
            };
            (
                [f(l[0], 0), f(l[1], 1), f(l[2], 2)],
                [f(h[0], 0), f(h[1], 1), f(h[2], 2)],
            )
        };
        let mut count = vec![0u32; ncell + 1];
        for c in capsules {
            let (a, b) = cell_range(c);
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        count[(z * dims[1] + y) * dims[0] + x + 1] += 1;
                    }
                }
            }
        }
        for i in 0..ncell {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[ncell] as usize];
        for (k, c) in capsules.iter().enumerate() {
            let (a, b) = cell_range(c);
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        let cell = (z * dims[1] + y) * dims[0] + x;
                        items[fill[cell] as usize] = k as u32;
                        fill[cell] += 1;
                    }
                }
            }
        }
        CapsuleGrid {
            lo,
            cell_m,
            dims,
            start: count,
            items,
        }
    }

    /// Indices of the capsules that may contain `p`.
    #[inline]
    pub fn candidates(&self, p: [f64; 3]) -> &[u32] {
        let mut idx = [0usize; 3];
        for a in 0..3 {
            let v = (p[a] - self.lo[a]) / self.cell_m;
            if !(v >= 0.0) || v >= self.dims[a] as f64 {
                return &[];
            }
            idx[a] = v as usize;
        }
        let cell = (idx[2] * self.dims[1] + idx[1]) * self.dims[0] + idx[0];
        &self.items[self.start[cell] as usize..self.start[cell + 1] as usize]
    }

    /// Whether `p` is inside any of `capsules` (the ones this grid indexes).
    #[inline]
    pub fn inside(&self, capsules: &[BedCapsule], p: [f64; 3]) -> bool {
        self.candidates(p)
            .iter()
            .any(|&k| capsules[k as usize].contains(p))
    }
}

/// Reads `aggfab pack -o` JSON into a packing and its bed.
pub fn load_packing(path: &std::path::Path) -> Result<(Packing, Bed)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable(path, &e))?;
    let packing: Packing = serde_json::from_str(&text).map_err(|e| {
        Error::input(
            path.display().to_string(),
            format!("is not a packing ({e})"),
            "give the JSON that `aggfab pack -o FILE.json` writes",
        )
    })?;
    let bed = Bed::from_packing(&packing, &path.display().to_string())?;
    Ok((packing, bed))
}
