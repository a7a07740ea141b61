//! Where a shrinkage prediction stands against its calibration (SPEC §3: "a calibration holds
//! for the program it was measured on"), and which model that calls for.
//!
//! The shrinkage table was measured on one program, the study's three-stage one. Its work of
//! sintering ln Θ (master sintering curve, [`super::msc`]) is in the material profile
//! (`msc_ln_theta_reference`). A program whose ln Θ lies within [`REFERENCE_LN_THETA_TOL`] of
//! it densifies as the calibration did (the master-sintering-curve premise), so the table
//! applies; any other program needs the kinetic model. The regime says how far off the
//! calibration a program is: below the TMA onset nothing sinters; between the onset and the
//! reference densification the curve interpolates between two measured facts; beyond the
//! reference it extrapolates.

use super::super::material::ThermalMaterial;
use super::super::program::FurnaceProgram;
use super::ShrinkageModel;
use super::msc::{ln_theta_end_counted, msc_progress, reference_progress};
use crate::error::{Error, Result};
use serde::Serialize;

/// The program the shipped table was measured on (SPEC §3).
pub const REFERENCE_PROGRAM: &str = "the study's three-stage program (profiles/furnace/study-three-stage.toml: 230 °C 8 h; 1000 °C 2 h; 1600 °C 1 h at 5 °C/min)";

/// Largest |ln Θ − ln Θ_ref| at which the table still applies: 1 % of the work of sintering.
/// Near the reference, total shrinkage moves by ~0.6 % per unit of ln Θ (docs/thermal.md, the
/// dwell sweep), so this is < 0.01 % of shrinkage, far inside the calibration SD (0.5 %).
pub const REFERENCE_LN_THETA_TOL: f64 = 0.01;

/// How far a program is from the calibration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// The calibrated program's densification: the table applies.
    Reference,
    /// Between the TMA onset and the reference densification: interpolation on the curve.
    Interpolated,
    /// Denser than the reference: the curve extrapolates past the measured densification.
    Extrapolated,
    /// Below the TMA onset: the sintering stage is not reached.
    NotSintered,
}

/// A prediction's place against its calibration.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationRange {
    pub reference_program: &'static str,
    /// Work of sintering of the calibrated program and of this one, ln(s/K).
    pub reference_ln_theta: f64,
    pub ln_theta: f64,
    /// Densification progress Ψ (0 brown, 1 dense): the TMA onset's, the reference program's
    /// and this program's.
    pub onset_progress: f64,
    pub reference_progress: f64,
    pub progress: f64,
    pub peak_temp_c: f64,
    pub regime: Regime,
    /// One sentence for reports.
    pub summary: String,
    /// Integrand evaluations spent placing the program (the check itself is kinetic, and cheap).
    pub evaluations: usize,
}

impl CalibrationRange {
    /// Places `program` against `material`'s calibration.
    pub fn of(material: &ThermalMaterial, program: &FurnaceProgram) -> CalibrationRange {
        let s = &material.sintering;
        let (ln_theta, evaluations) = ln_theta_end_counted(program, s.msc_activation_kj_per_mol);
        let progress = msc_progress(s, ln_theta);
        let reference = reference_progress(s);
        let peak = program.peak_temp_c();
        let regime = if progress < s.tma_onset_progress {
            Regime::NotSintered
        } else if (ln_theta - s.msc_ln_theta_reference).abs() <= REFERENCE_LN_THETA_TOL {
            Regime::Reference
        } else if progress <= reference {
            Regime::Interpolated
        } else {
            Regime::Extrapolated
        };
        let summary = match regime {
            Regime::Reference => format!(
                "the calibrated program's densification (ln Θ {ln_theta:.3} vs {:.3}): SPEC §3's table applies",
                s.msc_ln_theta_reference
            ),
            Regime::Interpolated => format!(
                "off the calibration: progress Ψ {progress:.3} lies between the TMA onset ({:.2}) and the calibrated program's {reference:.3} — the master sintering curve interpolates",
                s.tma_onset_progress
            ),
            Regime::Extrapolated => format!(
                "beyond the calibration: progress Ψ {progress:.3} exceeds the calibrated program's {reference:.3} — the master sintering curve extrapolates past the measured densification"
            ),
            Regime::NotSintered => format!(
                "the sintering stage is not reached: the program peaks at {peak:.0} °C and its progress Ψ {progress:.4} stays below the TMA onset's {:.2} ({} °C at {} °C/min) — the part comes out brown (debound and pre-sintered, not dense)",
                s.tma_onset_progress, s.tma_onset_c, s.tma_rate_c_per_min
            ),
        };
        CalibrationRange {
            reference_program: REFERENCE_PROGRAM,
            reference_ln_theta: s.msc_ln_theta_reference,
            ln_theta,
            onset_progress: s.tma_onset_progress,
            reference_progress: reference,
            progress,
            peak_temp_c: peak,
            regime,
            summary,
            evaluations,
        }
    }

    /// Whether the program reaches sintering.
    pub fn sinters(&self) -> bool {
        self.regime != Regime::NotSintered
    }
}

/// The model that runs for `requested` on a program placed at `range`, and why; an explicit
/// empirical request off the calibrated program is refused (the table would silently answer
/// for a program it was not measured on).
pub fn resolve(
    requested: ShrinkageModel,
    range: &CalibrationRange,
    program_origin: &str,
) -> Result<(ShrinkageModel, String)> {
    let table = range.regime == Regime::Reference;
    match requested {
        ShrinkageModel::Auto if table => Ok((
            ShrinkageModel::Empirical,
            format!("empirical (auto): {}", range.summary),
        )),
        ShrinkageModel::Auto => Ok((
            ShrinkageModel::Kinetic,
            format!(
                "kinetic (auto): this program is not the calibrated one — {}",
                range.summary
            ),
        )),
        ShrinkageModel::Empirical if table => Ok((
            ShrinkageModel::Empirical,
            format!("empirical (asked for): {}", range.summary),
        )),
        ShrinkageModel::Empirical => Err(Error::input(
            program_origin,
            format!(
                "the empirical shrinkage table holds only for the program it was measured on, {REFERENCE_PROGRAM}; this one is {}",
                range.summary
            ),
            "use --shrinkage-model auto (the default) or kinetic: the master sintering curve follows this program",
        )),
        ShrinkageModel::Kinetic => Ok((
            ShrinkageModel::Kinetic,
            format!("kinetic (asked for): {}", range.summary),
        )),
    }
}
