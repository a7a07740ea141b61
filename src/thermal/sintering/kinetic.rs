//! The kinetic model: follows the program's temperature history.
//!
//! - Debinding + pre-sintering strain grows with the binder removed: `ε₁(t) = ε₁·m(t)/m_org`
//!   (the mass-loss curve of the debinding model; binder removal lets the powder rearrange, and
//!   in full-infill PD the trapped gas pushes the aligned platelets apart, a negative `ε₁`).
//! - Densification follows the master sintering curve ([`super::msc`]); the linear
//!   densification strain per direction is the table's, scaled by
//!   `ln(ρ/ρ_b) / ln(ρ_ref/ρ_b)` (1 for the reference program), so the anisotropy factor
//!   `ε_PD/ε_LD` is the calibration's and a longer dwell or slower ramp densifies more.
//! - Thermal strain `α·(T − T_room)` is followed along the way (it is what the curve shows
//!   during heating and the contraction on cooling); final values are at room temperature.

use super::super::debinding::DebindingResult;
use super::super::material::{ShrinkageRow, SinteringParams};
use super::super::program::{FurnaceProgram, KELVIN_OFFSET};
use super::msc::{densification_scale, msc_progress, theta_series};
use super::table;
use super::{DirectionShrinkage, STAGE_COOLING, STAGE_PRESINTER, STAGE_SINTER, ShrinkagePoint};
use super::{StageShrinkage, StructureShrinkage};

/// Share of the organics removed from which the debinding + pre-sintering stage counts as
/// reached (complete).
pub const BINDER_REMOVED_REACHED: f64 = 0.99;

/// The program's work-of-sintering history on the debinding curve's sample times.
pub(super) struct History {
    pub theta: Vec<f64>,
    pub evaluations: usize,
}

pub(super) fn history(
    s: &SinteringParams,
    program: &FurnaceProgram,
    deb: &DebindingResult,
) -> History {
    let tl = program.timeline();
    let times: Vec<f64> = deb.curve.iter().map(|p| p.time_min * 60.0).collect();
    let (theta, evaluations) = theta_series(&tl, &times, s.msc_activation_kj_per_mol * 1e3);
    History { theta, evaluations }
}

fn progress(s: &SinteringParams, theta: f64) -> f64 {
    msc_progress(
        s,
        if theta > 0.0 {
            theta.ln()
        } else {
            f64::NEG_INFINITY
        },
    )
}

/// Densification progress at the end of the history.
pub(super) fn final_progress(s: &SinteringParams, h: &History) -> f64 {
    progress(s, h.theta.last().copied().unwrap_or(0.0))
}

/// Share of the organics removed at the end of the debinding curve.
pub(super) fn binder_removed(deb: &DebindingResult) -> f64 {
    let organic = deb.organic_pct.max(1e-12);
    deb.curve
        .last()
        .map_or(0.0, |p| (p.mass_loss_pct / organic).clamp(0.0, 1.0))
}

/// One structure (a table row) over the program.
pub(super) fn structure(
    s: &SinteringParams,
    program: &FurnaceProgram,
    row: &ShrinkageRow,
    deb: &DebindingResult,
    h: &History,
    sinters: bool,
) -> StructureShrinkage {
    let (pre, pre_sd, sin, sin_sd) = table::stages(row);
    let tot_sd = table::total_sd(row);
    let tl = program.timeline();
    let organic = deb.organic_pct.max(1e-12);
    // True strains of the calibration (positive = shrink).
    let e1 = pre.map(|p| -(1.0 - p / 100.0).ln());
    let e2 = sin.map(|p| -(1.0 - p / 100.0).ln());
    let alpha = s.thermal_expansion_per_k;
    let room_k = tl.room_k;
    let mut curve = Vec::with_capacity(deb.curve.len());
    let mut peak_k: f64 = room_k;
    for (k, p) in deb.curve.iter().enumerate() {
        let frac = (p.mass_loss_pct / organic).clamp(0.0, 1.0);
        let g = densification_scale(s, progress(s, h.theta[k]));
        let temp_k = p.temp_c + KELVIN_OFFSET;
        peak_k = peak_k.max(temp_k);
        let th = -alpha * (temp_k - room_k);
        let at = |d: usize| 100.0 * (1.0 - (-(e1[d] * frac + e2[d] * g + th)).exp());
        curve.push(ShrinkagePoint {
            time_min: p.time_min,
            temp_c: p.temp_c,
            ld_pct: at(0),
            pd_pct: at(1),
        });
    }
    let frac = binder_removed(deb);
    let g = densification_scale(s, final_progress(s, h));
    let cool = 1.0 - (-alpha * (peak_k - room_k)).exp();
    let debound = frac >= BINDER_REMOVED_REACHED;
    let dir = |d: usize| {
        let eps1 = e1[d] * frac;
        let eps2 = e2[d] * g;
        let total = 1.0 - (-(eps1 + eps2)).exp();
        let s1 = 1.0 - (-eps1).exp();
        let s2 = 1.0 - (1.0 - total) / ((1.0 - s1) * (1.0 - cool));
        DirectionShrinkage {
            total_pct: 100.0 * total,
            sd_pct: tot_sd[d],
            stages: vec![
                StageShrinkage {
                    name: STAGE_PRESINTER,
                    pct: 100.0 * s1,
                    sd_pct: pre_sd[d],
                    reached: debound,
                },
                StageShrinkage {
                    name: STAGE_SINTER,
                    pct: 100.0 * s2,
                    sd_pct: sin_sd[d],
                    reached: sinters,
                },
                StageShrinkage::reached(STAGE_COOLING, 100.0 * cool, 0.0),
            ],
        }
    };
    StructureShrinkage {
        ld: dir(0),
        pd: dir(1),
        curve: Some(curve),
    }
}
