//! The predicted sintered part drawn over the nominal one (SVG): side view (x–z, PD up) and top
//! view (x–y), the nominal silhouette in grey, the predicted surface coloured by its signed
//! deviation from the nominal (red outside, blue inside), one row per case (the compensated
//! print, the part printed at nominal size).
//!
//! Rasterised with a depth buffer into pixels of the view and drawn as runs of equal colour,
//! so the picture's size does not grow with the mesh's triangles (a 100k-triangle part makes a
//! ~100 kB SVG).

use crate::error::{Error, Result};
use crate::geometry::Mesh;
use plotters::prelude::*;

/// Pixels across the longer side of a view.
pub const VIEW_PIXELS: usize = 140;
/// Colour levels of the deviation scale.
const LEVELS: usize = 33;

/// One case to draw: the predicted sintered mesh (aligned on the nominal), the signed
/// deviation of each of its vertices (mm), and a caption.
pub struct OverlayCase<'a> {
    pub sintered: &'a Mesh,
    pub signed_mm: &'a [f64],
    pub caption: String,
}

/// A view: which axes are across, up, and towards the viewer.
#[derive(Clone, Copy)]
struct View {
    u: usize,
    v: usize,
    depth: usize,
    /// +1: larger depth coordinate is nearer.
    sign: f64,
    name: &'static str,
}

const SIDE: View = View {
    u: 0,
    v: 2,
    depth: 1,
    sign: -1.0,
    name: "side (x–z, PD up)",
};
const TOP: View = View {
    u: 0,
    v: 1,
    depth: 2,
    sign: 1.0,
    name: "top (x–y)",
};

/// A raster: per pixel the nearest surface's value (`None`: empty).
struct Raster {
    n: [usize; 2],
    lo: [f64; 2],
    px: f64,
    cells: Vec<Option<(f64, f64)>>, // (depth, value)
}

impl Raster {
    fn new(lo: [f64; 2], hi: [f64; 2]) -> Raster {
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
        let px = span / VIEW_PIXELS as f64;
        let n = [
            ((hi[0] - lo[0]) / px).ceil().max(1.0) as usize,
            ((hi[1] - lo[1]) / px).ceil().max(1.0) as usize,
        ];
        Raster {
            n,
            lo,
            px,
            cells: vec![None; n[0] * n[1]],
        }
    }

    /// Draws `mesh` (vertex values `val`) seen along `view`.
    fn draw(&mut self, mesh: &Mesh, val: &[f64], view: View) {
        for t in &mesh.triangles {
            let p = t.map(|i| mesh.vertices[i as usize]);
            let f = t.map(|i| val.get(i as usize).copied().unwrap_or(0.0));
            let uv = p.map(|q| [q[view.u], q[view.v]]);
            let d = p.map(|q| view.sign * q[view.depth]);
            let area = (uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1])
                - (uv[2][0] - uv[0][0]) * (uv[1][1] - uv[0][1]);
            if area.abs() < 1e-18 {
                continue;
            }
            let (umin, umax) = (
                uv.iter().map(|a| a[0]).fold(f64::INFINITY, f64::min),
                uv.iter().map(|a| a[0]).fold(f64::NEG_INFINITY, f64::max),
            );
            let (vmin, vmax) = (
                uv.iter().map(|a| a[1]).fold(f64::INFINITY, f64::min),
                uv.iter().map(|a| a[1]).fold(f64::NEG_INFINITY, f64::max),
            );
            let i0 = ((umin - self.lo[0]) / self.px).floor().max(0.0) as usize;
            let i1 = (((umax - self.lo[0]) / self.px).ceil() as usize).min(self.n[0]);
            let j0 = ((vmin - self.lo[1]) / self.px).floor().max(0.0) as usize;
            let j1 = (((vmax - self.lo[1]) / self.px).ceil() as usize).min(self.n[1]);
            for j in j0..j1 {
                for i in i0..i1 {
                    let c = [
                        self.lo[0] + (i as f64 + 0.5) * self.px,
                        self.lo[1] + (j as f64 + 0.5) * self.px,
                    ];
                    let w1 = ((c[0] - uv[0][0]) * (uv[2][1] - uv[0][1])
                        - (uv[2][0] - uv[0][0]) * (c[1] - uv[0][1]))
                        / area;
                    let w2 = ((uv[1][0] - uv[0][0]) * (c[1] - uv[0][1])
                        - (c[0] - uv[0][0]) * (uv[1][1] - uv[0][1]))
                        / area;
                    let w0 = 1.0 - w1 - w2;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let depth = w0 * d[0] + w1 * d[1] + w2 * d[2];
                    let value = w0 * f[0] + w1 * f[1] + w2 * f[2];
                    let cell = &mut self.cells[i + self.n[0] * j];
                    if cell.is_none_or(|(z, _)| depth > z) {
                        *cell = Some((depth, value));
                    }
                }
            }
        }
    }
}

