//! Calibration: the fitting routines behind the `[debinding]` and `[sintering]` numbers of the
//! material profile, and the table of SPEC facts each run reproduces or predicts.
//!
//! **Debinding fit** — five parameters by least squares (restarted Nelder–Mead), on this subset
//! of SPEC §3:
//! 1. TGA DTG peaks at 322 °C and 433 °C at 5 °C/min (filament piece): the two EVA steps'
//!    intrinsic peaks are put there exactly (Kissinger, [`ln_a_for_peak`]); the observed peaks
//!    of the full model (delayed by transport) only have to stay within 10 °C;
//! 2. 4.0 % lost by the end of the 8 h / 230 °C dwell (filament piece, optimised program);
//! 3. cuboid partial-debinding losses: 100 % infill 3.4 %, 0 % infill 4.5 % (recumbent) and
//!    4.9 % (upright) — one wall model for both poses, so both weigh in;
//! 4. the powder-bed factor ≈ 4/3 on the printed tetrahedron.
//!
//! Fitted ([`to_vector`]): stearic acid's ln A and mobility, the melt diffusivity at 230 °C, the
//! oxidised skin's depth, the powder bed's wicking diffusivity. Fixed (sources in the profile):
//! the activation energies (stearic acid 94 kJ/mol, midpoint of 87–101 kJ/mol, Lerdkanchanaporn
//! & Dollimore, Thermochim. Acta 324, 1998; deacetylation 130 kJ/mol, to which the data are
//! indifferent; backbone 200 kJ/mol), the reaction orders, the EVA split (28 wt% vinyl
//! acetate), the transport activation (40 kJ/mol), the pore-opening gain
//! ([`PORE_OPENING_LN_GAIN`]) and the powder bed as a perfect sink.
//!
//! Predictions (not used in the fit): TGA onset above 170 °C, TGA final loss 19.0 % at 600 °C,
//! optimised final loss 18.8 %, cuboid totals 19.0 ± 0.9 % after pre-sintering, no loss during
//! sintering; of the shrinkage model: the cooling contraction and the 100 % infill PD growth
//! after partial debinding.
//!
//! **Defect threshold** — `c_crit` is the geometric mean between the largest index of the case
//! that passed (optimised program, hollow walls) and the smallest of the cases that failed
//! (optimised program on full infill; the constant 5 °C/min program on hollow walls).
//!
//! **Sintering fit** — the master sintering curve's two parameters from two facts: the TMA
//! onset (1086 °C at 3 °C/min, taken as Ψ = `tma_onset_progress`) and the densification
//! progress of the reference program (from the hollow cuboid's measured shrinkage and the 50 vol%
//! green solids). The shrinkage table itself is SPEC's data, not fitted.

mod debinding_facts;
mod debinding_fit;
mod profile_out;
mod simplex;
mod sintering_fit;

pub use debinding_facts::{debinding_facts, objective};
pub use debinding_fit::{
    DebindFit, DefectCalibration, PORE_OPENING_LN_GAIN, SKIN_DEPTH_RANGE_MM, defect_threshold,
    fit_debinding, from_vector, ln_a_for_peak, to_vector,
};
pub use profile_out::{changed_lines, updated_profile};
pub use simplex::nelder_mead;
pub use sintering_fit::{SinterFit, fit_sintering, sintering_facts};

use super::debinding::{DebindSettings, DebindingResult, debind};
use super::material::ThermalMaterial;
use super::part::{CuboidPose, PartGeometry};
use super::program::{FurnaceProgram, StageRole};
use crate::error::Result;
use serde::Serialize;

/// Whether a fact was used to fit or is a prediction of the fitted model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FactRole {
    Fitted,
    Predicted,
}

/// One SPEC fact next to the model's value.
#[derive(Clone, Debug, Serialize)]
pub struct Fact {
    pub key: &'static str,
    pub description: &'static str,
    pub unit: &'static str,
    pub spec: f64,
    /// SD from SPEC, or the tolerance used where SPEC gives none.
    pub tolerance: f64,
    pub model: f64,
    pub role: FactRole,
    /// |model − spec| ≤ tolerance (for inequality facts: the inequality holds).
    pub ok: bool,
}

