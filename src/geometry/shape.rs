//! Aggregate shapes: clusters of capsules, built in their print pose (SPEC §1).
//!
//! Every built-in shape is made of identical capsules of diameter `dp` and aspect ratio
//! `AR = L/dp`, with `L` the capsule's overall length including both caps. Shapes are built
//! directly in the **print frame**: millimetres, the bed is `z = 0` (the lowest point of the part
//! touches it), the part is centred on the z axis, and the print direction PD (the axis along
//! which layers stack) is `+z`. [`Shape::pd`] records PD in the shape's own frame so that a
//! re-oriented or custom part still carries it.

use super::{Capsule, Vec3};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The kinds of aggregate aggfab builds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    /// One capsule with AR 1.
    Sphere,
    /// Four capsules from the centroid of a regular tetrahedron to its vertices.
    Tetrapod,
    /// An "H" of three capsules whose one outer leg is turned 90° about the central axis.
    Dolos,
    /// Six capsules on the edges of a regular tetrahedron, cap centres at the vertices.
    Tetrahedron,
    /// Three mutually perpendicular capsules crossing at their centres (jack, hexapod).
    Star,
    /// Two perpendicular capsules crossing at their centres.
    Cross,
    /// Any list of capsules from a JSON file.
    Custom,
}

impl ShapeKind {
    /// All kinds built from parameters (everything but `custom`).
    pub const BUILT_IN: [ShapeKind; 6] = [
        ShapeKind::Sphere,
        ShapeKind::Tetrapod,
        ShapeKind::Dolos,
        ShapeKind::Tetrahedron,
        ShapeKind::Star,
        ShapeKind::Cross,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Sphere => "sphere",
            ShapeKind::Tetrapod => "tetrapod",
            ShapeKind::Dolos => "dolos",
            ShapeKind::Tetrahedron => "tetrahedron",
            ShapeKind::Star => "star",
            ShapeKind::Cross => "cross",
            ShapeKind::Custom => "custom",
        }
    }

    /// How the part sits on the bed; recorded with every shape.
    pub fn pose_description(self) -> &'static str {
        match self {
            ShapeKind::Sphere => "sphere resting on the bed",
            ShapeKind::Tetrapod => "three arms down to the bed, the fourth arm vertical (+z)",
            ShapeKind::Dolos => {
                "central capsule along x, both outer legs tilted 45° about x so their lower tips touch the bed"
            }
            ShapeKind::Tetrahedron => {
                "one face on the bed: three capsules horizontal, three rising to the apex on +z"
            }
            ShapeKind::Star => "body diagonal (1,1,1) vertical: three capsule tips on the bed",
            ShapeKind::Cross => "flat on the bed, capsules along x and y",
            ShapeKind::Custom => "as given in the capsule file",
        }
    }
}

impl fmt::Display for ShapeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ShapeKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let kind = match s.to_ascii_lowercase().as_str() {
            "sphere" => ShapeKind::Sphere,
            "tetrapod" => ShapeKind::Tetrapod,
            "dolos" | "dolosse" => ShapeKind::Dolos,
            "tetrahedron" => ShapeKind::Tetrahedron,
            "star" | "jack" | "hexapod" => ShapeKind::Star,
            "cross" => ShapeKind::Cross,
            "custom" => ShapeKind::Custom,
            _ => {
                return Err(Error::input(
                    "shape kind",
                    format!("unknown kind '{s}'"),
                    "use one of sphere, tetrapod, dolos, tetrahedron, star, cross, custom",
                ));
            }
        };
        Ok(kind)
    }
}

/// An aggregate: a union of capsules in its print pose.
///
/// Invariants: at least one capsule, every capsule valid ([`Capsule::validate`]), `pd` a unit
/// vector. For built-in kinds all capsules share `dp_mm` and `ar`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Shape {
    pub kind: ShapeKind,
    pub capsules: Vec<Capsule>,
    /// Capsule aspect ratio `L/dp`; `None` for custom shapes whose capsules differ.
    pub ar: Option<f64>,
    /// Capsule diameter, mm (custom shapes: the largest capsule diameter).
    pub dp_mm: f64,
    /// Tetrahedron only: vertex-to-vertex edge length of the capsule axes, mm.
    pub edge_mm: Option<f64>,
    /// Print direction (build axis) as a unit vector in the shape's frame.
    pub pd: [f64; 3],
    /// How the part sits on the bed.
    pub pose: String,
}

