//! 2-D polygons of a layer, mm, and the few operations the slicer needs on them.
//!
//! Offsetting and clipping are done by `i_overlay` (robust integer-snapped overlay; outer
//! contours counter-clockwise, holes clockwise). Everything here is plain data.

use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::simplify::SimplifyShape;
use i_overlay::float::single::SingleFloatOverlay;
use i_overlay::mesh::float::outline::offset::OutlineOffset;
use i_overlay::mesh::float::style::{LineJoin, OutlineStyle};
use serde::{Deserialize, Serialize};

/// A point in the layer plane, mm.
pub type Point2 = [f64; 2];

/// A connected region of a layer: one outer contour (counter-clockwise) and its holes
/// (clockwise). Contours are implicitly closed (the last point connects to the first).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Island {
    pub contour: Vec<Point2>,
    pub holes: Vec<Vec<Point2>>,
}

impl Island {
    /// Area of the region (contour minus holes), mm².
    pub fn area_mm2(&self) -> f64 {
        signed_area(&self.contour) + self.holes.iter().map(|h| signed_area(h)).sum::<f64>()
    }

    /// Length of all boundaries (contour and holes), mm.
    pub fn boundary_mm(&self) -> f64 {
        loop_length(&self.contour) + self.holes.iter().map(|h| loop_length(h)).sum::<f64>()
    }

    /// Even-odd point-in-region test.
    pub fn contains(&self, p: Point2) -> bool {
        let mut inside = point_in_loop(&self.contour, p);
        for h in &self.holes {
            if point_in_loop(h, p) {
                inside = !inside;
            }
        }
        inside
    }

    /// Distance from `p` to the nearest boundary, mm.
    pub fn boundary_distance(&self, p: Point2) -> f64 {
        std::iter::once(&self.contour)
            .chain(self.holes.iter())
            .map(|l| loop_distance(l, p))
            .fold(f64::INFINITY, f64::min)
    }

    fn as_shape(&self) -> Vec<Vec<Point2>> {
        let mut s = Vec::with_capacity(1 + self.holes.len());
        s.push(self.contour.clone());
        s.extend(self.holes.iter().cloned());
        s
    }

    fn from_shape(mut shape: Vec<Vec<Point2>>) -> Island {
        let contour = shape.remove(0);
        Island {
            contour,
            holes: shape,
        }
    }
}

/// Shoelace signed area, mm² (positive for counter-clockwise).
pub fn signed_area(l: &[Point2]) -> f64 {
    let n = l.len();
    if n < 3 {
        return 0.0;
    }
    let mut a = 0.0;
    for i in 0..n {
        let p = l[i];
        let q = l[(i + 1) % n];
        a += p[0] * q[1] - q[0] * p[1];
    }
    a / 2.0
}

/// Perimeter of a closed loop, mm.
pub fn loop_length(l: &[Point2]) -> f64 {
    let n = l.len();
    (0..n).map(|i| dist(l[i], l[(i + 1) % n])).sum()
}

/// Length of an open polyline, mm.
pub fn polyline_length(l: &[Point2]) -> f64 {
    l.windows(2).map(|w| dist(w[0], w[1])).sum()
}

