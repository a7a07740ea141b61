//! Thermal treatment (SPEC §3): furnace programs, debinding mass loss, anisotropic sintering
//! shrinkage and pre-compensation.
//!
//! Plain data in, plain data out: a [`FurnaceProgram`], a [`PartGeometry`] (the walls the
//! furnace sees), a print's region map ([`crate::slicer::PrintRegions`]) and a
//! [`ThermalMaterial`] go in; a [`DebindingResult`], a [`StructurePrediction`] (both
//! calibration structures in this program), a [`LocalRun`] (the print's strain field and
//! sintered shape) and a compensation come out. [`simulate`] runs what a request needs and
//! nothing more: the empirical model computes no kinetics at all, and a shrinkage-only request
//! on the calibrated program (compensation) does not run the debinding model either.
//!
//! - [`program`]: segments, TOML profiles, temperature history;
//! - [`part`], [`from_slice`], [`calibration_parts`]: the walls the furnace sees, from the
//!   slicer, for the predicted parts and the calibration parts alike;
//! - [`material`]: the `[debinding]` and `[sintering]` profile sections;
//! - [`debinding`]: binder kinetics + wall transport, mass loss, defect risk, its calibration
//!   range;
//! - [`sintering`]: the shrinkage models (empirical table, master sintering curve), the
//!   calibration range and the model choice;
//! - [`distortion`]: local strains per printed region and the sintered shape (inherent-strain
//!   finite elements);
//! - [`compensate`]: affine scaling, pre-distortion, residual distortion;
//! - [`fit`]: the calibration routines and the SPEC facts they reproduce or predict;
//! - [`curves`], [`overlay`]: CSV and SVG of the histories; the sintered-vs-nominal picture;
//! - [`stiff`]: the adaptive Rosenbrock-W integrator.

pub mod calibration_parts;
pub mod compensate;
pub mod curves;
pub mod debinding;
pub mod distortion;
pub mod fit;
pub mod from_slice;
pub mod material;
pub mod overlay;
pub mod part;
pub mod program;
pub mod sintering;
pub mod spec;
pub mod stiff;

pub use compensate::Compensation;
pub use debinding::{DebindSettings, DebindingResult, DefectRisk};
pub use material::ThermalMaterial;
pub use part::{CuboidPose, PartGeometry, WallClass};
pub use program::{FurnaceProgram, Segment, Stage, StageRole};
pub use sintering::{
    CalibrationRange, ModelChoice, ShrinkageModel, ShrinkagePrediction, ShrinkageTotals,
    StructurePrediction, StructureStrains,
};

use crate::error::Result;
use crate::geometry::{Capsule, Mesh, Vec3};
use crate::slicer::PrintRegions;
use distortion::{LocalPrediction, LocalSettings, Sintering};
use serde::Serialize;

/// The thermal stage's numerics, one preset per fidelity word (fast | standard | paper; the
/// measured trade is in docs/thermal.md): debinding cells across a wall and integrator
/// tolerance, strain-field cell size.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Numerics {
    pub debinding: DebindSettings,
    pub local: LocalSettings,
}

impl Numerics {
    fn with(cells: usize, rtol: f64, cell_mm: f64) -> Numerics {
        let mut d = DebindSettings::default();
        d.cells = cells;
        d.tolerances.rtol = rtol;
        Numerics {
            debinding: d,
            local: LocalSettings {
                cell_mm,
                ..LocalSettings::default()
            },
        }
    }
    /// 6 cells, rtol 1e-3, 1.5 mm strain-field cells.
    pub fn fast() -> Numerics {
        Self::with(6, 1e-3, 1.5)
    }
    /// 12 cells, rtol 1e-4, 1 mm cells (the defaults).
    pub fn standard() -> Numerics {
        Self::with(12, 1e-4, 1.0)
    }
    /// 24 cells, rtol 1e-5, 0.5 mm cells.
    pub fn paper() -> Numerics {
        Self::with(24, 1e-5, 0.5)
    }
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics::standard()
    }
}

