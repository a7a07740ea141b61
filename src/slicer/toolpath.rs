//! Layers → toolpaths: perimeters, the narrow-region rule, rectilinear infill, path order.
//!
//! Per island of a layer (SPEC §2, "the contour first, then the infill"):
//! 1. perimeter k (k = 0..N) is the island inset by `w/2 + k·w` (w the bead width), printed as
//!    closed loops; an island too thin for perimeter k keeps the ones that fit;
//! 2. the free region R is the island inset by `N·w` (inside the innermost bead);
//! 3. the narrow-region rule decides whether R gets infill (see [`super::NarrowRule`]):
//!    rule 1 leaves the island hollow when the perimeters already cover more than
//!    `factor × density` of its area; rule 2 keeps infill only where a disc of diameter
//!    `min_free_width_spacings × spacing` fits inside R (erode, then re-grow: an opening);
//! 4. infill lines at spacing `A_bead/(h·density)` (beads fill `density` of the area by volume)
//!    and the layer's angle are clipped (exact scanline crossings) to that region grown by
//!    `infill_overlap × w` into the perimeter; lines shorter than `min_infill_line_mm` are
//!    dropped. The line grid is anchored at the origin so that layers with the same angle stack.
//!    With `infill_connect`, the island's lines are taken nearest-first and consecutive ones are
//!    joined by an extruded link when it is short and stays inside the region (a zig-zag).
//!
//! Order within a layer: every perimeter loop first, then every infill line, each chosen as the
//! nearest to the nozzle's current position (a loop starts at its nearest vertex, a line at its
//! nearer end).

use super::polygon::{
    Island, Point2, dist, intersect, loop_length, offset, offset_round, polyline_length,
    simplify_loop, total_area,
};
use super::settings::SliceSettings;
use super::slice::Layers;
use rayon::prelude::*;
use serde::Serialize;

/// What a path prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Feature {
    /// A contour loop (G-code `;TYPE:Perimeter`).
    Perimeter,
    /// A rectilinear infill line (G-code `;TYPE:Internal infill`).
    InternalInfill,
}

impl Feature {
    /// The `;TYPE:` name G-code viewers know.
    pub fn gcode_name(self) -> &'static str {
        match self {
            Feature::Perimeter => "Perimeter",
            Feature::InternalInfill => "Internal infill",
        }
    }
}

/// One extrusion path: `points` in order; a closed path returns to its first point.
#[derive(Clone, Debug, Serialize)]
pub struct Path {
    pub feature: Feature,
    /// Index of the island (in its layer) this path belongs to.
    pub island: u32,
    pub closed: bool,
    pub points: Vec<Point2>,
}

impl Path {
    /// Extruded length, mm.
    pub fn length_mm(&self) -> f64 {
        if self.closed {
            loop_length(&self.points)
        } else {
            polyline_length(&self.points)
        }
    }
}

/// Why an island has no infill.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Hollow {
    /// Infill density 0.
    ZeroDensity,
    /// Rule 1: the perimeters already cover more than factor × density of the section.
    PerimeterShare,
    /// Rule 2: nowhere inside the perimeters is the free width enough for the line spacing.
    TooNarrow,
    /// No room at all inside the perimeters (or fewer perimeters fitted than asked).
    NoRoom,
}

/// What the planner decided for one island of a layer.
#[derive(Clone, Debug, Serialize)]
pub struct IslandPlan {
    pub area_mm2: f64,
    pub boundary_mm: f64,
    /// Perimeters that fitted (≤ asked).
    pub perimeters_placed: usize,
    /// Share of the island's area covered by the perimeter beads (1 − free area / area).
    pub perimeter_share: f64,
    /// `None` when infill was placed.
    pub hollow: Option<Hollow>,
    pub perimeter_mm: f64,
    pub infill_mm: f64,
    /// The island's outline simplified to [`REGION_OUTLINE_TOLERANCE_MM`]: where this region
    /// lies, for the thermal stage's strain field (written into the G-code as a region comment).
    pub outline: Island,
    /// Wall of an infilled island, mm: its mean local thickness radius in 3-D, measured on the
    /// part by the slice job ([`super::wall_measure`]). `None` until then, and always for hollow islands, whose
    /// wall is their perimeters' width (toolpaths planned from layers alone fall back on the
    /// in-plane [`inscribed_radius_mm`] of the outline in the statistics).
    pub slab_thickness_mm: Option<f64>,
}