pub fn dist(a: Point2, b: Point2) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Crossing-number point-in-loop test.
pub fn point_in_loop(l: &[Point2], p: Point2) -> bool {
    let n = l.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (l[i], l[j]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Distance from `p` to a closed loop, mm.
pub fn loop_distance(l: &[Point2], p: Point2) -> f64 {
    let n = l.len();
    (0..n)
        .map(|i| segment_distance(p, l[i], l[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

pub fn segment_distance(p: Point2, a: Point2, b: Point2) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * d[0], a[1] + t * d[1]])
}

/// Douglas–Peucker simplification of a closed loop to deviation `tol` (mm); also drops
/// repeated points. Loops that collapse below 3 points come back empty.
pub fn simplify_loop(l: &[Point2], tol: f64) -> Vec<Point2> {
    let mut pts: Vec<Point2> = Vec::with_capacity(l.len());
    for &p in l {
        if pts.last().is_none_or(|q| dist(*q, p) > 1e-9) {
            pts.push(p);
        }
    }
    while pts.len() > 1 && dist(pts[0], *pts.last().unwrap()) <= 1e-9 {
        pts.pop();
    }
    if pts.len() < 3 || tol <= 0.0 {
        return if pts.len() < 3 { Vec::new() } else { pts };
    }
    // Split the loop at its first point and the point farthest from it, simplify both halves.
    let far = (1..pts.len())
        .max_by(|&i, &j| {
            dist(pts[0], pts[i])
                .partial_cmp(&dist(pts[0], pts[j]))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .unwrap_or(1);
    let mut keep = vec![false; pts.len() + 1];
    keep[0] = true;
    keep[far] = true;
    keep[pts.len()] = true;
    let closed: Vec<Point2> = pts.iter().copied().chain(std::iter::once(pts[0])).collect();
    let mut stack = vec![(0usize, far), (far, pts.len())];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (mut best, mut best_d) = (0, -1.0);
        for (i, q) in closed.iter().enumerate().take(b).skip(a + 1) {
            let d = segment_distance(*q, closed[a], closed[b]);
            if d > best_d {
                best = i;
                best_d = d;
            }
        }
        if best_d > tol {
            keep[best] = true;
            stack.push((a, best));
            stack.push((best, b));
        }
    }
    let out: Vec<Point2> = (0..pts.len())
        .filter(|&i| keep[i])
        .map(|i| pts[i])
        .collect();
    if out.len() < 3 { Vec::new() } else { out }
}

/// Turns raw loops (outer counter-clockwise, holes clockwise, possibly overlapping or
/// self-touching) into valid islands under the non-zero fill rule: overlapping shells merge,
/// a loop wound the other way inside another cuts a hole.
pub fn islands_from_loops(loops: Vec<Vec<Point2>>) -> Vec<Island> {
    if loops.is_empty() {
        return Vec::new();
    }
    let shapes = loops.simplify_shape(FillRule::NonZero);
    shapes
        .into_iter()
        .filter(|s| !s.is_empty())
        .map(Island::from_shape)
        .collect()
}

/// Offsets islands by `delta` mm (negative shrinks). Joins are mitred, so square corners stay
/// square (sharp spikes are clipped by i_overlay's miter limit).
pub fn offset(islands: &[Island], delta: f64) -> Vec<Island> {
    offset_with(islands, delta, LineJoin::Miter(0.2))
}

/// Offsets with round joins (used to re-grow an eroded region: a true morphological opening).
pub fn offset_round(islands: &[Island], delta: f64) -> Vec<Island> {
    offset_with(islands, delta, LineJoin::Round(0.25))
}

fn offset_with(islands: &[Island], delta: f64, join: LineJoin<f64>) -> Vec<Island> {
    if islands.is_empty() {
        return Vec::new();
    }
    let shapes: Vec<Vec<Vec<Point2>>> = islands.iter().map(|i| i.as_shape()).collect();
    let style = OutlineStyle::new(delta).line_join(join);
    shapes
        .outline(&style)
        .into_iter()
        .filter(|s| !s.is_empty() && s[0].len() >= 3)
        .map(Island::from_shape)
        .collect()
}

/// Intersection of two sets of islands (non-zero fill).
pub fn intersect(a: &[Island], b: &[Island]) -> Vec<Island> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let sa: Vec<Vec<Vec<Point2>>> = a.iter().map(|i| i.as_shape()).collect();
    let sb: Vec<Vec<Vec<Point2>>> = b.iter().map(|i| i.as_shape()).collect();
    sa.overlay(&sb, OverlayRule::Intersect, FillRule::NonZero)
        .into_iter()
        .filter(|s| !s.is_empty() && s[0].len() >= 3)
        .map(Island::from_shape)
        .collect()
}

/// Total area of islands, mm².
pub fn total_area(islands: &[Island]) -> f64 {
    islands.iter().map(|i| i.area_mm2()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(a: f64) -> Island {
        Island {
            contour: vec![[0.0, 0.0], [a, 0.0], [a, a], [0.0, a]],
            holes: vec![],
        }
    }

    #[test]
    fn offsets_of_a_square_are_exact() {
        // Inset of a square by d: a square of side a - 2d (mitred corners), area (a-2d)².
        let s = square(10.0);
        let inner = offset(&[s.clone()], -0.3);
        assert_eq!(inner.len(), 1);
        assert!((inner[0].area_mm2() - 9.4f64.powi(2)).abs() < 1e-6);
        assert!((inner[0].boundary_mm() - 4.0 * 9.4).abs() < 1e-6);
        let outer = offset(&[s], 0.5);
        assert!((outer[0].area_mm2() - 11.0f64.powi(2)).abs() < 1e-6);
        assert!(offset(&[square(1.0)], -0.6).is_empty());
    }

    #[test]
    fn loops_merge_and_holes_cut() {
        let outer = square(10.0).contour;
        let mut hole: Vec<Point2> = square(4.0)
            .contour
            .iter()
            .map(|p| [p[0] + 3.0, p[1] + 3.0])
            .collect();
        hole.reverse();
        let isl = islands_from_loops(vec![outer, hole]);
        assert_eq!(isl.len(), 1);
        assert_eq!(isl[0].holes.len(), 1);
        assert!((isl[0].area_mm2() - 84.0).abs() < 1e-6);
        assert!(isl[0].contains([1.0, 1.0]) && !isl[0].contains([5.0, 5.0]));
    }

    #[test]
    fn simplify_keeps_corners_drops_collinear() {
        let l = vec![
            [0.0, 0.0],
            [5.0, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
            [0.0, 10.0],
        ];
        let s = simplify_loop(&l, 0.01);
        assert_eq!(s.len(), 4);
        // a circle of radius 1.5 with 1000 points at 0.0125 mm deviation keeps ~ pi/acos(1-tol/r)
        let c: Vec<Point2> = (0..1000)
            .map(|k| {
                let t = k as f64 / 1000.0 * std::f64::consts::TAU;
                [1.5 * t.cos(), 1.5 * t.sin()]
            })
            .collect();
        let s = simplify_loop(&c, 0.0125);
        assert!(s.len() > 15 && s.len() < 60, "{}", s.len());
        let a = signed_area(&s);
        let exact = std::f64::consts::PI * 2.25;
        assert!((a - exact).abs() / exact < 0.02);
    }
}