/// The local prediction of a print, and what an affine compensation could not remove.
#[derive(Clone, Debug)]
pub struct LocalRun {
    pub prediction: LocalPrediction,
    /// Largest deviation of the predicted sintered part from the nominal one scaled by its
    /// predicted box shrinkage (best-fit rigid alignment), mm: the distortion no uniform scale
    /// undoes (to first order; `aggfab compensate` measures it on the compensated print).
    /// `None` without a mesh.
    pub residual_distortion_mm: Option<f64>,
    /// The nominal part printed and sintered (part frame), and its deviation from the
    /// uniformly shrunk nominal, when a mesh was given.
    pub sintered: Option<Mesh>,
    pub deviation: Option<compensate::Deviation>,
}

/// Predicts the local strains of the print `regions` (printed along `pd` in the part's frame)
/// with the structures' strains in this program: the dimensions of `mesh` (part frame; without
/// one, of the region outlines) and of `capsules`.
pub fn predict_local(
    structures: &sintering::StructureStrains,
    regions: &PrintRegions,
    pd: Vec3,
    mesh: Option<&Mesh>,
    capsules: &[Capsule],
    settings: &LocalSettings,
) -> Result<LocalRun> {
    let s = Sintering::new(regions, pd, structures, settings)?;
    match mesh {
        Some(m) => {
            let prediction = s.predict_mesh(m, capsules)?;
            let (sintered, _) = s.sintered_mesh(m)?;
            let d = s.frame.pd;
            let uniform = m.mapped(
                compensate::scale_map(
                    1.0 - prediction.shrinkage_ld_pct / 100.0,
                    1.0 - prediction.shrinkage_pd_pct / 100.0,
                    d,
                    compensate::anchor(m, d),
                ),
                false,
            );
            let dev = compensate::deviation(&sintered, &uniform, true)?;
            Ok(LocalRun {
                prediction,
                residual_distortion_mm: Some(dev.max_mm),
                sintered: Some(sintered),
                deviation: Some(dev),
            })
        }
        None => {
            let mut pts = Vec::new();
            for l in &regions.layers {
                for r in &l.regions {
                    for p in &r.outline.contour {
                        for z in [l.z_bottom_mm, l.z_top_mm] {
                            pts.push(s.frame.to_part(Vec3::new(p[0], p[1], z)));
                        }
                    }
                }
            }
            Ok(LocalRun {
                prediction: s.predict(&pts, capsules)?,
                residual_distortion_mm: None,
                sintered: None,
                deviation: None,
            })
        }
    }
}

/// What a thermal run is asked for.
#[derive(Clone, Copy, Debug)]
pub struct Request<'a> {
    pub material: &'a ThermalMaterial,
    pub program: &'a FurnaceProgram,
    pub part: &'a PartGeometry,
    pub powder_bed: bool,
    pub shrinkage_model: ShrinkageModel,
    /// Whether the mass-loss curve is wanted (false for compensation).
    pub mass_loss: bool,
    pub settings: DebindSettings,
}

/// What was computed, to make "a run models only what it requires" checkable.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Work {
    /// Models that ran, in order.
    pub models: Vec<&'static str>,
    /// Accepted steps of the stiff debinding integration, summed over wall classes.
    pub debinding_steps: usize,
    /// Master-sintering-curve integrand evaluations of the kinetic shrinkage model.
    pub sintering_kinetic_evaluations: usize,
    /// Integrand evaluations spent placing the program against the calibration (its work of
    /// sintering), which every prediction does to know whether the table applies.
    pub calibration_check_evaluations: usize,
}

/// The result of a thermal run.
#[derive(Clone, Debug, Serialize)]
pub struct ThermalRun {
    pub program: String,
    pub part: PartGeometry,
    pub powder_bed: bool,
    pub debinding: Option<DebindingResult>,
    /// Both calibration structures in this program (what local predictions are made from).
    pub structures: StructurePrediction,
    /// The part as one structure at its infill weight.
    pub shrinkage: ShrinkagePrediction,
    pub work: Work,
}

