//! Anisotropic linear shrinkage of the two calibration structures (SPEC §3: contour only, the
//! hollow cuboid; fully infilled, the 100 % cuboid) per direction (PD: build axis; LD: layer
//! plane) and per stage, for a furnace program, by one of two models:
//!
//! - **empirical** ([`table`]): SPEC's cuboid table, no kinetics; it holds for the program it
//!   was measured on and nowhere else;
//! - **kinetic** ([`kinetic`]): the master sintering curve ([`msc`]) over the program plus the
//!   debinding-driven first-stage strain; it reproduces the table on the calibrated program.
//!
//! [`range`] places a program against the calibration (the calibrated program's densification,
//! interpolation between the TMA onset and it, extrapolation beyond, or no sintering at all) and
//! picks the model: [`ShrinkageModel::Auto`], the default, runs the table where it applies and
//! the kinetic model everywhere else; an explicit empirical request off the calibrated program
//! is refused. A stage the program does not reach is flagged (`reached: false`) and named in the
//! notes, never dropped.
//!
//! A part made of one structure mixed at an infill weight `w` (0 hollow, 1 full) takes the
//! linear mix of the two structures' strains ([`StructurePrediction::at_weight`]); a part whose
//! regions are known gets its own strain per region (`thermal::distortion`).
//!
//! Uncertainty: the calibration spread (SD) of each structure, the two structures independent
//! (different cuboids), so a mix at `w` has `σ² = (1−w)²σ_h² + w²σ_s²`; the kinetic model's own
//! error on other programs is not quantified by SPEC (docs/thermal.md gives its sensitivity to
//! the one assumed parameter, Q).

mod kinetic;
pub mod msc;
pub mod range;
pub mod sweep;
mod table;

pub use kinetic::BINDER_REMOVED_REACHED;
pub use msc::{
    densification_scale, ln_theta_end, msc_progress, reference_densities, reference_progress,
    theta_series,
};
pub use range::{CalibrationRange, REFERENCE_LN_THETA_TOL, REFERENCE_PROGRAM, Regime};

use super::debinding::DebindingResult;
use super::material::ThermalMaterial;
use super::part::PartGeometry;
use super::program::FurnaceProgram;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which shrinkage model to run.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum ShrinkageModel {
    /// The table on the program it was measured on, the kinetic model on any other.
    #[default]
    Auto,
    /// SPEC §3's calibration table (no kinetics); refused off the calibrated program.
    Empirical,
    /// Master sintering curve over the program plus debinding-driven first-stage strain.
    Kinetic,
}

impl ShrinkageModel {
    pub fn name(self) -> &'static str {
        match self {
            ShrinkageModel::Auto => "auto",
            ShrinkageModel::Empirical => "empirical",
            ShrinkageModel::Kinetic => "kinetic",
        }
    }
}

impl std::fmt::Display for ShrinkageModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ShrinkageModel {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(ShrinkageModel::Auto),
            "empirical" => Ok(ShrinkageModel::Empirical),
            "kinetic" => Ok(ShrinkageModel::Kinetic),
            other => Err(Error::input(
                "shrinkage model",
                format!("unknown shrinkage model '{other}'"),
                "use auto (the default: the table on its own program, the kinetic model elsewhere), empirical or kinetic",
            )),
        }
    }
}

/// Stage names, in program order.
pub const STAGE_PRESINTER: &str = "debinding + pre-sintering";
pub const STAGE_SINTER: &str = "sintering (at temperature)";
pub const STAGE_COOLING: &str = "cooling (thermal contraction)";

/// Shrinkage of one stage, %, positive = shrinks.
#[derive(Clone, Debug, Serialize)]
pub struct StageShrinkage {
    pub name: &'static str,
    pub pct: f64,
    pub sd_pct: f64,
    /// Whether the program completes this stage (binder gone; TMA onset passed). A stage not
    /// reached still carries what the model gives for it (partial debinding's strain, a
    /// sub-onset densification), and the prediction's notes say so.
    pub reached: bool,
}

impl StageShrinkage {
    fn reached(name: &'static str, pct: f64, sd_pct: f64) -> StageShrinkage {
        StageShrinkage {
            name,
            pct,
            sd_pct,
            reached: true,
        }
    }
}

/// One direction's prediction.
#[derive(Clone, Debug, Serialize)]
pub struct DirectionShrinkage {
    /// Total linear shrinkage from the printed to the sintered part, cold, %.
    pub total_pct: f64,
    /// Its uncertainty (SD of the calibration), %.
    pub sd_pct: f64,
    /// The stages; `1 − Π(1 − s_stage) = total`.
    pub stages: Vec<StageShrinkage>,
}

