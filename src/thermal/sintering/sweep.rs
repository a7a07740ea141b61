//! Sweeps of the sintering stage (issue 13, "Calibration range"): the study program with its
//! sintering peak or dwell changed, each point run through the default model choice
//! ([`super::ShrinkageModel::Auto`]: the table on the calibrated program, the master sintering
//! curve on every other). What the test of continuity and monotonicity checks, and what
//! docs/thermal.md tabulates and plots.

use super::super::debinding::DebindSettings;
use super::super::material::ThermalMaterial;
use super::super::part::{CuboidPose, PartGeometry};
use super::super::program::FurnaceProgram;
use super::{ShrinkageModel, StructurePrediction};
use crate::error::Result;
use crate::report::plot::{Figure, Series, Style, render_svg};
use serde::Serialize;

/// The study program's sintering peak, °C, and dwell, min (SPEC §3: 1600 °C for 1 h).
pub const STUDY_PEAK_C: f64 = 1600.0;
pub const STUDY_DWELL_MIN: f64 = 60.0;

/// One program of a sweep: the two calibration structures' total shrinkage per direction, %,
/// with the calibration SDs, and which model ran.
#[derive(Clone, Debug, Serialize)]
pub struct SweepPoint {
    pub peak_c: f64,
    pub dwell_min: f64,
    pub model: ShrinkageModel,
    pub hollow_ld_pct: f64,
    pub hollow_pd_pct: f64,
    pub solid_ld_pct: f64,
    pub solid_pd_pct: f64,
    /// Calibration SDs, % (hollow LD, hollow PD, solid LD, solid PD).
    pub sd_pct: [f64; 4],
    pub densification_progress: Option<f64>,
}

impl SweepPoint {
    /// The four totals in the order of [`SweepPoint::sd_pct`].
    pub fn totals(&self) -> [f64; 4] {
        [
            self.hollow_ld_pct,
            self.hollow_pd_pct,
            self.solid_ld_pct,
            self.solid_pd_pct,
        ]
    }
}

/// Both structures' shrinkage in `program` with the `requested` model (the kinetic model runs
/// the debinding of the hollow calibration cuboid, whose curve drives the first-stage strain;
/// its mass-loss curve is sampled every `sample_dt_s`).
pub fn structures_in(
    material: &ThermalMaterial,
    program: &FurnaceProgram,
    requested: ShrinkageModel,
    sample_dt_s: f64,
) -> Result<StructurePrediction> {
    let part = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
    let run = super::super::simulate(&super::super::Request {
        material,
        program,
        part: &part,
        powder_bed: false,
        shrinkage_model: requested,
        mass_loss: false,
        settings: DebindSettings {
            sample_dt_s,
            ..DebindSettings::default()
        },
    })?;
    Ok(run.structures)
}

/// One point: `base` with its sintering stage at `peak_c` for `dwell_min`.
pub fn point(
    material: &ThermalMaterial,
    base: &FurnaceProgram,
    peak_c: f64,
    dwell_min: f64,
) -> Result<SweepPoint> {
    let p = base.with_sintering(peak_c, dwell_min)?;
    let s = structures_in(material, &p, ShrinkageModel::Auto, 120.0)?;
    Ok(SweepPoint {
        peak_c,
        dwell_min,
        model: s.choice.model,
        hollow_ld_pct: s.hollow.ld.total_pct,
        hollow_pd_pct: s.hollow.pd.total_pct,
        solid_ld_pct: s.solid.ld.total_pct,
        solid_pd_pct: s.solid.pd.total_pct,
        sd_pct: [
            s.hollow.ld.sd_pct,
            s.hollow.pd.sd_pct,
            s.solid.ld.sd_pct,
            s.solid.pd.sd_pct,
        ],
        densification_progress: s.densification_progress,
    })
}

/// The peak sweep at the study dwell: `peaks_c` in order.
pub fn peak_sweep(
    material: &ThermalMaterial,
    base: &FurnaceProgram,
    peaks_c: &[f64],
) -> Result<Vec<SweepPoint>> {
    peaks_c
        .iter()
        .map(|&t| point(material, base, t, STUDY_DWELL_MIN))
        .collect()
}

/// The dwell sweep at the study peak: `dwells_min` in order.
pub fn dwell_sweep(
    material: &ThermalMaterial,
    base: &FurnaceProgram,
    dwells_min: &[f64],
) -> Result<Vec<SweepPoint>> {
    dwells_min
        .iter()
        .map(|&d| point(material, base, STUDY_PEAK_C, d))
        .collect()
}

/// The largest change of any of the four totals between neighbouring points, % (and at which
/// pair, by the index of the first).
pub fn largest_step(points: &[SweepPoint]) -> (f64, usize) {
    let mut best = (0.0, 0);
    for (i, w) in points.windows(2).enumerate() {
        let (a, b) = (w[0].totals(), w[1].totals());
        for k in 0..4 {
            let d = (b[k] - a[k]).abs();
            if d > best.0 {
                best = (d, i);
            }
        }
    }
    best
}

/// A sweep as a figure: the four totals against `x` (peak °C or dwell h).
pub fn figure(points: &[SweepPoint], x: &[f64], title: &str, x_label: &str) -> Figure {
    let col = |f: fn(&SweepPoint) -> f64| points.iter().map(f).collect::<Vec<_>>();
    Figure::new(title, x_label, "total linear shrinkage (%)")
        .with(Series::new(
            "contour only, PD",
            x.to_vec(),
            col(|p| p.hollow_pd_pct),
            Style::Line,
        ))
        .with(Series::new(
            "contour only, LD",
            x.to_vec(),
            col(|p| p.hollow_ld_pct),
            Style::Line,
        ))
        .with(Series::new(
            "100 % infill, PD",
            x.to_vec(),
            col(|p| p.solid_pd_pct),
            Style::Line,
        ))
        .with(Series::new(
            "100 % infill, LD",
            x.to_vec(),
            col(|p| p.solid_ld_pct),
            Style::Line,
        ))
}

/// The sweep rendered as SVG.
pub fn render(points: &[SweepPoint], x: &[f64], title: &str, x_label: &str) -> Result<String> {
    render_svg(&figure(points, x, title, x_label))
}

/// The sweep as a Markdown table (docs/thermal.md).
pub fn markdown(points: &[SweepPoint]) -> String {
    let mut s = String::from(
        "| peak (°C) | dwell (h) | model | Ψ | contour LD (%) | contour PD (%) | 100 % LD (%) | 100 % PD (%) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in points {
        s.push_str(&format!(
            "| {:.0} | {:.2} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
            p.peak_c,
            p.dwell_min / 60.0,
            p.model,
            p.densification_progress
                .map(|v| format!("{v:.3}"))
                .unwrap_or_else(|| "table".into()),
            p.hollow_ld_pct,
            p.hollow_pd_pct,
            p.solid_ld_pct,
            p.solid_pd_pct
        ));
    }
    s
}