/// Runs the models `req` needs: debinding when the mass loss is asked for or the kinetic
/// shrinkage needs its curve; the shrinkage model the program calls for.
pub fn simulate(req: &Request) -> Result<ThermalRun> {
    req.part.validate(&req.part.label)?;
    req.program.check_limit(
        &req.program.origin,
        req.material.sintering.max_temp_c,
        &format!("{}: [sintering] max_temp_c", req.material.origin),
    )?;
    let mut work = Work::default();
    let choice = ModelChoice::of(
        req.material,
        req.program,
        req.shrinkage_model,
        &req.program.origin,
    )?;
    work.calibration_check_evaluations = choice.calibration.evaluations;
    let need_debinding = req.mass_loss || sintering::needs_debinding(&choice);
    let debinding = if need_debinding {
        work.models.push("debinding kinetics + wall transport");
        let d = debinding::debind(
            req.material,
            req.program,
            req.part,
            req.powder_bed,
            &req.settings,
        )?;
        work.debinding_steps = d.stats.accepted;
        Some(d)
    } else {
        None
    };
    work.models.push(match choice.model {
        ShrinkageModel::Kinetic => "shrinkage: master sintering curve",
        _ => "shrinkage: empirical stage table",
    });
    let structures =
        sintering::predict_structures(req.material, req.program, &choice, debinding.as_ref())?;
    work.sintering_kinetic_evaluations = structures.kinetic_evaluations;
    let shrinkage = structures.at_weight(req.part.infill_weight());
    Ok(ThermalRun {
        program: req.program.name.clone(),
        part: req.part.clone(),
        powder_bed: req.powder_bed,
        debinding: if req.mass_loss { debinding } else { None },
        structures,
        shrinkage,
        work,
    })
}

/// The flat record `aggfab thermal --json` prints (keys carry units).
#[derive(Clone, Debug, Serialize)]
pub struct ThermalSummary {
    pub program: String,
    pub part: String,
    pub infill_weight: f64,
    pub powder_bed: bool,
    /// Which shrinkage model ran and why (e.g. "kinetic (auto): this program is not the
    /// calibrated one — ...").
    pub shrinkage_model: String,
    /// The model's name alone: "empirical" or "kinetic".
    pub shrinkage_model_used: ShrinkageModel,
    /// Where the program stands against the shrinkage calibration.
    pub shrinkage_calibration: CalibrationRange,
    pub organic_content_pct: f64,
    /// Cumulative loss at the end of the partial-debinding stage (null without one), %.
    pub mass_loss_partial_debind_pct: Option<f64>,
    pub mass_loss_total_pct: f64,
    pub residual_binder_pct: f64,
    pub peak_mass_loss_rate_pct_per_min: f64,
    pub peak_mass_loss_rate_temp_c: f64,
    pub mass_loss_rate_peaks_c: Vec<f64>,
    /// "high" or "low".
    pub defect_risk: &'static str,
    pub defect_risk_index: f64,
    pub defect_criterion: &'static str,
    /// Total linear shrinkage, %, positive = shrinks, and the calibration SD.
    pub shrinkage_ld_pct: f64,
    pub shrinkage_pd_pct: f64,
    pub shrinkage_ld_sd_pct: f64,
    pub shrinkage_pd_sd_pct: f64,
    pub shrinkage_stages: Vec<StageRow>,
    /// How the part's shrinkage was resolved in space: "local ..." (per printed region, from
    /// the slicer's region map) or "uniform ..." (one structure at the infill weight).
    pub strain_model: String,
    /// The local prediction (dimensions along PD and in the layer plane, capsule axes).
    pub local: Option<LocalPrediction>,
    /// What no uniform scale undoes, mm (see [`LocalRun::residual_distortion_mm`]).
    pub residual_distortion_mm: Option<f64>,
    pub mass_loss_stages: Vec<debinding::StageLoss>,
    pub defect: DefectRisk,
    /// Where the mass-loss prediction stands against its calibration.
    pub mass_loss_calibration: debinding::DebindCalibration,
    pub notes: Vec<String>,
    pub work: Work,
}