/// A point of the shrinkage history (kinetic model): at the furnace temperature, so heating
/// shows thermal expansion.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ShrinkagePoint {
    pub time_min: f64,
    pub temp_c: f64,
    pub ld_pct: f64,
    pub pd_pct: f64,
}

/// What the program does to one calibration structure.
#[derive(Clone, Debug, Serialize)]
pub struct StructureShrinkage {
    pub ld: DirectionShrinkage,
    pub pd: DirectionShrinkage,
    /// Shrinkage history (kinetic model only).
    pub curve: Option<Vec<ShrinkagePoint>>,
}

/// The model that runs on a program, why, and where the program stands.
#[derive(Clone, Debug, Serialize)]
pub struct ModelChoice {
    /// Empirical or kinetic (never auto).
    pub model: ShrinkageModel,
    pub requested: ShrinkageModel,
    /// Which model runs and why, in one sentence.
    pub reason: String,
    pub calibration: CalibrationRange,
}

impl ModelChoice {
    /// Places `program` and resolves `requested` (an explicit empirical request off the
    /// calibrated program is an input error naming `program_origin`).
    pub fn of(
        material: &ThermalMaterial,
        program: &FurnaceProgram,
        requested: ShrinkageModel,
        program_origin: &str,
    ) -> Result<ModelChoice> {
        let calibration = CalibrationRange::of(material, program);
        let (model, reason) = range::resolve(requested, &calibration, program_origin)?;
        Ok(ModelChoice {
            model,
            requested,
            reason,
            calibration,
        })
    }
}

/// Both calibration structures in one program: what every part prediction is made from.
#[derive(Clone, Debug, Serialize)]
pub struct StructurePrediction {
    pub choice: ModelChoice,
    /// Contour only (the 0 % infill cuboid).
    pub hollow: StructureShrinkage,
    /// Fully infilled (the 100 % infill cuboid, bloating included).
    pub solid: StructureShrinkage,
    /// Densification progress Ψ and relative density at the end (kinetic model only).
    pub densification_progress: Option<f64>,
    pub relative_density: Option<f64>,
    /// Master-sintering-curve integrand evaluations of the model itself (0 for the table).
    pub kinetic_evaluations: usize,
    pub notes: Vec<String>,
}

/// The shrinkage prediction of a part taken as one structure at an infill weight.
#[derive(Clone, Debug, Serialize)]
pub struct ShrinkagePrediction {
    pub model: ShrinkageModel,
    /// Which model ran and why.
    pub model_reason: String,
    pub calibration: CalibrationRange,
    /// Interpolation weight between the hollow (0) and full (1) calibration structures.
    pub infill_weight: f64,
    pub ld: DirectionShrinkage,
    pub pd: DirectionShrinkage,
    /// Shrinkage history (kinetic only).
    pub curve: Option<Vec<ShrinkagePoint>>,
    pub densification_progress: Option<f64>,
    pub relative_density: Option<f64>,
    /// Master-sintering-curve integrand evaluations (0 for the table: no kinetics).
    pub kinetic_evaluations: usize,
    pub notes: Vec<String>,
}

impl ShrinkagePrediction {
    /// Total shrinkage (LD, PD) as fractions.
    pub fn totals(&self) -> (f64, f64) {
        (self.ld.total_pct / 100.0, self.pd.total_pct / 100.0)
    }

    /// The totals and their SDs, % (what compensation and the sintered shape need).
    pub fn summary(&self) -> ShrinkageTotals {
        ShrinkageTotals {
            ld_pct: self.ld.total_pct,
            ld_sd_pct: self.ld.sd_pct,
            pd_pct: self.pd.total_pct,
            pd_sd_pct: self.pd.sd_pct,
        }
    }
}

/// Total linear shrinkage per direction with its calibration SD, % (positive = shrinks).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShrinkageTotals {
    pub ld_pct: f64,
    pub ld_sd_pct: f64,
    pub pd_pct: f64,
    pub pd_sd_pct: f64,
}

/// Combines fractional stage shrinkages: `1 − Π(1 − s)`.
pub fn combine(stages: &[f64]) -> f64 {
    1.0 - stages.iter().map(|s| 1.0 - s).product::<f64>()
}

