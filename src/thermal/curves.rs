//! The histories of a thermal run as CSV and SVG (temperature and mass vs time, shrinkage per
//! direction vs time). SVG only: it needs no system fonts and embeds in the HTML report.

use super::ThermalRun;
use super::material::ThermalMaterial;
use super::program::{FurnaceProgram, KELVIN_OFFSET};
use super::sintering::{STAGE_PRESINTER, ShrinkageModel};
use crate::error::{Error, Result};
use plotters::prelude::*;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// One row of the history.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CurvePoint {
    pub time_min: f64,
    pub temp_c: f64,
    pub mass_loss_pct: f64,
    pub mass_loss_rate_pct_per_min: f64,
    /// Linear shrinkage, %: kinetic model at the furnace temperature (heating shows thermal
    /// expansion); empirical model as steps at the end of the stage in which the program
    /// first reaches each plateau of the table (cold values).
    pub shrinkage_ld_pct: f64,
    pub shrinkage_pd_pct: f64,
}

/// Builds the history of `run` (which must include the mass loss).
pub fn history(
    run: &ThermalRun,
    program: &FurnaceProgram,
    material: &ThermalMaterial,
) -> Result<Vec<CurvePoint>> {
    let d = run
        .debinding
        .as_ref()
        .ok_or_else(|| Error::Internal("curves need the mass-loss curve".into()))?;
    let s = &run.shrinkage;
    let steps = match run.shrinkage.model {
        ShrinkageModel::Kinetic => None,
        _ => {
            let tl = program.timeline();
            // The table's stage values are drawn from the end of the stage's hot part (the last
            // piece of the stage still at its reference temperature), where the shrinkage has
            // happened, rather than after cooling, which for the last stage is the end of the plot.
            let stage_reaching = |temp_c: f64| {
                let first = tl
                    .pieces
                    .iter()
                    .find(|p| p.end_temp_k() - KELVIN_OFFSET >= temp_c - 1.0)?;
                tl.pieces
                    .iter()
                    .filter(|p| {
                        p.stage == first.stage && p.end_temp_k() - KELVIN_OFFSET >= temp_c - 1.0
                    })
                    .map(|p| p.t1_s / 60.0)
                    .fold(None, |acc: Option<f64>, t| {
                        Some(acc.map_or(t, |a| a.max(t)))
                    })
            };
            let pre = |v: &super::sintering::DirectionShrinkage| {
                v.stages
                    .iter()
                    .find(|x| x.name == STAGE_PRESINTER)
                    .map_or(0.0, |x| x.pct)
            };
            Some((
                stage_reaching(material.sintering.presinter_reference_c),
                stage_reaching(material.sintering.sinter_reference_c),
                [pre(&s.ld), pre(&s.pd)],
                [s.ld.total_pct, s.pd.total_pct],
            ))
        }
    };
    let mut out = Vec::with_capacity(d.curve.len());
    for (k, p) in d.curve.iter().enumerate() {
        let (ld, pd) = match (&s.curve, &steps) {
            (Some(c), _) => (c[k].ld_pct, c[k].pd_pct),
            (None, Some((t_pre, t_sin, pre, tot))) => {
                if t_sin.is_some_and(|t| p.time_min >= t - 1e-9) {
                    (tot[0], tot[1])
                } else if t_pre.is_some_and(|t| p.time_min >= t - 1e-9) {
                    (pre[0], pre[1])
                } else {
                    (0.0, 0.0)
                }
            }
            (None, None) => (0.0, 0.0),
        };
        out.push(CurvePoint {
            time_min: p.time_min,
            temp_c: p.temp_c,
            mass_loss_pct: p.mass_loss_pct,
            mass_loss_rate_pct_per_min: p.rate_pct_per_min,
            shrinkage_ld_pct: ld,
            shrinkage_pd_pct: pd,
        });
    }
    Ok(out)
}