/// One stage of the shrinkage breakdown.
#[derive(Clone, Debug, Serialize)]
pub struct StageRow {
    pub stage: &'static str,
    pub ld_pct: f64,
    pub ld_sd_pct: f64,
    pub pd_pct: f64,
    pub pd_sd_pct: f64,
    /// Whether the program completes the stage.
    pub reached: bool,
}

impl ThermalSummary {
    /// Summarises a run that includes the mass loss, with its local prediction where the
    /// print's regions were known (its box changes are then the part's shrinkage).
    pub fn new(run: &ThermalRun, local: Option<&LocalRun>) -> Option<ThermalSummary> {
        let d = run.debinding.as_ref()?;
        let s = &run.shrinkage;
        let mut notes = s.notes.clone();
        notes.extend(d.calibration.notes.iter().cloned());
        let (ld, ld_sd, pd, pd_sd, strain_model) = match local {
            Some(l) => {
                let p = &l.prediction;
                (
                    p.shrinkage_ld_pct,
                    p.shrinkage_ld_sd_pct,
                    p.shrinkage_pd_pct,
                    p.shrinkage_pd_sd_pct,
                    p.model.clone(),
                )
            }
            None => {
                notes.push(format!(
                    "uniform strains: the part is described by numbers, not a print, so it shrinks as one structure at infill weight {:.2}; give --part, --shape or --gcode for the local prediction",
                    s.infill_weight
                ));
                (
                    s.ld.total_pct,
                    s.ld.sd_pct,
                    s.pd.total_pct,
                    s.pd.sd_pct,
                    format!(
                        "uniform: one structure at infill weight {:.3} (the linear mix of the two calibration cuboids)",
                        s.infill_weight
                    ),
                )
            }
        };
        Some(ThermalSummary {
            program: run.program.clone(),
            part: run.part.label.clone(),
            infill_weight: s.infill_weight,
            powder_bed: run.powder_bed,
            shrinkage_model: s.model_reason.clone(),
            shrinkage_model_used: s.model,
            shrinkage_calibration: s.calibration.clone(),
            organic_content_pct: d.organic_pct,
            mass_loss_partial_debind_pct: d.loss_after_role(StageRole::PartialDebinding),
            mass_loss_total_pct: d.mass_loss_total_pct,
            residual_binder_pct: d.residual_binder_pct,
            peak_mass_loss_rate_pct_per_min: d.peak_rate_pct_per_min,
            peak_mass_loss_rate_temp_c: d.peak_rate_temp_c,
            mass_loss_rate_peaks_c: d.rate_peaks.iter().map(|p| p.temp_c).collect(),
            defect_risk: d.defect.level,
            defect_risk_index: d.defect.index,
            defect_criterion: d.defect.criterion,
            shrinkage_ld_pct: ld,
            shrinkage_pd_pct: pd,
            shrinkage_ld_sd_pct: ld_sd,
            shrinkage_pd_sd_pct: pd_sd,
            shrinkage_stages: s
                .ld
                .stages
                .iter()
                .zip(&s.pd.stages)
                .map(|(l, p)| StageRow {
                    stage: l.name,
                    ld_pct: l.pct,
                    ld_sd_pct: l.sd_pct,
                    pd_pct: p.pct,
                    pd_sd_pct: p.sd_pct,
                    reached: l.reached && p.reached,
                })
                .collect(),
            strain_model,
            local: local.map(|l| l.prediction.clone()),
            residual_distortion_mm: local.and_then(|l| l.residual_distortion_mm),
            mass_loss_stages: d.stages.clone(),
            defect: d.defect.clone(),
            mass_loss_calibration: d.calibration.clone(),
            notes,
            work: run.work.clone(),
        })
    }
}