/// Linear mix of two directions' predictions at weight `w` (0: `a`, 1: `b`): totals and
/// stages linear, SDs of independent structures in quadrature, the stage at temperature the
/// residual so that the stages still multiply to the total.
fn mix_direction(a: &DirectionShrinkage, b: &DirectionShrinkage, w: f64) -> DirectionShrinkage {
    let lin = |x: f64, y: f64| x + w * (y - x);
    let quad = |x: f64, y: f64| ((1.0 - w) * x).hypot(w * y);
    let total = lin(a.total_pct, b.total_pct);
    let mut stages: Vec<StageShrinkage> = a
        .stages
        .iter()
        .zip(&b.stages)
        .map(|(x, y)| StageShrinkage {
            name: x.name,
            pct: lin(x.pct, y.pct),
            sd_pct: quad(x.sd_pct, y.sd_pct),
            reached: x.reached && y.reached,
        })
        .collect();
    if let Some(i) = stages.iter().position(|s| s.name == STAGE_SINTER) {
        let others: f64 = stages
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != i)
            .map(|(_, s)| 1.0 - s.pct / 100.0)
            .product();
        stages[i].pct = 100.0 * (1.0 - (1.0 - total / 100.0) / others);
    }
    DirectionShrinkage {
        total_pct: total,
        sd_pct: quad(a.sd_pct, b.sd_pct),
        stages,
    }
}

/// The total engineering strains `e = −s` (fractions, negative = shrinks) of the two
/// structures, `[LD, PD]`, with their calibration SDs: all a local prediction needs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureStrains {
    pub hollow: [f64; 2],
    pub solid: [f64; 2],
    pub hollow_sd: [f64; 2],
    pub solid_sd: [f64; 2],
}

impl StructurePrediction {
    /// The two structures' total strains and SDs.
    pub fn strains(&self) -> StructureStrains {
        let e = |s: &StructureShrinkage| [-s.ld.total_pct / 100.0, -s.pd.total_pct / 100.0];
        let sd = |s: &StructureShrinkage| [s.ld.sd_pct / 100.0, s.pd.sd_pct / 100.0];
        StructureStrains {
            hollow: e(&self.hollow),
            solid: e(&self.solid),
            hollow_sd: sd(&self.hollow),
            solid_sd: sd(&self.solid),
        }
    }

    /// A part of one structure at infill weight `w` (clamped to 0..1).
    pub fn at_weight(&self, w: f64) -> ShrinkagePrediction {
        let w = w.clamp(0.0, 1.0) + 0.0;
        let (h, s) = (&self.hollow, &self.solid);
        let curve = match (&h.curve, &s.curve) {
            (Some(a), Some(b)) => Some(
                a.iter()
                    .zip(b)
                    .map(|(p, q)| ShrinkagePoint {
                        time_min: p.time_min,
                        temp_c: p.temp_c,
                        ld_pct: p.ld_pct + w * (q.ld_pct - p.ld_pct),
                        pd_pct: p.pd_pct + w * (q.pd_pct - p.pd_pct),
                    })
                    .collect(),
            ),
            _ => None,
        };
        ShrinkagePrediction {
            model: self.choice.model,
            model_reason: self.choice.reason.clone(),
            calibration: self.choice.calibration.clone(),
            infill_weight: w,
            ld: mix_direction(&h.ld, &s.ld, w),
            pd: mix_direction(&h.pd, &s.pd, w),
            curve,
            densification_progress: self.densification_progress,
            relative_density: self.relative_density,
            kinetic_evaluations: self.kinetic_evaluations,
            notes: self.notes.clone(),
        }
    }
}

/// Whether `choice` needs the debinding model's mass-loss curve (the kinetic model does).
pub fn needs_debinding(choice: &ModelChoice) -> bool {
    choice.model == ShrinkageModel::Kinetic
}

/// Runs the chosen model on both calibration structures. The kinetic model needs the debinding
/// result of the part in the same program (its mass-loss curve drives the first-stage strain);
/// the table needs neither and computes no kinetics.
pub fn predict_structures(
    material: &ThermalMaterial,
    program: &FurnaceProgram,
    choice: &ModelChoice,
    debinding: Option<&DebindingResult>,
) -> Result<StructurePrediction> {
    let s = &material.sintering;
    let mut notes = vec![choice.reason.clone()];
    let sinters = choice.calibration.sinters();
    let out = match choice.model {
        ShrinkageModel::Kinetic => {
            let d = debinding.ok_or_else(|| {
                Error::Internal("the kinetic shrinkage model needs the debinding curve".into())
            })?;
            let h = kinetic::history(s, program, d);
            let psi = kinetic::final_progress(s, &h);
            let (rho_b, _) = reference_densities(s);
            let removed = kinetic::binder_removed(d);
            if removed < BINDER_REMOVED_REACHED {
                notes.push(format!(
                    "debinding + pre-sintering not reached: {:.1} % of the binder is still in the part at the end of the program, so the first-stage strain is {:.0} % of the calibration's",
                    100.0 * (1.0 - removed),
                    100.0 * removed
                ));
            }
            if !sinters {
                notes.push(format!(
                    "sintering not reached: {}",
                    choice.calibration.summary
                ));
            }
            notes.push(format!(
                "kinetic model: master sintering curve (Q = {} kJ/mol) over this program, debinding-driven first-stage strain; SD is the calibration spread (the model's own error off the calibrated program is not quantified by SPEC)",
                s.msc_activation_kj_per_mol
            ));
            StructurePrediction {
                choice: choice.clone(),
                hollow: kinetic::structure(s, program, &s.hollow, d, &h, sinters),
                solid: kinetic::structure(s, program, &s.solid, d, &h, sinters),
                densification_progress: Some(psi),
                relative_density: Some(rho_b + (1.0 - rho_b) * psi),
                kinetic_evaluations: h.evaluations,
                notes,
            }
        }
        _ => {
            notes.push(
                "empirical model: SPEC §3's cuboid table, valid for the program it was measured on"
                    .into(),
            );
            let [hl, hp] = table::structure(s, &s.hollow);
            let [sl, sp] = table::structure(s, &s.solid);
            StructurePrediction {
                choice: choice.clone(),
                hollow: StructureShrinkage {
                    ld: hl,
                    pd: hp,
                    curve: None,
                },
                solid: StructureShrinkage {
                    ld: sl,
                    pd: sp,
                    curve: None,
                },
                densification_progress: None,
                relative_density: None,
                kinetic_evaluations: 0,
                notes,
            }
        }
    };
    Ok(out)
}