/// Diverging colour of `x` in [−1, 1]: blue, white, red.
fn colour(x: f64) -> RGBColor {
    let x = x.clamp(-1.0, 1.0);
    let (r, g, b) = if x >= 0.0 {
        (1.0, 1.0 - 0.85 * x, 1.0 - 0.85 * x)
    } else {
        (1.0 + 0.85 * x, 1.0 + 0.85 * x, 1.0)
    };
    RGBColor((255.0 * r) as u8, (255.0 * g) as u8, (255.0 * b) as u8)
}

fn level(x: f64, scale: f64) -> i64 {
    let h = (LEVELS / 2) as f64;
    ((x / scale).clamp(-1.0, 1.0) * h).round() as i64
}

/// Renders the cases over `nominal` (all in one frame, mm) as one SVG document.
pub fn render(nominal: &Mesh, cases: &[OverlayCase], title: &str) -> Result<String> {
    let mut svg = String::new();
    let rows = cases.len().max(1) as u32;
    {
        let root = SVGBackend::with_string(&mut svg, (980, 40 + 360 * rows)).into_drawing_area();
        draw(&root, nominal, cases, title)
            .map_err(|e| Error::Internal(format!("overlay plotting failed: {e}")))?;
        root.present()
            .map_err(|e| Error::Internal(format!("overlay plotting failed: {e}")))?;
    }
    Ok(svg)
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn draw(
    root: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    nominal: &Mesh,
    cases: &[OverlayCase],
    title: &str,
) -> DrawResult {
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(40);
    head.titled(title, ("sans-serif", 18))?;
    let rows = body.split_evenly((cases.len().max(1), 1));
    let bounds = |m: &Mesh, lo: &mut [f64; 3], hi: &mut [f64; 3]| {
        for v in &m.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
    };
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    bounds(nominal, &mut lo, &mut hi);
    for c in cases {
        bounds(c.sintered, &mut lo, &mut hi);
    }
    let pad = 0.04 * (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    for (row, case) in rows.iter().zip(cases) {
        let scale = case
            .signed_mm
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(1e-6);
        let (views, bar) = row.split_horizontally(880);
        let panels = views.split_evenly((1, 2));
        for (panel, view) in panels.iter().zip([SIDE, TOP]) {
            let l = [lo[view.u] - pad, lo[view.v] - pad];
            let h = [hi[view.u] + pad, hi[view.v] + pad];
            let mut nom = Raster::new(l, h);
            nom.draw(nominal, &[], view);
            let mut pred = Raster::new(l, h);
            pred.draw(case.sintered, case.signed_mm, view);
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{} — {}", case.caption, view.name),
                    ("sans-serif", 13),
                )
                .margin(6)
                .x_label_area_size(28)
                .y_label_area_size(40)
                .build_cartesian_2d(l[0]..h[0], l[1]..h[1])?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("mm")
                .y_desc("mm")
                .draw()?;
            let px = nom.px;
            let mut rects = Vec::new();
            for j in 0..nom.n[1] {
                let y0 = l[1] + j as f64 * px;
                let mut i = 0;
                while i < nom.n[0] {
                    let key = |k: usize| {
                        let c = k + nom.n[0] * j;
                        match (pred.cells[c], nom.cells[c]) {
                            (Some((_, v)), _) => Some(level(v, scale)),
                            (None, Some(_)) => Some(i64::MAX),
                            (None, None) => None,
                        }
                    };
                    let k0 = key(i);
                    let mut i2 = i + 1;
                    while i2 < nom.n[0] && key(i2) == k0 {
                        i2 += 1;
                    }
                    if let Some(k) = k0 {
                        let fill = if k == i64::MAX {
                            RGBColor(200, 200, 200)
                        } else {
                            colour(k as f64 / (LEVELS / 2) as f64)
                        };
                        rects.push(Rectangle::new(
                            [(l[0] + i as f64 * px, y0), (l[0] + i2 as f64 * px, y0 + px)],
                            fill.filled(),
                        ));
                    }
                    i = i2;
                }
            }
            chart.draw_series(rects)?;
        }
        // Colour bar of this row.
        let mut cb = ChartBuilder::on(&bar)
            .margin(12)
            .y_label_area_size(46)
            .caption("deviation, mm", ("sans-serif", 11))
            .build_cartesian_2d(0.0..1.0, -scale..scale)?;
        cb.configure_mesh().disable_mesh().disable_x_axis().draw()?;
        let steps = 64;
        cb.draw_series((0..steps).map(|s| {
            let a = -scale + 2.0 * scale * s as f64 / steps as f64;
            let b = a + 2.0 * scale / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                colour((a + b) / (2.0 * scale)).filled(),
            )
        }))?;
    }
    Ok(())
}
