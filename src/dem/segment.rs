//! Capsule–capsule contact geometry: closest points of two axis segments (SPEC §4, Lumelsky's
//! algorithm in the clamped form of Ericson, *Real-Time Collision Detection* §5.1.9), robust for
//! parallel, crossing, degenerate (point) and coincident segments, and the study's rule for
//! near-parallel axes.

use super::Vec3;

/// Axes within this angle are treated as parallel (SPEC §4: 2°).
pub const PARALLEL_ANGLE_DEG: f64 = 2.0;
/// `sin²(2°)`: the parallel test on `|d1 × d2|² / (|d1|²|d2|²)`.
pub(crate) const SIN2_PARALLEL: f64 = 0.001_217_974_870_087_876_3;

/// Where two capsules touch.
#[derive(Clone, Copy, Debug)]
pub struct SegmentContact {
    /// Shortest distance between the axes, m.
    pub distance: f64,
    /// Unit normal from capsule i towards capsule j.
    pub normal: Vec3,
    /// Contact point: the midpoint of the shortest segment between the axes, or, for axes
    /// within 2° of parallel, the middle of their overlapping parallel section.
    pub point: Vec3,
    /// True when the parallel rule placed the point.
    pub parallel: bool,
}

/// Closest-point parameters `(s, t)` on `p1 + s·d1` and `p2 + t·d2`, both in [0, 1].
#[inline]
pub fn closest_parameters(p1: &Vec3, d1: &Vec3, p2: &Vec3, d2: &Vec3) -> (f64, f64) {
    const EPS: f64 = 1e-300;
    let r = p1 - p2;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(&r);
    if a <= EPS && e <= EPS {
        return (0.0, 0.0);
    }
    if a <= EPS {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(&r);
    if e <= EPS {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    // Parallel (denom ≈ 0): any s works; take s = 0 and let the clamping below pick t.
    let mut s = if denom > 1e-14 * a * e {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

/// Contact geometry of the axes `a1–b1` and `a2–b2`, or `None` when they are farther apart
/// than `reach` (the sum of the radii).
///
/// `fallback` is the direction used for the normal when the axes touch or cross (distance
/// ≈ 0): usually from body i's centre of mass to body j's.
#[inline]
pub fn segment_contact(
    a1: &Vec3,
    b1: &Vec3,
    a2: &Vec3,
    b2: &Vec3,
    reach: f64,
    fallback: &Vec3,
) -> Option<SegmentContact> {
    segment_contact_or_gap(a1, b1, a2, b2, reach, fallback).ok()
}

/// [`segment_contact`], with the squared distance of the axes, m², when they are apart.
#[inline]
pub fn segment_contact_or_gap(
    a1: &Vec3,
    b1: &Vec3,
    a2: &Vec3,
    b2: &Vec3,
    reach: f64,
    fallback: &Vec3,
) -> Result<SegmentContact, f64> {
    let d1 = b1 - a1;
    let d2 = b2 - a2;
    let (s, t) = closest_parameters(a1, &d1, a2, &d2);
    let c1 = a1 + d1 * s;
    let c2 = a2 + d2 * t;
    let gap = c2 - c1;
    let dist2 = gap.norm_squared();
    if dist2 >= reach * reach {
        return Err(dist2);
    }
    let distance = dist2.sqrt();
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let cross2 = d1.cross(&d2).norm_squared();
    if a > 0.0 && e > 0.0 && cross2 < SIN2_PARALLEL * a * e {
        // Parallel rule: the overlap of the projections of segment 2 on axis 1.
        let sa = (a2 - a1).dot(&d1) / a;
        let sb = (b2 - a1).dot(&d1) / a;
        let lo = sa.min(sb).max(0.0);
        let hi = sa.max(sb).min(1.0);
        if lo <= hi {
            let m1 = a1 + d1 * (0.5 * (lo + hi));
            let tm = ((m1 - a2).dot(&d2) / e).clamp(0.0, 1.0);
            let m2 = a2 + d2 * tm;
            let g = m2 - m1;
            let gn = g.norm();
            let normal = if gn > 1e-12 * reach {
                g / gn
            } else {
                perpendicular_towards(&d1, fallback)
            };
            return Ok(SegmentContact {
                distance,
                normal,
                point: (m1 + m2) * 0.5,
                parallel: true,
            });
        }
    }
    let normal = if distance > 1e-12 * reach {
        gap / distance
    } else if cross2 > 0.0 {
        // Crossing axes: the common perpendicular, oriented like the fallback.
        let n = d1.cross(&d2);
        let n = n / n.norm();
        if n.dot(fallback) < 0.0 { -n } else { n }
    } else {
        perpendicular_towards(&d1, fallback)
    };
    Ok(SegmentContact {
        distance,
        normal,
        point: (c1 + c2) * 0.5,
        parallel: false,
    })
}

/// A unit vector perpendicular to `axis` (if it has a length) pointing as much as possible along
/// `towards`; `+z` when nothing else is defined.
fn perpendicular_towards(axis: &Vec3, towards: &Vec3) -> Vec3 {
    let a2 = axis.norm_squared();
    let mut v = *towards;
    if a2 > 0.0 {
        v -= axis * (v.dot(axis) / a2);
    }
    let n = v.norm();
    if n > 0.0 && n.is_finite() {
        return v / n;
    }
    // No preferred direction: any perpendicular of the axis, else +z.
    if a2 > 0.0 {
        let u = axis / a2.sqrt();
        let helper = if u.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        let p = u.cross(&helper);
        return p / p.norm();
    }
    Vec3::z()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3::new(x, y, z)
    }

    #[test]
    fn crossing_skew_segments() {
        let c = segment_contact(
            &v(-1.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(0.0, -1.0, 0.5),
            &v(0.0, 1.0, 0.5),
            1.0,
            &Vec3::z(),
        )
        .unwrap();
        assert!((c.distance - 0.5).abs() < 1e-15);
        assert!((c.normal - Vec3::z()).norm() < 1e-15);
        assert!((c.point - v(0.0, 0.0, 0.25)).norm() < 1e-15);
        assert!(!c.parallel);
    }

    #[test]
    fn point_segments_are_spheres() {
        let p = v(0.0, 0.0, 0.0);
        let q = v(0.3, 0.4, 0.0);
        let c = segment_contact(&p, &p, &q, &q, 1.0, &Vec3::z()).unwrap();
        assert!((c.distance - 0.5).abs() < 1e-15);
        assert!((c.normal - v(0.6, 0.8, 0.0)).norm() < 1e-15);
        // Point against segment: the foot of the perpendicular.
        let c = segment_contact(
            &v(0.5, 0.2, 0.0),
            &v(0.5, 0.2, 0.0),
            &v(0.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            1.0,
            &Vec3::z(),
        )
        .unwrap();
        assert!((c.distance - 0.2).abs() < 1e-15);
        assert!((c.normal + Vec3::y()).norm() < 1e-15);
        assert!(
            segment_contact(
                &p,
                &p,
                &v(2.0, 0.0, 0.0),
                &v(2.0, 0.0, 0.0),
                1.0,
                &Vec3::z()
            )
            .is_none()
        );
    }

    #[test]
    fn parallel_rule_puts_the_point_mid_overlap() {
        // Axes 0..4 and 2..7 along x, 0.5 apart in y: overlap 2..4, middle x = 3.
        let c = segment_contact(
            &v(0.0, 0.0, 0.0),
            &v(4.0, 0.0, 0.0),
            &v(2.0, 0.5, 0.0),
            &v(7.0, 0.5, 0.0),
            1.0,
            &Vec3::z(),
        )
        .unwrap();
        assert!(c.parallel);
        assert!((c.point - v(3.0, 0.25, 0.0)).norm() < 1e-14);
        assert!((c.normal - Vec3::y()).norm() < 1e-14);
        // 1.9° off parallel still counts; 2.1° does not.
        for (deg, parallel) in [(1.9f64, true), (2.1, false)] {
            let r = deg.to_radians();
            let b2 = v(2.0, 0.5, 0.0) + v(r.cos(), 0.0, r.sin()) * 5.0;
            let c = segment_contact(
                &v(0.0, 0.0, 0.0),
                &v(4.0, 0.0, 0.0),
                &v(2.0, 0.5, 0.0),
                &b2,
                1.0,
                &Vec3::z(),
            )
            .unwrap();
            assert_eq!(c.parallel, parallel, "{deg}°");
        }
        // End to end along one line: no overlapping section, cap contact at the gap's middle.
        let c = segment_contact(
            &v(0.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(1.5, 0.0, 0.0),
            &v(3.0, 0.0, 0.0),
            1.0,
            &Vec3::z(),
        )
        .unwrap();
        assert!(!c.parallel);
        assert!((c.point - v(1.25, 0.0, 0.0)).norm() < 1e-15);
        assert!((c.normal - Vec3::x()).norm() < 1e-15);
    }

    #[test]
    fn coincident_and_intersecting_axes_have_a_unit_normal() {
        let c = segment_contact(
            &v(0.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(0.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            1.0,
            &v(0.0, 0.0, 1.0),
        )
        .unwrap();
        assert!((c.normal.norm() - 1.0).abs() < 1e-15 && c.normal.x.abs() < 1e-15);
        let c = segment_contact(
            &v(-1.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(0.0, -1.0, 0.0),
            &v(0.0, 1.0, 0.0),
            1.0,
            &v(0.0, 0.0, -1.0),
        )
        .unwrap();
        assert!((c.normal + Vec3::z()).norm() < 1e-15);
        let p = v(1.0, 1.0, 1.0);
        let c = segment_contact(&p, &p, &p, &p, 1.0, &Vec3::zeros()).unwrap();
        assert!((c.normal.norm() - 1.0).abs() < 1e-15);
    }
}