/// Predicts the shrinkage of `part` (one structure at its infill weight) in `program` with the
/// `requested` model; the kinetic model needs `debinding` of the same part and program.
pub fn predict(
    material: &ThermalMaterial,
    program: &FurnaceProgram,
    part: &PartGeometry,
    requested: ShrinkageModel,
    debinding: Option<&DebindingResult>,
) -> Result<ShrinkagePrediction> {
    let choice = ModelChoice::of(material, program, requested, &program.origin)?;
    Ok(predict_structures(material, program, &choice, debinding)?.at_weight(part.infill_weight()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::thermal::part::CuboidPose;
    use crate::thermal::spec;

    #[test]
    fn empirical_table_reproduces_spec_totals_at_both_ends() {
        let m = ThermalMaterial::study();
        let p = FurnaceProgram::study();
        let hollow = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
        let e = predict(&m, &p, &hollow, ShrinkageModel::Empirical, None).unwrap();
        let (ld, sd) = spec::TOTAL_HOLLOW_LD_PCT;
        assert!((e.ld.total_pct - ld).abs() < sd, "{}", e.ld.total_pct);
        let (pd, sd) = spec::TOTAL_HOLLOW_PD_PCT;
        assert!((e.pd.total_pct - pd).abs() < sd, "{}", e.pd.total_pct);
        assert_eq!(e.kinetic_evaluations, 0);
        assert_eq!(e.calibration.regime, Regime::Reference);
        // stages multiply to the total, at the ends and in a mix
        let choice = ModelChoice::of(&m, &p, ShrinkageModel::Auto, "p").unwrap();
        assert_eq!(choice.model, ShrinkageModel::Empirical);
        let sp = predict_structures(&m, &p, &choice, None).unwrap();
        for w in [0.0, 0.3, 1.0] {
            let e = sp.at_weight(w);
            for d in [&e.ld, &e.pd] {
                let f: Vec<f64> = d.stages.iter().map(|s| s.pct / 100.0).collect();
                assert!((100.0 * combine(&f) - d.total_pct).abs() < 1e-9);
                assert!(d.stages.iter().all(|s| s.reached));
            }
        }
        // Independent structures: at w = ½ the SD is √(σh² + σs²)/2 (LD: 0.5 and 0.539).
        let mid = sp.at_weight(0.5);
        let sd_s = 0.5f64.hypot(0.2); // solid LD: stage SDs in quadrature (no measured total)
        assert!((mid.ld.sd_pct - 0.5 * 0.5f64.hypot(sd_s)).abs() < 1e-12);
    }

    #[test]
    fn explicit_empirical_is_refused_off_the_calibrated_program() {
        let m = ThermalMaterial::study();
        let text =
            crate::thermal::program::STUDY_PROGRAM_TOML.replace("to_c = 1600.0", "to_c = 1590.0");
        let p = FurnaceProgram::from_toml_str(&text, "p1590.toml").unwrap();
        let e = ModelChoice::of(&m, &p, ShrinkageModel::Empirical, "p1590.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("p1590.toml") && e.contains("kinetic"), "{e}");
        let c = ModelChoice::of(&m, &p, ShrinkageModel::Auto, "p1590.toml").unwrap();
        assert_eq!(c.model, ShrinkageModel::Kinetic);
        assert_eq!(c.calibration.regime, Regime::Interpolated);
        assert!(c.reason.starts_with("kinetic (auto)"), "{}", c.reason);
    }
}
