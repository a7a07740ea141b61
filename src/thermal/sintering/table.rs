//! The empirical model: SPEC §3's cuboid table per structure, direction and stage, for the
//! program it was measured on (no kinetics at all; [`super::range`] decides where it applies).

use super::super::material::{ShrinkageRow, SinteringParams};
use super::{DirectionShrinkage, STAGE_COOLING, STAGE_PRESINTER, STAGE_SINTER, StageShrinkage};

/// Total SD of a row per direction: the measured one, else the stages' in quadrature.
pub(super) fn total_sd(r: &ShrinkageRow) -> [f64; 2] {
    [
        r.total_ld_sd_pct
            .unwrap_or_else(|| r.presinter_ld_sd_pct.hypot(r.sinter_ld_sd_pct)),
        r.total_pd_sd_pct
            .unwrap_or_else(|| r.presinter_pd_sd_pct.hypot(r.sinter_pd_sd_pct)),
    ]
}

/// The table's (LD, PD) stage values of a row, %: (pre-sintering, sintering cold), and SDs.
pub(super) fn stages(r: &ShrinkageRow) -> ([f64; 2], [f64; 2], [f64; 2], [f64; 2]) {
    (
        [r.presinter_ld_pct, r.presinter_pd_pct],
        [r.presinter_ld_sd_pct, r.presinter_pd_sd_pct],
        [r.sinter_ld_pct, r.sinter_pd_pct],
        [r.sinter_ld_sd_pct, r.sinter_pd_sd_pct],
    )
}

/// One structure's shrinkage from the table: debinding + pre-sintering, then sintering split
/// into its part at temperature and the cooling contraction (TMA), `1 − Π(1 − s) = total`.
pub(super) fn structure(s: &SinteringParams, r: &ShrinkageRow) -> [DirectionShrinkage; 2] {
    let (pre, pre_sd, sin, sin_sd) = stages(r);
    let tot_sd = total_sd(r);
    let cool = s.cooling_contraction_pct / 100.0;
    [0, 1].map(|k| {
        let s1 = pre[k] / 100.0;
        let s2 = sin[k] / 100.0;
        let s2hot = 1.0 - (1.0 - s2) / (1.0 - cool);
        DirectionShrinkage {
            total_pct: 100.0 * super::combine(&[s1, s2]),
            sd_pct: tot_sd[k],
            stages: vec![
                StageShrinkage::reached(STAGE_PRESINTER, 100.0 * s1, pre_sd[k]),
                StageShrinkage::reached(STAGE_SINTER, 100.0 * s2hot, sin_sd[k]),
                StageShrinkage::reached(STAGE_COOLING, 100.0 * cool, 0.0),
            ],
        }
    })
}
