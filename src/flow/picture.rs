//! The velocity-magnitude picture: a vertical slice through the middle of the section (the
//! x–z plane at the central y), the speed in multiples of the superficial velocity, the
//! aggregates light grey and the walls dark grey. SVG by plotters, like every aggfab figure.

use super::voxels::{FLUID, PARTICLE, Voxels};
use crate::error::{Error, Result};
use plotters::prelude::*;

/// Longest side of the picture, in (possibly merged) cells: keeps the SVG small enough to embed.
const MAX_CELLS_DRAWN: usize = 160;

/// A slice of speeds on the grid, row 0 at the bottom (lowest z).
#[derive(Clone, Debug)]
pub struct Slice {
    pub width: usize,
    pub height: usize,
    /// |u| over the superficial velocity; NaN on solid and wall cells.
    pub speed: Vec<f64>,
    pub state: Vec<u8>,
    /// Lower-left corner and cell size, mm.
    pub x0_mm: f64,
    pub z0_mm: f64,
    pub dx_mm: f64,
    /// Sample planes (rows) `[start, end)`, drawn as two lines.
    pub sample_rows: [usize; 2],
}

impl Slice {
    /// The slice at y = ny/2 from per-cell speeds `speed_of(x, z)` (None off the fluid).
    pub fn from_grid(
        v: &Voxels,
        superficial: f64,
        speed_of: impl Fn(usize, usize) -> Option<f64>,
    ) -> Slice {
        let [nx, ny, nz] = v.dims;
        let y = ny / 2;
        let mut speed = vec![f64::NAN; nx * nz];
        let mut state = vec![0u8; nx * nz];
        for z in 0..nz {
            for x in 0..nx {
                let s = v.state[v.index(x, y, z)];
                state[z * nx + x] = s;
                if s == FLUID {
                    speed[z * nx + x] = speed_of(x, z).map_or(f64::NAN, |u| u / superficial);
                }
            }
        }
        Slice {
            width: nx,
            height: nz,
            speed,
            state,
            x0_mm: v.origin_m[0] * 1e3,
            z0_mm: v.origin_m[2] * 1e3,
            dx_mm: v.dx_m * 1e3,
            sample_rows: v.sample_z,
        }
    }
}

/// Viridis at nine stops (matplotlib's colormap, CC0), interpolated linearly.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

fn colour(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0) * 8.0;
    let i = (t.floor() as usize).min(7);
    let f = t - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Renders the slice as SVG.
pub fn render_svg(s: &Slice, title: &str) -> Result<String> {
    // Merge f × f cells where the grid is large: mean speed over the fluid cells of a block,
    // else the block's most common solid state.
    let f = s.width.max(s.height).div_ceil(MAX_CELLS_DRAWN).max(1);
    let (w, h) = (s.width.div_ceil(f), s.height.div_ceil(f));
    let mut cells: Vec<Option<f64>> = vec![None; w * h];
    let mut solid: Vec<u8> = vec![0; w * h];
    for by in 0..h {
        for bx in 0..w {
            let (mut sum, mut n, mut particle, mut wall) = (0.0, 0, 0, 0);
            for z in by * f..((by + 1) * f).min(s.height) {
                for x in bx * f..((bx + 1) * f).min(s.width) {
                    let k = z * s.width + x;
                    match s.state[k] {
                        FLUID if s.speed[k].is_finite() => {
                            sum += s.speed[k];
                            n += 1;
                        }
                        FLUID | PARTICLE => particle += 1,
                        _ => wall += 1,
                    }
                }
            }
            let k = by * w + bx;
            if n > 0 && n * 2 >= n + particle + wall {
                cells[k] = Some(sum / n as f64);
            } else {
                solid[k] = if wall > particle { 2 } else { 1 };
            }
        }
    }
    let mut speeds: Vec<f64> = cells.iter().flatten().copied().collect();
    speeds.sort_by(f64::total_cmp);
    let top = speeds
        .get((speeds.len() as f64 * 0.99) as usize)
        .copied()
        .unwrap_or(1.0)
        .max(1e-12);
    let (px_w, px_h) = (
        720u32,
        ((720.0 * h as f64 / w as f64) as u32 + 90).clamp(300, 1100),
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (px_w, px_h)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (plot, bar) = root.split_horizontally(px_w - 110);
        let xs = s.x0_mm..s.x0_mm + (s.width as f64) * s.dx_mm;
        let zs = s.z0_mm..s.z0_mm + (s.height as f64) * s.dx_mm;
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(xs.clone(), zs.clone())
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x, mm")
            .y_desc("z, mm")
            .draw()
            .map_err(draw_err)?;
        let cell_mm = s.dx_mm * f as f64;
        // Runs of equal colour along a row become one rectangle.
        let mut rects = Vec::new();
        for by in 0..h {
            let mut bx = 0;
            while bx < w {
                let key = |k: usize| match cells[k] {
                    Some(v) => (0u8, ((v / top).min(1.0) * 31.0).round() as u8),
                    None => (solid[k], 0),
                };
                let start = bx;
                let k0 = key(by * w + bx);
                while bx < w && key(by * w + bx) == k0 {
                    bx += 1;
                }
                let fill = match k0 {
                    (0, q) => colour(q as f64 / 31.0),
                    (1, _) => RGBColor(200, 200, 200),
                    _ => RGBColor(90, 90, 90),
                };
                let x0 = s.x0_mm + start as f64 * cell_mm;
                let z0 = s.z0_mm + by as f64 * cell_mm;
                rects.push(Rectangle::new(
                    [(x0, z0), (x0 + (bx - start) as f64 * cell_mm, z0 + cell_mm)],
                    fill.filled(),
                ));
            }
        }
        chart.draw_series(rects).map_err(draw_err)?;
        for row in s.sample_rows {
            let z = s.z0_mm + row as f64 * s.dx_mm;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(xs.start, z), (xs.end, z)],
                    RED.stroke_width(1),
                )))
                .map_err(draw_err)?;
        }
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(44)
            .margin_right(40)
            .y_label_area_size(40)
            .caption("|u| / q", ("sans-serif", 13))
            .build_cartesian_2d(0.0..1.0, 0.0..top)
            .map_err(draw_err)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(6)
            .draw()
            .map_err(draw_err)?;
        cb.draw_series((0..32).map(|i| {
            let (a, b) = (i as f64 / 32.0 * top, (i + 1) as f64 / 32.0 * top);
            Rectangle::new([(0.0, a), (1.0, b)], colour(i as f64 / 31.0).filled())
        }))
        .map_err(draw_err)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

fn draw_err<E: std::fmt::Debug>(e: E) -> Error {
    Error::Internal(format!("drawing the velocity slice: {e:?}"))
}
