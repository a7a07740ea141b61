//! Geometric tortuosity by the study's path method (SPEC §4b), on the capsules directly.
//!
//! Horizontal slices `slice_mm` apart run from the top of the section to its bottom. A grid of
//! seed points `grid_mm` apart (centred on the section's axis) is laid on the top slice and the
//! same grid points are used on every slice. On each slice a path takes its grid point if that
//! is free (not inside an aggregate, inside the section); otherwise the closest free point,
//! found on a square pixel lattice of `pixel_mm` about the grid point (the slice as a binary
//! image). If the line from the grid point to that point turns by more than `max_turn_deg`
//! from the previous slice's line, the point is rejected and the closest free point to the
//! middle of the previous line is taken instead. The path joins its points slice by slice; its
//! tortuosity is its length over the straight distance from its first point to its last, and
//! the packing's is the mean over all paths.
//!
//! Choices where the study is silent: the pixel lattice defaults to the slice spacing (an
//! isotropic "CT" resolution); "closest" is to within one pixel, and among the pixels that
//! close the one nearest the path's previous point is taken (a path along a round silhouette
//! otherwise hops around the rim between pixels of nearly equal distance, which lengthens it
//! twofold in tests/it/flow_voxels.rs); a path with no free point within the search radius
//! on some slice (a closed section) is dropped and counted.

use super::bed::{Bed, CapsuleGrid};
use super::section::Section;
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The method's parameters (SPEC §4b values by default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathSettings {
    /// Slice spacing, mm (study: 0.2).
    pub slice_mm: f64,
    /// Seed grid spacing, mm (study: 5).
    pub grid_mm: f64,
    /// Pixel size of the binary slices, mm (default: the slice spacing).
    pub pixel_mm: f64,
    /// Largest turn between the lines of two successive slices, degrees (study: 45).
    pub max_turn_deg: f64,
}

impl Default for PathSettings {
    fn default() -> Self {
        PathSettings {
            slice_mm: 0.2,
            grid_mm: 5.0,
            pixel_mm: 0.2,
            max_turn_deg: 45.0,
        }
    }
}

/// The paths' statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathTortuosity {
    /// Mean over the paths.
    pub mean: f64,
    /// Sample standard deviation over the paths.
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    /// Standard error of the mean, `sd/√n`.
    pub sem: f64,
    pub paths: usize,
    /// Paths dropped for want of a free point on some slice.
    pub dropped: usize,
    pub slices: usize,
    /// Slices on which a path's point was rejected by the turn rule (all paths together).
    pub turn_rejections: usize,
    /// Share of (path, slice) points where the grid point was inside an aggregate.
    pub blocked_share: f64,
    pub settings: PathSettings,
}

struct Walker<'a> {
    bed: &'a Bed,
    grid: &'a CapsuleGrid,
    section: &'a Section,
    pixel_m: f64,
    /// Largest search radius, pixels.
    reach: i64,
}

impl Walker<'_> {
    fn free(&self, x: f64, y: f64, z: f64) -> bool {
        self.section.inside_xy(x, y) && !self.grid.inside(&self.bed.capsules, [x, y, z])
    }

    /// Closest free pixel to (x, y) on slice z (ring search on the pixel lattice). Pixels
    /// within one pixel of the closest distance are equally close at the image's resolution;
    /// among them the one nearest `prev` (the path's point on the slice above) is taken, so
    /// that a path along a silhouette does not hop between pixels of nearly equal distance
    /// on opposite sides (a round body seen from its axis is closest everywhere on its rim).
    /// Without `prev`, or at equal distance to it, ties go to the smallest (d², a, b).
    fn closest_free(&self, x: f64, y: f64, z: f64, prev: Option<(f64, f64)>) -> Option<(f64, f64)> {
        let h = self.pixel_m;
        let mut free: Vec<(i64, i64, i64)> = Vec::new(); // (d², a, b)
        let mut d2_min: Option<i64> = None;
        for r in 1..=self.reach {
            if let Some(m) = d2_min {
                // Ring r is at least r pixels away: stop beyond the band of one pixel.
                let band = (m as f64).sqrt() + 1.0;
                if (r as f64) > band {
                    break;
                }
            }
            // The ring max(|a|, |b|) = r: its two rows, then its two columns without corners.
            let rows = (-r..=r).flat_map(|a| [(a, -r), (a, r)]);
            let cols = (-r + 1..r).flat_map(|b| [(-r, b), (r, b)]);
            for (a, b) in rows.chain(cols) {
                if self.free(x + a as f64 * h, y + b as f64 * h, z) {
                    let d2 = a * a + b * b;
                    free.push((d2, a, b));
                    d2_min = Some(d2_min.map_or(d2, |m| m.min(d2)));
                }
            }
        }
        let m = d2_min?;
        let band = ((m as f64).sqrt() + 1.0).powi(2);
        let to_prev = |a: i64, b: i64| match prev {
            Some((px, py)) => {
                let (dx, dy) = ((x + a as f64 * h - px) / h, (y + b as f64 * h - py) / h);
                dx * dx + dy * dy
            }
            None => 0.0,
        };
        free.iter()
            .filter(|(d2, _, _)| (*d2 as f64) <= band + 1e-9)
            .min_by(|p, q| {
                to_prev(p.1, p.2)
                    .total_cmp(&to_prev(q.1, q.2))
                    .then((p.0, p.1, p.2).cmp(&(q.0, q.1, q.2)))
            })
            .map(|&(_, i, j)| (x + i as f64 * h, y + j as f64 * h))
    }

    /// One path from grid point (gx, gy): its length over its straight distance, and its turn
    /// rejections and blocked slices; `None` when it found no free point on some slice.
    fn walk(&self, gx: f64, gy: f64, zs: &[f64], cos_max: f64) -> Option<(f64, usize, usize)> {
        let mut prev_line: Option<(f64, f64)> = None;
        let mut points: Vec<[f64; 3]> = Vec::with_capacity(zs.len());
        let (mut rejected, mut blocked) = (0, 0);
        for &z in zs {
            let (px, py) = if self.free(gx, gy, z) {
                prev_line = Some((0.0, 0.0));
                (gx, gy)
            } else {
                blocked += 1;
                let last = points.last().map(|p: &[f64; 3]| (p[0], p[1]));
                let (mut px, mut py) = self.closest_free(gx, gy, z, last)?;
                let line = (px - gx, py - gy);
                if let Some((lx, ly)) = prev_line {
                    let (n0, n1) = (
                        (lx * lx + ly * ly).sqrt(),
                        (line.0 * line.0 + line.1 * line.1).sqrt(),
                    );
                    if n0 > 0.0 && n1 > 0.0 && (lx * line.0 + ly * line.1) / (n0 * n1) < cos_max {
                        rejected += 1;
                        let (mx, my) = (gx + lx / 2.0, gy + ly / 2.0);
                        (px, py) = if self.free(mx, my, z) {
                            (mx, my)
                        } else {
                            self.closest_free(mx, my, z, last)?
                        };
                    }
                }
                prev_line = Some((px - gx, py - gy));
                (px, py)
            };
            points.push([px, py, z]);
        }
        let dist = |a: &[f64; 3], b: &[f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        let length: f64 = points.windows(2).map(|w| dist(&w[0], &w[1])).sum();
        let straight = dist(&points[0], &points[points.len() - 1]);
        Some((length / straight, rejected, blocked))
    }
}

