//! Convex-hull volume of a union of capsules.
//!
//! A capsule is the Minkowski sum of its axis segment and a ball, so for capsules of one radius
//! `r` the hull of the union is `P ⊕ rB`, with `P` the convex hull of the cap centres. Steiner's
//! formula then gives the volume exactly: `V(P ⊕ rB) = V + A·r + M·r² + 4/3·π·r³`, with `V`, `A`
//! the volume and area of `P` and `M = Σ_edges ℓ_e·ψ_e / 2` (ψ_e: the angle between the normals
//! of the two faces at edge e). Flat and linear `P` (a cross, a single capsule) use the
//! same formula's lower-dimensional forms. Capsules of different radii fall back to the hull
//! of dense point samples of the end spheres (an inscribed polytope: a small underestimate,
//! below 0.1 % at the 642 points per sphere used).

use super::{Capsule, Vec3};
use parry3d_f64::math::Vector3 as PVec;
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// Volume of the convex hull of the union of `capsules`, mm³.
pub fn hull_volume_mm3(capsules: &[Capsule]) -> f64 {
    let r0 = capsules[0].radius_mm;
    let same_radius = capsules
        .iter()
        .all(|c| (c.radius_mm - r0).abs() <= 1e-9 * r0);
    if same_radius {
        let points: Vec<Vec3> = capsules.iter().flat_map(|c| [c.a(), c.b()]).collect();
        steiner_volume(&points, r0)
    } else {
        sampled_hull_volume(capsules)
    }
}

/// Volume of `hull(points) ⊕ ball(r)`.
pub fn steiner_volume(points: &[Vec3], r: f64) -> f64 {
    let ball = 4.0 / 3.0 * PI * r * r * r;
    let centroid = points.iter().sum::<Vec3>() / points.len() as f64;
    let extent = points
        .iter()
        .map(|p| (p - centroid).norm())
        .fold(0.0, f64::max);
    if extent <= 1e-12 * r.max(1e-300) {
        return ball;
    }
    let tol = 1e-9 * extent;
    // Principal directions of the point cloud decide the dimension of P.
    let mut cov = nalgebra::Matrix3::zeros();
    for p in points {
        let d = p - centroid;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let axes: Vec<Vec3> = order
        .iter()
        .map(|&k| eig.eigenvectors.column(k).into_owned())
        .collect();
    let spread = |axis: &Vec3| {
        let (lo, hi) = points
            .iter()
            .map(|p| (p - centroid).dot(axis))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        hi - lo
    };
    if spread(&axes[1]) <= tol {
        // A segment: a cylinder plus the ball.
        return PI * r * r * spread(&axes[0]) + ball;
    }
    if spread(&axes[2]) <= tol {
        let flat: Vec<[f64; 2]> = points
            .iter()
            .map(|p| [(p - centroid).dot(&axes[0]), (p - centroid).dot(&axes[1])])
            .collect();
        let (area, perimeter) = polygon_hull_area_perimeter(&flat);
        return 2.0 * area * r + PI / 2.0 * perimeter * r * r + ball;
    }
    let pts: Vec<PVec> = points.iter().map(|p| PVec::new(p.x, p.y, p.z)).collect();
    let Ok((verts, tris)) = parry3d_f64::transformation::try_convex_hull(&pts) else {
        // Nearly flat clouds can defeat quickhull; the sampled hull is a safe fallback.
        return sampled_points_hull(points, r);
    };
    let v: Vec<Vec3> = verts.iter().map(|p| Vec3::new(p.x, p.y, p.z)).collect();
    let mut volume = 0.0;
    let mut area = 0.0;
    let mut normals = Vec::with_capacity(tris.len());
    // Ordered, so the sum over edges below is the same in every run (a HashMap's random
    // iteration order changed the last bits of the hull volume between runs).
    let mut edges: BTreeMap<(u32, u32), Vec<usize>> = BTreeMap::new();
    for (t, tri) in tris.iter().enumerate() {
        let (a, b, c) = (v[tri[0] as usize], v[tri[1] as usize], v[tri[2] as usize]);
        let cr = (b - a).cross(&(c - a));
        volume += (a - centroid).dot(&(b - centroid).cross(&(c - centroid))) / 6.0;
        area += cr.norm() / 2.0;
        normals.push(cr.normalize());
        for k in 0..3 {
            let (i, j) = (tri[k], tri[(k + 1) % 3]);
            edges.entry((i.min(j), i.max(j))).or_default().push(t);
        }
    }
    let mut mean_width_term = 0.0;
    for ((i, j), faces) in &edges {
        if let [f1, f2] = faces.as_slice() {
            let angle = normals[*f1].dot(&normals[*f2]).clamp(-1.0, 1.0).acos();
            mean_width_term += (v[*i as usize] - v[*j as usize]).norm() * angle / 2.0;
        }
    }
    volume.abs() + area * r + mean_width_term * r * r + ball
}

/// Area and perimeter of the convex hull of planar points (Andrew's monotone chain).
fn polygon_hull_area_perimeter(points: &[[f64; 2]]) -> (f64, f64) {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        let d = if p.len() == 2 {
            ((p[1][0] - p[0][0]).powi(2) + (p[1][1] - p[0][1]).powi(2)).sqrt()
        } else {
            0.0
        };
        return (0.0, 2.0 * d);
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let n = hull.len();
    let (mut area, mut perim) = (0.0, 0.0);
    for k in 0..n {
        let (a, b) = (hull[k], hull[(k + 1) % n]);
        area += a[0] * b[1] - b[0] * a[1];
        perim += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    }
    (area.abs() / 2.0, perim)
}

/// Unit directions spread evenly over the sphere (a Fibonacci lattice).
fn sphere_directions(n: usize) -> Vec<Vec3> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * k as f64;
            Vec3::new(rho * phi.cos(), rho * phi.sin(), z)
        })
        .collect()
}