pub(crate) fn fact(
    key: &'static str,
    description: &'static str,
    unit: &'static str,
    spec: f64,
    tolerance: f64,
    model: f64,
    role: FactRole,
) -> Fact {
    Fact {
        key,
        description,
        unit,
        spec,
        tolerance,
        model,
        role,
        ok: (model - spec).abs() <= tolerance,
    }
}

/// Reference activation of the decorrelated kinetic parameters: the temperature at which a
/// component's rate constant equals this, 1/s.
pub(crate) const K_REF_PER_S: f64 = 1e-3;
/// Observed (transport-delayed) TGA peaks cost nothing within this of SPEC's, °C...
pub(crate) const PEAK_FREE_C: f64 = 10.0;
/// ...and beyond it, a squared excess in units of this, °C.
pub(crate) const PEAK_TOL_C: f64 = 2.5;
/// Acceptance of the TGA peaks (the "within 15 °C").
pub const PEAK_ACCEPT_C: f64 = 15.0;
/// Weighting tolerance of the filament partial loss (no SD in SPEC; the cuboids' 0.2 %).
pub(crate) const FILAMENT_TOL_PCT: f64 = 0.3;
/// Weighting tolerance of the powder-bed factor ("about one third").
pub(crate) const BED_TOL: f64 = 0.1;
/// Mass loss that counts as the TGA onset, %.
pub const ONSET_LOSS_PCT: f64 = 0.1;

/// The runs every calibration table needs.
pub struct CalibrationRuns {
    pub tga: DebindingResult,
    pub filament: DebindingResult,
    pub full: DebindingResult,
    pub hollow: DebindingResult,
    pub tetra_air: DebindingResult,
    pub tetra_bed: DebindingResult,
    /// The 5 °C/min program on hollow walls (full-program runs only: the defect threshold).
    pub hollow_tga: Option<DebindingResult>,
}

/// Runs the calibration cases with `material` (the whole study program when `full_program`,
/// else only its partial-debinding stage, which is all the fit needs).
pub fn calibration_runs(
    material: &ThermalMaterial,
    settings: &DebindSettings,
    full_program: bool,
) -> Result<CalibrationRuns> {
    let mut study = FurnaceProgram::study();
    if !full_program {
        study.stages.truncate(1);
    }
    let tga = FurnaceProgram::tga_5c_per_min();
    let hollow = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
    let full = PartGeometry::calibration_cuboid(true, CuboidPose::Upright);
    let filament = PartGeometry::filament_piece();
    let tetra = PartGeometry::study_tetrahedron();
    let run = |p: &FurnaceProgram, part: &PartGeometry, bed: bool| {
        debind(material, p, part, bed, settings)
    };
    // Independent runs, two at a time (the machine's cores).
    let ((tga_r, filament_r), ((full_r, hollow_r), ((air, bed), hollow_tga))) = rayon::join(
        || {
            rayon::join(
                || run(&tga, &filament, false),
                || run(&study, &filament, false),
            )
        },
        || {
            rayon::join(
                || rayon::join(|| run(&study, &full, false), || run(&study, &hollow, false)),
                || {
                    rayon::join(
                        || rayon::join(|| run(&study, &tetra, false), || run(&study, &tetra, true)),
                        || full_program.then(|| run(&tga, &hollow, false)),
                    )
                },
            )
        },
    );
    Ok(CalibrationRuns {
        tga: tga_r?,
        filament: filament_r?,
        full: full_r?,
        hollow: hollow_r?,
        tetra_air: air?,
        tetra_bed: bed?,
        hollow_tga: hollow_tga.transpose()?,
    })
}

/// The two sudden-loss peaks of a TGA run: the strongest DTG peak below and above 380 °C
/// (between SPEC's 322 °C and 433 °C).
pub fn tga_peaks(r: &DebindingResult) -> (Option<f64>, Option<f64>) {
    let strongest = |lo: f64, hi: f64| {
        r.rate_peaks
            .iter()
            .filter(|p| p.temp_c >= lo && p.temp_c < hi)
            .max_by(|a, b| a.rate_pct_per_min.total_cmp(&b.rate_pct_per_min))
            .map(|p| p.temp_c)
    };
    (strongest(250.0, 380.0), strongest(380.0, 550.0))
}

pub(crate) fn partial(r: &DebindingResult) -> f64 {
    r.loss_after_role(StageRole::PartialDebinding)
        .unwrap_or(f64::NAN)
}
