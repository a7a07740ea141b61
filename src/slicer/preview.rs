//! A picture of sliced layers (SVG): perimeters and infill as the nozzle lays them, for the
//! report. Bead width drawn to scale.

use super::toolpath::{Feature, Toolpaths};
use crate::error::{Error, Result};
use plotters::prelude::*;

/// Layers worth showing: the first layer with infill and the first without (the study's
/// tetrahedron: a horizontal-rod layer and an upright-rod layer); falls back to the middle.
pub fn representative_layers(tp: &Toolpaths) -> Vec<usize> {
    let has_infill =
        |l: &super::LayerPaths| l.paths.iter().any(|p| p.feature == Feature::InternalInfill);
    let printed: Vec<&super::LayerPaths> =
        tp.layers.iter().filter(|l| !l.paths.is_empty()).collect();
    let mut out: Vec<usize> = Vec::new();
    if let Some(l) = printed.iter().find(|l| has_infill(l)) {
        out.push(l.index);
    }
    // The middle hollow layer (the study's tetrahedron: the three upright rods mid-height).
    let hollow: Vec<&&super::LayerPaths> = printed.iter().filter(|l| !has_infill(l)).collect();
    if let Some(l) = hollow.get(hollow.len() / 2) {
        out.push(l.index);
    }
    if out.is_empty() {
        if let Some(l) = printed.get(printed.len() / 2) {
            out.push(l.index);
        }
    }
    out
}

/// Renders `layers` side by side, in the same mm scale.
pub fn layers_svg(tp: &Toolpaths, layers: &[usize]) -> Result<String> {
    let chosen: Vec<&super::LayerPaths> = layers.iter().filter_map(|i| tp.layers.get(*i)).collect();
    let pts = chosen
        .iter()
        .flat_map(|l| l.paths.iter().flat_map(|p| p.points.iter()));
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = 0.05 * (x1 - x0).max(y1 - y0) + tp.extrusion_width_mm;
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    let panel = 360u32;
    let width = panel * chosen.len().max(1) as u32;
    let mut svg = String::new();
    let draw = |svg: &mut String| -> std::result::Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::with_string(svg, (width, panel + 40)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, chosen.len().max(1)));
        for (area, layer) in panels.iter().zip(&chosen) {
            let infill = layer
                .paths
                .iter()
                .any(|p| p.feature == Feature::InternalInfill);
            let title = format!(
                "layer {} (z {:.2} mm){}",
                layer.index,
                layer.z_mm,
                if infill { "" } else { ": contour only" }
            );
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 15))
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(36)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("x, mm")
                .y_desc("y, mm")
                .light_line_style(RGBColor(240, 240, 240))
                .draw()?;
            // Bead width in pixels at this scale (the panel is square in mm).
            let px_per_mm = f64::from(panel - 60) / (x1 - x0).max(y1 - y0);
            let stroke = ((tp.extrusion_width_mm * px_per_mm).round() as u32).max(1);
            for p in &layer.paths {
                let colour = match p.feature {
                    Feature::Perimeter => RGBColor(214, 39, 40),
                    Feature::InternalInfill => RGBColor(31, 119, 180),
                };
                let mut line: Vec<(f64, f64)> = p.points.iter().map(|q| (q[0], q[1])).collect();
                if p.closed {
                    if let Some(first) = line.first().copied() {
                        line.push(first);
                    }
                }
                chart.draw_series(LineSeries::new(line, colour.mix(0.8).stroke_width(stroke)))?;
            }
        }
        root.present()?;
        Ok(())
    };
    draw(&mut svg).map_err(|e| Error::Internal(format!("drawing the layer preview: {e}")))?;
    Ok(svg)
}