/// Deviation allowed when an island's outline is simplified for the region map, mm: a tenth
/// of the 0.5 mm strain-field cell, far below the shrinkage displacements it places (~0.1 mm
/// differences between regions).
pub const REGION_OUTLINE_TOLERANCE_MM: f64 = 0.05;
/// Accuracy of [`inscribed_radius_mm`], mm.
pub const INSCRIBED_RADIUS_TOLERANCE_MM: f64 = 0.002;

/// Radius of the largest disc inside `isl` (the largest inset that leaves anything), by
/// bisection on the inset distance; an island of area A holds no disc larger than √(A/π). The
/// in-plane stand-in for the 3-D local thickness where toolpaths were planned without a mesh.
pub fn inscribed_radius_mm(isl: &Island) -> f64 {
    let one = std::slice::from_ref(isl);
    let mut lo = 0.0;
    let mut hi = (isl.area_mm2().max(0.0) / std::f64::consts::PI).sqrt() * 1.001;
    while hi - lo > INSCRIBED_RADIUS_TOLERANCE_MM {
        let mid = 0.5 * (lo + hi);
        if offset(one, -mid).is_empty() {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `isl` simplified to [`REGION_OUTLINE_TOLERANCE_MM`]; loops too small to survive keep their
/// points (contour) or are dropped (holes below the tolerance).
fn region_outline(isl: &Island) -> Island {
    let contour = simplify_loop(&isl.contour, REGION_OUTLINE_TOLERANCE_MM);
    Island {
        contour: if contour.is_empty() {
            isl.contour.clone()
        } else {
            contour
        },
        holes: isl
            .holes
            .iter()
            .map(|h| simplify_loop(h, REGION_OUTLINE_TOLERANCE_MM))
            .filter(|h| !h.is_empty())
            .collect(),
    }
}

/// One layer's paths, in print order.
#[derive(Clone, Debug, Serialize)]
pub struct LayerPaths {
    pub index: usize,
    pub z_mm: f64,
    pub height_mm: f64,
    pub infill_angle_deg: f64,
    pub islands: Vec<IslandPlan>,
    pub paths: Vec<Path>,
}

/// All paths of the part, bottom layer first (mesh x/y frame).
#[derive(Clone, Debug, Serialize)]
pub struct Toolpaths {
    pub layers: Vec<LayerPaths>,
    pub extrusion_width_mm: f64,
    /// Translation that put the part from its file's frame onto the bed, mm (zero until the
    /// slice job places it): file coordinates = bed coordinates − this.
    pub placement_mm: [f64; 3],
}

/// Plans every layer (in parallel: layers are independent until they are ordered).
pub fn plan_toolpaths(layers: &Layers, s: &SliceSettings) -> Toolpaths {
    let planned: Vec<(Vec<IslandPlan>, Vec<Path>, Vec<Path>, f64)> = layers
        .layers
        .par_iter()
        .map(|layer| {
            let angle = s.infill_angles_deg[layer.index % s.infill_angles_deg.len()];
            let mut islands = Vec::with_capacity(layer.islands.len());
            let mut perims = Vec::new();
            let mut lines = Vec::new();
            for (i, isl) in layer.islands.iter().enumerate() {
                let (plan, p, l) = plan_island(isl, i as u32, angle, layer.height_mm, s);
                islands.push(plan);
                perims.extend(p);
                lines.extend(l);
            }
            (islands, perims, lines, angle)
        })
        .collect();
    // Ordering needs the previous layer's last position: sequential, cheap.
    let mut pos: Point2 = [0.0, 0.0];
    let out = planned
        .into_iter()
        .zip(&layers.layers)
        .map(|((islands, perims, lines, angle), layer)| {
            let mut paths = order_loops(perims, &mut pos);
            paths.extend(order_lines(lines, &mut pos));
            LayerPaths {
                index: layer.index,
                z_mm: layer.z_mm,
                height_mm: layer.height_mm,
                infill_angle_deg: angle,
                islands,
                paths,
            }
        })
        .collect();
    Toolpaths {
        layers: out,
        extrusion_width_mm: s.extrusion_width_mm,
        placement_mm: [0.0; 3],
    }
}

fn plan_island(
    isl: &Island,
    id: u32,
    angle_deg: f64,
    height_mm: f64,
    s: &SliceSettings,
) -> (IslandPlan, Vec<Path>, Vec<Path>) {
    let w = s.extrusion_width_mm;
    let area = isl.area_mm2();
    let one = std::slice::from_ref(isl);
    let mut perims = Vec::new();
    let mut placed = 0;
    for k in 0..s.perimeters {
        let ring = offset(one, -(0.5 * w + k as f64 * w));
        if ring.is_empty() {
            break;
        }
        placed += 1;
        for r in ring {
            perims.push(Path {
                feature: Feature::Perimeter,
                island: id,
                closed: true,
                points: r.contour,
            });
            for h in r.holes {
                perims.push(Path {
                    feature: Feature::Perimeter,
                    island: id,
                    closed: true,
                    points: h,
                });
            }
        }
    }
    let perimeter_mm = perims.iter().map(Path::length_mm).sum();
    let free = if placed == s.perimeters {
        if s.perimeters == 0 {
            vec![isl.clone()]
        } else {
            offset(one, -(s.perimeters as f64 * w))
        }
    } else {
        Vec::new()
    };
    let free_area = total_area(&free);
    let share = if area > 0.0 {
        (1.0 - free_area / area).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let mut plan = IslandPlan {
        area_mm2: area,
        boundary_mm: isl.boundary_mm(),
        perimeters_placed: placed,
        perimeter_share: share,
        hollow: None,
        perimeter_mm,
        infill_mm: 0.0,
        outline: region_outline(isl),
        slab_thickness_mm: None,
    };
    let rho = s.infill_density;
    let decide = || -> std::result::Result<Vec<Island>, Hollow> {
        if rho <= 0.0 {
            return Err(Hollow::ZeroDensity);
        }
        if free.is_empty() {
            return Err(Hollow::NoRoom);
        }
        if s.narrow.enabled && share > s.narrow.perimeter_share_factor * rho {
            return Err(Hollow::PerimeterShare);
        }
        let spacing = s.infill_spacing_mm(height_mm);
        let min_width = s.narrow.min_free_width_spacings * spacing;
        let region = if s.narrow.enabled && min_width > 0.0 {
            let eroded = offset(&free, -0.5 * min_width);
            if eroded.is_empty() {
                return Err(Hollow::TooNarrow);
            }
            // Re-grown with round joins and cut back to R: the opening never leaves R.
            intersect(&offset_round(&eroded, 0.5 * min_width), &free)
        } else {
            free.clone()
        };
        // Round joins: R grown by d stays at least N·w − d inside the outline.
        let grown = if s.infill_overlap > 0.0 {
            offset_round(&region, s.infill_overlap * w)
        } else {
            region
        };
        Ok(grown)
    };
    let mut lines = Vec::new();
    match decide() {
        Err(h) => plan.hollow = Some(h),
        Ok(region) => {
            let spacing = s.infill_spacing_mm(height_mm);
            for seg in scanline_fill(&region, spacing, angle_deg) {
                if dist(seg[0], seg[1]) >= s.min_infill_line_mm.max(1e-6) {
                    lines.push(Path {
                        feature: Feature::InternalInfill,
                        island: id,
                        closed: false,
                        points: seg.to_vec(),
                    });
                }
            }
            if s.infill_connect && lines.len() > 1 {
                lines = connect_lines(lines, &region, s.infill_connect_max_spacings * spacing);
            }
            if lines.is_empty() {
                plan.hollow = Some(Hollow::TooNarrow);
            }
        }
    }
    plan.infill_mm = lines.iter().map(Path::length_mm).sum();
    (plan, perims, lines)
}

/// Lines at `spacing` mm (perpendicular distance), direction `angle_deg` from +x, clipped to
/// `region` (even-odd over all its loops). Each line is `[start, end]`.
pub fn scanline_fill(region: &[Island], spacing: f64, angle_deg: f64) -> Vec<[Point2; 2]> {
    let (sn, cs) = angle_deg.to_radians().sin_cos();
    // Rotate by -angle: lines become horizontal (constant v).
    let rot = |p: Point2| [p[0] * cs + p[1] * sn, -p[0] * sn + p[1] * cs];
    let unrot = |q: Point2| [q[0] * cs - q[1] * sn, q[0] * sn + q[1] * cs];
    let mut hits: Vec<(i64, f64)> = Vec::new();
    for isl in region {
        for l in std::iter::once(&isl.contour).chain(isl.holes.iter()) {
            let n = l.len();
            for i in 0..n {
                let a = rot(l[i]);
                let b = rot(l[(i + 1) % n]);
                let (lo, hi) = if a[1] <= b[1] { (a, b) } else { (b, a) };
                if lo[1] == hi[1] {
                    continue;
                }
                // Scanlines v = k·spacing with lo.v <= v < hi.v (half-open: a vertex on a
                // scanline is counted once).
                let k0 = (lo[1] / spacing).ceil() as i64;
                let mut k = k0;
                loop {
                    let v = k as f64 * spacing;
                    if v >= hi[1] {
                        break;
                    }
                    if v >= lo[1] {
                        let t = (v - lo[1]) / (hi[1] - lo[1]);
                        hits.push((k, lo[0] + t * (hi[0] - lo[0])));
                    }
                    k += 1;
                }
            }
        }
    }
    hits.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut out = Vec::with_capacity(hits.len() / 2);
    let mut i = 0;
    while i < hits.len() {
        let mut j = i;
        while j < hits.len() && hits[j].0 == hits[i].0 {
            j += 1;
        }
        let v = hits[i].0 as f64 * spacing;
        let mut m = i;
        while m + 1 < j {
            let (u0, u1) = (hits[m].1, hits[m + 1].1);
            if u1 > u0 {
                out.push([unrot([u0, v]), unrot([u1, v])]);
            }
            m += 2;
        }
        i = j;
    }
    out
}

/// Chains an island's lines nearest-first from its first line; a line whose nearer end is at
/// most `max_link` from the chain's end, with the link inside `region` (checked at nine points),
/// is appended with that link extruded; otherwise a new chain starts.
fn connect_lines(lines: Vec<Path>, region: &[Island], max_link: f64) -> Vec<Path> {
    let mut pos = lines[0].points[0];
    let ordered = order_lines(lines, &mut pos);
    let mut out: Vec<Path> = Vec::new();
    for l in ordered {
        if let Some(last) = out.last_mut() {
            let a = *last.points.last().unwrap();
            let b = l.points[0];
            let d = dist(a, b);
            let inside = d <= max_link
                && (1..10).all(|k| {
                    let t = k as f64 / 10.0;
                    let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                    // on the region's edge counts as inside (links often run along it)
                    region
                        .iter()
                        .any(|i| i.contains(p) || i.boundary_distance(p) < 1e-3)
                });
            if inside {
                last.points.extend_from_slice(&l.points);
                continue;
            }
        }
        out.push(l);
    }
    out
}

/// Greedy nearest-neighbour order of closed loops; each starts at its vertex nearest to `pos`.
fn order_loops(mut loops: Vec<Path>, pos: &mut Point2) -> Vec<Path> {
    let mut out = Vec::with_capacity(loops.len());
    while !loops.is_empty() {
        let (mut best, mut best_v, mut best_d) = (0, 0, f64::INFINITY);
        for (i, l) in loops.iter().enumerate() {
            for (v, p) in l.points.iter().enumerate() {
                let d = (p[0] - pos[0]).powi(2) + (p[1] - pos[1]).powi(2);
                if d < best_d {
                    (best, best_v, best_d) = (i, v, d);
                }
            }
        }
        let mut l = loops.swap_remove(best);
        l.points.rotate_left(best_v);
        *pos = l.points[0];
        out.push(l);
    }
    out
}

/// Greedy nearest-neighbour order of open lines, each run from its nearer end.
fn order_lines(mut lines: Vec<Path>, pos: &mut Point2) -> Vec<Path> {
    let mut out = Vec::with_capacity(lines.len());
    while !lines.is_empty() {
        let (mut best, mut rev, mut best_d) = (0, false, f64::INFINITY);
        for (i, l) in lines.iter().enumerate() {
            let d0 = dist(*pos, l.points[0]);
            let d1 = dist(*pos, *l.points.last().unwrap());
            if d0 < best_d {
                (best, rev, best_d) = (i, false, d0);
            }
            if d1 < best_d {
                (best, rev, best_d) = (i, true, d1);
            }
        }
        let mut l = lines.swap_remove(best);
        if rev {
            l.points.reverse();
        }
        *pos = *l.points.last().unwrap();
        out.push(l);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scanline_fill_of_a_square_has_the_expected_lines() {
        // Square [0.1, 10.1]²; horizontal lines at v = k·1 for k = 1..=10: 10 lines of 10 mm.
        let sq = Island {
            contour: vec![[0.1, 0.1], [10.1, 0.1], [10.1, 10.1], [0.1, 10.1]],
            holes: vec![],
        };
        let lines = scanline_fill(std::slice::from_ref(&sq), 1.0, 0.0);
        assert_eq!(lines.len(), 10);
        for l in &lines {
            assert!((dist(l[0], l[1]) - 10.0).abs() < 1e-9);
        }
        // at 90°: same count, vertical lines
        let lines = scanline_fill(std::slice::from_ref(&sq), 1.0, 90.0);
        assert_eq!(lines.len(), 10);
        assert!((lines[0][0][0] - lines[0][1][0]).abs() < 1e-9);
    }
}