fn sampled_hull_volume(capsules: &[Capsule]) -> f64 {
    let dirs = sphere_directions(642);
    let mut pts = Vec::new();
    for c in capsules {
        for centre in [c.a(), c.b()] {
            pts.extend(dirs.iter().map(|d| centre + d * c.radius_mm));
        }
    }
    hull_of_points(&pts)
}

fn sampled_points_hull(points: &[Vec3], r: f64) -> f64 {
    let dirs = sphere_directions(642);
    let pts: Vec<Vec3> = points
        .iter()
        .flat_map(|c| dirs.iter().map(move |d| c + d * r))
        .collect();
    hull_of_points(&pts)
}

fn hull_of_points(points: &[Vec3]) -> f64 {
    let pts: Vec<PVec> = points.iter().map(|p| PVec::new(p.x, p.y, p.z)).collect();
    match parry3d_f64::transformation::try_convex_hull(&pts) {
        Ok((verts, tris)) => {
            let c = points.iter().sum::<Vec3>() / points.len() as f64;
            tris.iter()
                .map(|t| {
                    let [a, b, d] = t.map(|i| {
                        Vec3::new(
                            verts[i as usize].x,
                            verts[i as usize].y,
                            verts[i as usize].z,
                        ) - c
                    });
                    a.dot(&b.cross(&d)) / 6.0
                })
                .sum::<f64>()
                .abs()
        }
        Err(_) => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steiner_matches_closed_forms() {
        let r = 0.7;
        let ball = 4.0 / 3.0 * PI * r * r * r;
        // Point → ball.
        assert!((steiner_volume(&[Vec3::zeros()], r) - ball).abs() < 1e-12);
        // Segment → capsule.
        let seg = [Vec3::zeros(), Vec3::new(3.0, 0.0, 0.0)];
        assert!((steiner_volume(&seg, r) - (PI * r * r * 3.0 + ball)).abs() < 1e-9);
        // Unit square → slab + quarter cylinders on the edges + ball.
        let sq = [
            Vec3::zeros(),
            Vec3::x(),
            Vec3::y(),
            Vec3::new(1.0, 1.0, 0.0),
        ];
        let expected = 2.0 * r + PI / 2.0 * 4.0 * r * r + ball;
        assert!((steiner_volume(&sq, r) - expected).abs() < 1e-9);
        // Cube of side s: s³ + 6s²r + 3πs r² + 4/3πr³.
        let s = 2.0;
        let cube: Vec<Vec3> = (0..8)
            .map(|k| Vec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64) * s)
            .collect();
        let expected = s * s * s + 6.0 * s * s * r + 3.0 * PI * s * r * r + ball;
        assert!((steiner_volume(&cube, r) / expected - 1.0).abs() < 1e-12);
    }

    #[test]
    fn sampled_hull_is_close_to_exact_for_one_radius() {
        let c = [
            Capsule::new(Vec3::zeros(), Vec3::new(4.0, 1.0, 0.0), 1.0),
            Capsule::new(Vec3::zeros(), Vec3::new(0.0, 3.0, 2.0), 1.0),
        ];
        let exact = hull_volume_mm3(&c);
        let sampled = sampled_hull_volume(&c);
        assert!(sampled <= exact * (1.0 + 1e-9));
        assert!(sampled / exact > 0.995, "{sampled} vs {exact}");
    }
}
