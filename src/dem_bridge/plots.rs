//! The figures of a packing analysis (SVG): P(f) on a semi-log axis with the tail fit and the
//! Mueth fit, P(i), the radial distribution, and porosity against height.

use super::analysis::PackingAnalysis;
use super::forces::{TAIL_END, TAIL_START};
use crate::dem::Packing;
use crate::dem::packing::porosity_between;
use crate::error::Result;
use crate::report::plot::{Figure, Series, Style, render_svg};

/// Named SVG documents.
pub fn figures(packing: &Packing, a: &PackingAnalysis) -> Result<Vec<(&'static str, String)>> {
    let mut out = Vec::new();
    if let Some(d) = &a.forces {
        let mut fig = Figure::new(
            format!("Contact-force distribution ({} contacts)", d.contacts),
            "f = Fn/<Fn>",
            "P(f)",
        )
        .log_y()
        .with(Series::new("DEM", d.f.clone(), d.p.clone(), Style::Bars));
        if d.k_tail.is_finite() {
            let share = d.tail_contacts as f64 / d.contacts as f64;
            let norm = d.k_tail / -(-d.k_tail * (TAIL_END - TAIL_START)).exp_m1();
            let x_end = (d.max_f + 1.0).clamp(TAIL_START + 1.0, TAIL_END);
            let x: Vec<f64> = (0..=90)
                .map(|i| TAIL_START + i as f64 * (x_end - TAIL_START) / 90.0)
                .collect();
            let y = x
                .iter()
                .map(|f| share * norm * (-d.k_tail * (f - TAIL_START)).exp())
                .collect();
            fig = fig.with(Series::new(
                format!(
                    "tail fit exp(−k f), k = {:.2} [{:.2}, {:.2}]",
                    d.k_tail, d.k_tail_ci[0], d.k_tail_ci[1]
                ),
                x,
                y,
                Style::Line,
            ));
        }
        if let Some(m) = &d.mueth {
            let x_end = (d.max_f + 1.0).min(TAIL_END);
            let x: Vec<f64> = (1..100).map(|i| i as f64 * x_end / 100.0).collect();
            let y = x
                .iter()
                .map(|f| m.a * (1.0 - m.b * (-f * f).exp()) * (-m.beta * f).exp())
                .collect();
            fig = fig.with(Series::new(
                format!("Mueth fit a={:.2} b={:.2} β={:.2}", m.a, m.b, m.beta),
                x,
                y,
                Style::Line,
            ));
        }
        out.push(("force_distribution", render_svg(&fig)?));
    }
    if let Some(s) = &a.stress {
        let fig = Figure::new(
            format!(
                "Particle stress distribution ({} {} bodies)",
                s.particles, a.stress_region
            ),
            "i = I1/<I1>",
            "P(i)",
        )
        .log_y()
        .with(Series::new("DEM", s.i.clone(), s.p.clone(), Style::Bars));
        out.push(("stress_distribution", render_svg(&fig)?));
    }
    let d_eq = a.equivalent_diameter_m;
    let fig = Figure::new(
        format!(
            "Radial distribution of centres ({} reference bodies)",
            a.rdf.reference_bodies
        ),
        "r / d_eq",
        "g(r)",
    )
    .with(Series::new(
        "g(r)",
        a.rdf.r_m.iter().map(|r| r / d_eq).collect(),
        a.rdf.g.clone(),
        Style::Line,
    ));
    out.push(("rdf", render_svg(&fig)?));
    let (z, eps) = porosity_profile(packing, d_eq / 2.0);
    let fig = Figure::new(
        format!(
            "Porosity over height (whole {:.3}, interior {:.3})",
            a.porosity, a.porosity_interior
        ),
        "height above the floor, mm",
        "porosity ε",
    )
    .with(Series::new("slice porosity", z, eps, Style::Line));
    out.push(("porosity", render_svg(&fig)?));
    Ok(out)
}

/// Porosity of horizontal slices `slice_m` thick, from the floor to the bed top.
pub fn porosity_profile(packing: &Packing, slice_m: f64) -> (Vec<f64>, Vec<f64>) {
    let c = &packing.container;
    let top = packing.stats.bed_height_m;
    let n = ((top / slice_m.max(1e-9)).floor() as usize).clamp(1, 200);
    let h = top / n as f64;
    (0..n)
        .map(|k| {
            let (lo, hi) = (c.floor_z_m + k as f64 * h, c.floor_z_m + (k + 1) as f64 * h);
            (
                (k as f64 + 0.5) * h * 1e3,
                porosity_between(&packing.templates, &packing.bodies, c.radius_m, lo, hi),
            )
        })
        .unzip()
}

/// The expected share of broken particles against the design load (issue 12), on a log axis,
/// with the design load and the allowed share marked.
pub fn broken_fraction_svg(v: &super::verdict::Verdict) -> Result<String> {
    let pts: Vec<_> = v
        .broken_fraction_curve
        .iter()
        .filter(|p| p.broken_fraction > 0.0)
        .collect();
    let x: Vec<f64> = pts.iter().map(|p| p.load_kpa).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.broken_fraction).collect();
    let (lo, hi) = (
        y.iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .min(v.allowed_broken_fraction),
        y.iter()
            .copied()
            .fold(0.0, f64::max)
            .max(v.allowed_broken_fraction),
    );
    let (x0, x1) = (
        x.first().copied().unwrap_or(0.0).min(v.design_load_kpa),
        x.last().copied().unwrap_or(1.0).max(v.design_load_kpa),
    );
    let fig = Figure::new(
        format!(
            "Expected broken share against load ({} model, {} particles)",
            v.strength_model, v.particles_analysed
        ),
        "vertical load, kPa",
        "expected share of particles broken",
    )
    .log_y()
    .with(Series::new(
        "Weibull, per-particle local stress",
        x,
        y,
        Style::Line,
    ))
    .with(Series::new(
        format!("design load {} kPa", v.design_load_kpa),
        vec![v.design_load_kpa, v.design_load_kpa],
        vec![lo, hi],
        Style::Line,
    ))
    .with(Series::new(
        format!("allowed share {}", v.allowed_broken_fraction),
        vec![x0, x1],
        vec![v.allowed_broken_fraction; 2],
        Style::Line,
    ));
    render_svg(&fig)
}
