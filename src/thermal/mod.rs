//! Thermal treatment (SPEC §3): furnace programs, debinding mass loss, anisotropic sintering
//! shrinkage and pre-compensation.
//!
//! Plain data in, plain data out: a [`FurnaceProgram`], a [`PartGeometry`] and a
//! [`ThermalMaterial`] go in; a [`DebindingResult`], a [`ShrinkagePrediction`] and a
//! [`Compensation`] come out. [`simulate`] runs what a request needs and nothing more: the
//! empirical shrinkage fidelity computes no kinetics at all, and a shrinkage-only request at the
//! empirical fidelity (compensation) does not run the debinding model either.
//!
//! - [`program`]: segments, TOML profiles, temperature history;
//! - [`part`]: the wall-thickness distribution the furnace sees;
//! - [`material`]: the `[debinding]` and `[sintering]` profile sections;
//! - [`debinding`]: binder kinetics + wall transport, mass loss, defect risk;
//! - [`sintering`]: empirical stage table and master-sintering-curve kinetics;
//! - [`compensate`]: scale factors and the compensated mesh;
//! - [`fit`]: the calibration routines and the SPEC facts they reproduce or predict;
//! - [`curves`]: CSV and SVG of the histories;
//! - [`stiff`]: the adaptive Rosenbrock-W integrator.

pub mod compensate;
pub mod curves;
pub mod debinding;
pub mod fit;
pub mod from_slice;
pub mod material;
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
pub use sintering::{Fidelity, ShrinkagePrediction, ShrinkageTotals};

use crate::error::Result;
use serde::Serialize;

/// What a thermal run is asked for.
#[derive(Clone, Copy, Debug)]
pub struct Request<'a> {
    pub material: &'a ThermalMaterial,
    pub program: &'a FurnaceProgram,
    pub part: &'a PartGeometry,
    pub powder_bed: bool,
    pub fidelity: Fidelity,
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
    /// Master-sintering-curve integrand evaluations.
    pub sintering_kinetic_evaluations: usize,
}

/// The result of a thermal run.
#[derive(Clone, Debug, Serialize)]
pub struct ThermalRun {
    pub program: String,
    pub part: PartGeometry,
    pub powder_bed: bool,
    pub fidelity: Fidelity,
    pub debinding: Option<DebindingResult>,
    pub shrinkage: ShrinkagePrediction,
    pub work: Work,
}

/// Runs the models `req` needs: debinding when the mass loss is asked for or the kinetic
/// shrinkage needs its curve; the shrinkage model of the requested fidelity.
pub fn simulate(req: &Request) -> Result<ThermalRun> {
    req.part.validate(&req.part.label)?;
    req.program.check_limit(
        &req.program.origin,
        req.material.sintering.max_temp_c,
        &format!("{}: [sintering] max_temp_c", req.material.origin),
    )?;
    let mut work = Work::default();
    let need_debinding = req.mass_loss || req.fidelity == Fidelity::Kinetic;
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
    work.models.push(match req.fidelity {
        Fidelity::Empirical => "shrinkage: empirical stage table",
        Fidelity::Kinetic => "shrinkage: master sintering curve",
    });
    let shrinkage = sintering::predict(
        req.material,
        req.program,
        req.part,
        req.fidelity,
        debinding.as_ref(),
    )?;
    work.sintering_kinetic_evaluations = shrinkage.kinetic_evaluations;
    Ok(ThermalRun {
        program: req.program.name.clone(),
        part: req.part.clone(),
        powder_bed: req.powder_bed,
        fidelity: req.fidelity,
        debinding: if req.mass_loss { debinding } else { None },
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
    pub fidelity: Fidelity,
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
    pub mass_loss_stages: Vec<debinding::StageLoss>,
    pub defect: DefectRisk,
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
}

impl ThermalSummary {
    /// Summarises a run that includes the mass loss.
    pub fn new(run: &ThermalRun) -> Option<ThermalSummary> {
        let d = run.debinding.as_ref()?;
        let s = &run.shrinkage;
        Some(ThermalSummary {
            program: run.program.clone(),
            part: run.part.label.clone(),
            infill_weight: s.infill_weight,
            powder_bed: run.powder_bed,
            fidelity: run.fidelity,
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
            shrinkage_ld_pct: s.ld.total_pct,
            shrinkage_pd_pct: s.pd.total_pct,
            shrinkage_ld_sd_pct: s.ld.sd_pct,
            shrinkage_pd_sd_pct: s.pd.sd_pct,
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
                })
                .collect(),
            mass_loss_stages: d.stages.clone(),
            defect: d.defect.clone(),
            notes: s.notes.clone(),
            work: run.work.clone(),
        })
    }
}