/// The study's path tortuosity of `section`.
pub fn path_tortuosity(
    bed: &Bed,
    grid: &CapsuleGrid,
    section: &Section,
    s: &PathSettings,
) -> Result<PathTortuosity> {
    for (flag, v) in [
        ("--slice-mm", s.slice_mm),
        ("--seed-grid-mm", s.grid_mm),
        ("--pixel-mm", s.pixel_mm),
    ] {
        crate::error::require_positive(flag, v, "mm")?;
    }
    if !(s.max_turn_deg > 0.0 && s.max_turn_deg <= 180.0) {
        return Err(Error::input(
            "--max-turn-deg",
            format!("{} is not an angle in (0, 180]", s.max_turn_deg),
            "give degrees, e.g. 45 (the study's)",
        ));
    }
    let h = section.height_m();
    let slice = s.slice_mm * 1e-3;
    let n_slices = (h / slice).floor() as usize + 1;
    if n_slices < 2 {
        return Err(Error::input(
            "--slice-mm",
            format!(
                "{} mm leaves fewer than two slices in a {:.2} mm section",
                s.slice_mm,
                h * 1e3
            ),
            "give a slice spacing below the section height",
        ));
    }
    let zs: Vec<f64> = (0..n_slices)
        .map(|k| section.z_hi_m - k as f64 * slice)
        .collect();
    let (cx, cy, half) = match section.box_xy_m {
        None => (0.0, 0.0, section.radius_m),
        Some([x0, x1, y0, y1]) => (
            (x0 + x1) / 2.0,
            (y0 + y1) / 2.0,
            (x1 - x0).max(y1 - y0) / 2.0,
        ),
    };
    let g = s.grid_mm * 1e-3;
    let m = (half / g).floor() as i64;
    let seeds: Vec<(f64, f64)> = (-m..=m)
        .flat_map(|i| (-m..=m).map(move |j| (cx + i as f64 * g, cy + j as f64 * g)))
        .filter(|(x, y)| section.inside_xy(*x, *y))
        .collect();
    if seeds.is_empty() {
        return Err(Error::input(
            "--seed-grid-mm",
            format!("{} mm puts no seed point inside the section", s.grid_mm),
            "give a grid spacing smaller than the section's width",
        ));
    }
    let r_max = bed.capsules.iter().map(|c| c.radius_m).fold(0.0, f64::max);
    let walker = Walker {
        bed,
        grid,
        section,
        pixel_m: s.pixel_mm * 1e-3,
        // A point inside a capsule is within its radius of the capsule's surface; a union can
        // bury it deeper, so search to four of the largest radii.
        reach: ((4.0 * r_max / (s.pixel_mm * 1e-3)).ceil() as i64).max(2),
    };
    let cos_max = s.max_turn_deg.to_radians().cos();
    let results: Vec<Option<(f64, usize, usize)>> = seeds
        .par_iter()
        .map(|&(x, y)| walker.walk(x, y, &zs, cos_max))
        .collect();
    let ok: Vec<(f64, usize, usize)> = results.iter().flatten().copied().collect();
    let dropped = results.len() - ok.len();
    if ok.is_empty() {
        return Err(Error::input(
            "flow section",
            "no tortuosity path crosses the section (every path met a slice with no free point)",
            "choose a section with pore space",
        ));
    }
    let taus: Vec<f64> = ok.iter().map(|r| r.0).collect();
    let n = taus.len() as f64;
    let mean = taus.iter().sum::<f64>() / n;
    let var = if taus.len() > 1 {
        taus.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    Ok(PathTortuosity {
        mean,
        sd: var.sqrt(),
        min: taus.iter().copied().fold(f64::INFINITY, f64::min),
        max: taus.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        sem: (var / n).sqrt(),
        paths: taus.len(),
        dropped,
        slices: n_slices,
        turn_rejections: ok.iter().map(|r| r.1).sum(),
        blocked_share: ok.iter().map(|r| r.2).sum::<usize>() as f64 / (n * n_slices as f64),
        settings: *s,
    })
}