impl Shape {
    /// Builds a built-in kind from its capsule aspect ratio and diameter.
    ///
    /// `ar ≥ 1` (AR 1 gives coincident cap centres: sphere-like clusters), `dp_mm > 0`.
    pub fn build(kind: ShapeKind, ar: f64, dp_mm: f64) -> Result<Shape> {
        if !ar.is_finite() || ar < 1.0 {
            return Err(Error::input(
                "--ar",
                format!("aspect ratio {ar} is below 1 (L/dp with L including both caps)"),
                "give AR >= 1 (1 is a sphere)",
            ));
        }
        crate::error::require_positive("--dp", dp_mm, "mm")?;
        let r = dp_mm / 2.0;
        let axis = (ar - 1.0) * dp_mm;
        let capsules = match kind {
            ShapeKind::Sphere => {
                if (ar - 1.0).abs() > 1e-12 {
                    return Err(Error::input(
                        "--ar",
                        format!("a sphere has AR 1, not {ar}"),
                        "drop --ar, or use a tetrapod/star for elongated shapes",
                    ));
                }
                vec![Capsule::new(
                    Vec3::new(0.0, 0.0, r),
                    Vec3::new(0.0, 0.0, r),
                    r,
                )]
            }
            ShapeKind::Tetrapod => tetrapod(axis, r),
            ShapeKind::Dolos => dolos(axis, r),
            ShapeKind::Tetrahedron => tetrahedron(axis, r),
            ShapeKind::Star => star(axis, r),
            ShapeKind::Cross => cross(axis, r),
            ShapeKind::Custom => {
                return Err(Error::input(
                    "shape kind",
                    "custom shapes are read from a capsule file, not built from AR and dp",
                    "pass --capsules FILE.json",
                ));
            }
        };
        Ok(Shape {
            kind,
            capsules,
            ar: Some(ar),
            dp_mm,
            edge_mm: (kind == ShapeKind::Tetrahedron).then_some(axis),
            pd: [0.0, 0.0, 1.0],
            pose: kind.pose_description().to_string(),
        })
    }

    /// A custom shape from explicit capsules (validated, exact duplicates removed).
    pub fn custom(capsules: Vec<Capsule>, pd: [f64; 3]) -> Result<Shape> {
        if capsules.is_empty() {
            return Err(Error::input(
                "capsules",
                "the list is empty",
                "give at least one capsule",
            ));
        }
        for (i, c) in capsules.iter().enumerate() {
            c.validate(&format!("capsules[{i}]"))?;
        }
        let pd = unit_pd(pd)?;
        let mut unique: Vec<Capsule> = Vec::with_capacity(capsules.len());
        for c in capsules {
            let reversed = Capsule {
                a_mm: c.b_mm,
                b_mm: c.a_mm,
                radius_mm: c.radius_mm,
            };
            if !unique.iter().any(|u| *u == c || *u == reversed) {
                unique.push(c);
            }
        }
        let dp_mm = unique.iter().map(|c| 2.0 * c.radius_mm).fold(0.0, f64::max);
        let first_ar = unique[0].aspect_ratio();
        let same = unique.iter().all(|c| {
            (2.0 * c.radius_mm - dp_mm).abs() <= 1e-9 * dp_mm
                && (c.aspect_ratio() - first_ar).abs() <= 1e-9 * first_ar
        });
        Ok(Shape {
            kind: ShapeKind::Custom,
            capsules: unique,
            ar: same.then_some(first_ar),
            dp_mm,
            edge_mm: None,
            pd,
            pose: ShapeKind::Custom.pose_description().to_string(),
        })
    }

    /// The shape scaled uniformly about the origin by `s` (the pose stays on the bed for
    /// built-in shapes because they are built with the bed at z = 0 through the origin).
    pub fn scaled(&self, s: f64) -> Shape {
        let mut out = self.clone();
        out.capsules = self.capsules.iter().map(|c| c.map(|p| p * s, s)).collect();
        out.dp_mm *= s;
        out.edge_mm = self.edge_mm.map(|e| e * s);
        out
    }

    /// Exact axis-aligned bounding box of the union (min, max), mm.
    pub fn aabb(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for c in &self.capsules {
            let (a, b) = c.aabb();
            lo = lo.inf(&a);
            hi = hi.sup(&b);
        }
        (lo, hi)
    }