/// Writes the history as CSV (header with units).
pub fn write_csv(w: &mut dyn Write, points: &[CurvePoint]) -> std::io::Result<()> {
    writeln!(
        w,
        "time_min,temp_c,mass_loss_pct,mass_loss_rate_pct_per_min,shrinkage_ld_pct,shrinkage_pd_pct"
    )?;
    for p in points {
        writeln!(
            w,
            "{:.4},{:.3},{:.6},{:.6e},{:.5},{:.5}",
            p.time_min,
            p.temp_c,
            p.mass_loss_pct,
            p.mass_loss_rate_pct_per_min,
            p.shrinkage_ld_pct,
            p.shrinkage_pd_pct
        )?;
    }
    Ok(())
}

/// Refuses plot paths that are not `.svg` (the crate has only the SVG backend).
pub fn check_plot_path(path: &Path) -> Result<()> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if ext.as_deref() != Some("svg") {
        return Err(Error::input(
            path.display().to_string(),
            "plots are written as SVG only (no raster backend, no system fonts needed)",
            "give a file name ending in .svg, e.g. --plot furnace.svg",
        ));
    }
    Ok(())
}

/// Renders the two panels (temperature + mass loss; shrinkage LD/PD) as an SVG document.
pub fn render_svg(points: &[CurvePoint], title: &str) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 700)).into_drawing_area();
        draw(&root, points, title).map_err(|e| Error::Internal(format!("plotting failed: {e}")))?;
        root.present()
            .map_err(|e| Error::Internal(format!("plotting failed: {e}")))?;
    }
    Ok(svg)
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn draw(
    root: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    pts: &[CurvePoint],
    title: &str,
) -> DrawResult {
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(380);
    let t_end_h = pts.last().map_or(1.0, |p| p.time_min / 60.0).max(1e-3);
    let t_max = pts.iter().map(|p| p.temp_c).fold(0.0, f64::max).max(1.0) * 1.05;
    let m_max = pts
        .iter()
        .map(|p| p.mass_loss_pct)
        .fold(0.0, f64::max)
        .max(0.1)
        * 1.1;
    let mut c = ChartBuilder::on(&top)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .right_y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end_h, 0.0..t_max)?
        .set_secondary_coord(0.0..t_end_h, 0.0..m_max);
    c.configure_mesh()
        .x_desc("time (h)")
        .y_desc("temperature (°C)")
        .draw()?;
    c.configure_secondary_axes()
        .y_desc("mass loss (% of printed mass)")
        .draw()?;
    c.draw_series(LineSeries::new(
        pts.iter().map(|p| (p.time_min / 60.0, p.temp_c)),
        &RED,
    ))?
    .label("temperature")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    c.draw_secondary_series(LineSeries::new(
        pts.iter().map(|p| (p.time_min / 60.0, p.mass_loss_pct)),
        &BLUE,
    ))?
    .label("mass loss")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    let lo = pts
        .iter()
        .map(|p| p.shrinkage_ld_pct.min(p.shrinkage_pd_pct))
        .fold(0.0, f64::min);
    let hi = pts
        .iter()
        .map(|p| p.shrinkage_ld_pct.max(p.shrinkage_pd_pct))
        .fold(0.0, f64::max);
    let pad = 0.05 * (hi - lo).max(1.0);
    let mut c = ChartBuilder::on(&bottom)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .right_y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end_h, (lo - pad)..(hi + pad))?;
    c.configure_mesh()
        .x_desc("time (h)")
        .y_desc("linear shrinkage (%)")
        .draw()?;
    c.draw_series(LineSeries::new(
        pts.iter().map(|p| (p.time_min / 60.0, p.shrinkage_ld_pct)),
        &GREEN,
    ))?
    .label("LD (layer plane)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
    c.draw_series(LineSeries::new(
        pts.iter().map(|p| (p.time_min / 60.0, p.shrinkage_pd_pct)),
        &MAGENTA,
    ))?
    .label("PD (build axis)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], MAGENTA));
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    Ok(())
}