    /// Signed distance to the union's surface (negative inside), mm; a 1-Lipschitz lower
    /// bound of the true distance inside and exact outside.
    pub fn sdf(&self, p: &Vec3) -> f64 {
        self.capsules
            .iter()
            .map(|c| c.sdf(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// Smallest capsule radius, mm: sets the scale of the finest feature.
    pub fn min_radius_mm(&self) -> f64 {
        self.capsules
            .iter()
            .map(|c| c.radius_mm)
            .fold(f64::INFINITY, f64::min)
    }
}

/// Validates and normalises a print direction.
pub fn unit_pd(pd: [f64; 3]) -> Result<[f64; 3]> {
    let v = Vec3::from(pd);
    let n = v.norm();
    if !n.is_finite() || n < 1e-12 {
        return Err(Error::input(
            "pd",
            format!("print direction {pd:?} is not a non-zero finite vector"),
            "give PD as three numbers, e.g. 0,0,1",
        ));
    }
    let u = v / n;
    Ok([u.x, u.y, u.z])
}

/// Regular-tetrahedron directions with one vertex on +z and a base vertex on the +x side.
fn tetra_directions() -> [Vec3; 4] {
    let s = (8.0f64).sqrt() / 3.0;
    let dir = |az_deg: f64| {
        let az = az_deg.to_radians();
        Vec3::new(s * az.cos(), s * az.sin(), -1.0 / 3.0)
    };
    [Vec3::new(0.0, 0.0, 1.0), dir(0.0), dir(120.0), dir(240.0)]
}

fn tetrapod(axis: f64, r: f64) -> Vec<Capsule> {
    let dirs = tetra_directions();
    // The three lower arm tips sit at z = centroid − axis/3; lift so the caps touch z = 0.
    let centre = Vec3::new(0.0, 0.0, axis / 3.0 + r);
    dirs.iter()
        .map(|d| Capsule::new(centre, centre + d * axis, r))
        .collect()
}

fn tetrahedron(edge: f64, r: f64) -> Vec<Capsule> {
    // Base triangle at z = r (the three horizontal rods touch the bed), apex above its centroid.
    let circum = edge / 3f64.sqrt();
    let base: Vec<Vec3> = (0..3)
        .map(|k| {
            let az = (k as f64 * 120.0f64).to_radians();
            Vec3::new(circum * az.cos(), circum * az.sin(), r)
        })
        .collect();
    let apex = Vec3::new(0.0, 0.0, r + edge * (2.0f64 / 3.0).sqrt());
    let mut caps = Vec::with_capacity(6);
    for i in 0..3 {
        caps.push(Capsule::new(base[i], base[(i + 1) % 3], r));
    }
    for b in &base {
        caps.push(Capsule::new(*b, apex, r));
    }
    caps
}

fn star(axis: f64, r: f64) -> Vec<Capsule> {
    // Axes along the columns of a rotation taking (1,1,1)/√3 to +z: three tips rest on the bed.
    let rot = rotation_taking_to_z(Vec3::new(1.0, 1.0, 1.0).normalize());
    let h = axis / 2.0;
    let e = [Vec3::x(), Vec3::y(), Vec3::z()].map(|v| rot * v);
    // Lowest points: the three tips at −h·e_i, each e_i has z = 1/√3.
    let centre = Vec3::new(0.0, 0.0, h / 3f64.sqrt() + r);
    e.iter()
        .map(|d| Capsule::new(centre - d * h, centre + d * h, r))
        .collect()
}

fn cross(axis: f64, r: f64) -> Vec<Capsule> {
    let h = axis / 2.0;
    vec![
        Capsule::new(Vec3::new(-h, 0.0, r), Vec3::new(h, 0.0, r), r),
        Capsule::new(Vec3::new(0.0, -h, r), Vec3::new(0.0, h, r), r),
    ]
}

fn dolos(axis: f64, r: f64) -> Vec<Capsule> {
    // The H lies in the plane of the central capsule (x) and the first leg; the second leg is
    // turned 90° about x. Tilting both legs by 45° about x puts their lower tips at equal height.
    let h = axis / 2.0;
    let (s, c) = (
        std::f64::consts::FRAC_1_SQRT_2,
        std::f64::consts::FRAC_1_SQRT_2,
    );
    let leg1 = Vec3::new(0.0, c, s);
    let leg2 = Vec3::new(0.0, -s, c);
    let z0 = h * s + r;
    let p1 = Vec3::new(-h, 0.0, z0);
    let p2 = Vec3::new(h, 0.0, z0);
    vec![
        Capsule::new(p1, p2, r),
        Capsule::new(p1 - leg1 * h, p1 + leg1 * h, r),
        Capsule::new(p2 - leg2 * h, p2 + leg2 * h, r),
    ]
}

/// A proper rotation matrix taking the unit vector `u` onto +z.
pub fn rotation_taking_to_z(u: Vec3) -> nalgebra::Matrix3<f64> {
    nalgebra::Rotation3::rotation_between(&u, &Vec3::z())
        .unwrap_or_else(|| {
            nalgebra::Rotation3::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI)
        })
        .into_inner()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn min_z(s: &Shape) -> f64 {
        s.aabb().0.z
    }

    #[test]
    fn every_kind_rests_on_the_bed() {
        for kind in ShapeKind::BUILT_IN {
            let ar = if kind == ShapeKind::Sphere { 1.0 } else { 4.0 };
            let s = Shape::build(kind, ar, 2.0).unwrap();
            assert!(min_z(&s).abs() < 1e-12, "{kind}: min z {}", min_z(&s));
            for c in &s.capsules {
                assert!(
                    (c.aspect_ratio() - ar).abs() < 1e-9,
                    "{kind}: AR {}",
                    c.aspect_ratio()
                );
            }
        }
    }

    #[test]
    fn study_tetrahedron_has_the_spec_height() {
        // SPEC §1: edge 20 mm, height vertex-to-face 16.33 mm, capsule dp 3 mm.
        let s = Shape::build(ShapeKind::Tetrahedron, 20.0 / 3.0 + 1.0, 3.0).unwrap();
        assert!((s.edge_mm.unwrap() - 20.0).abs() < 1e-9);
        let apex_z = s
            .capsules
            .iter()
            .map(|c| c.a_mm[2].max(c.b_mm[2]))
            .fold(0.0, f64::max);
        assert!(
            (apex_z - 1.5 - 16.33).abs() < 0.005,
            "height {}",
            apex_z - 1.5
        );
        // Three horizontal rods.
        let horizontal = s
            .capsules
            .iter()
            .filter(|c| (c.a_mm[2] - c.b_mm[2]).abs() < 1e-12)
            .count();
        assert_eq!(horizontal, 3);
    }

    #[test]
    fn star_arms_are_perpendicular_and_dolos_legs_cross_the_central_caps() {
        let s = Shape::build(ShapeKind::Star, 3.0, 1.0).unwrap();
        let d: Vec<Vec3> = s
            .capsules
            .iter()
            .map(|c| (c.b() - c.a()).normalize())
            .collect();
        for i in 0..3 {
            for j in i + 1..3 {
                assert!(d[i].dot(&d[j]).abs() < 1e-12);
            }
        }
        let dol = Shape::build(ShapeKind::Dolos, 5.0, 1.0).unwrap();
        let central = dol.capsules[0];
        for (leg, cap) in [
            (dol.capsules[1], central.a()),
            (dol.capsules[2], central.b()),
        ] {
            let mid = (leg.a() + leg.b()) / 2.0;
            assert!((mid - cap).norm() < 1e-12);
        }
        let l1 = (dol.capsules[1].b() - dol.capsules[1].a()).normalize();
        let l2 = (dol.capsules[2].b() - dol.capsules[2].a()).normalize();
        assert!(
            l1.dot(&l2).abs() < 1e-12,
            "outer legs turned 90° to each other"
        );
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(Shape::build(ShapeKind::Tetrapod, 0.5, 1.0).is_err());
        assert!(Shape::build(ShapeKind::Tetrapod, 2.0, -1.0).is_err());
        assert!(Shape::build(ShapeKind::Tetrapod, f64::NAN, 1.0).is_err());
        assert!(Shape::build(ShapeKind::Sphere, 2.0, 1.0).is_err());
        assert!(Shape::custom(vec![], [0.0, 0.0, 1.0]).is_err());
        assert!("blob".parse::<ShapeKind>().is_err());
    }
}
