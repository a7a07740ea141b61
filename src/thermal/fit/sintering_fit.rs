//! The master sintering curve's fit (TMA onset + the reference program's densification) and the
//! shrinkage facts of SPEC §3 at both models.

use super::{Fact, FactRole, fact};
use crate::error::{Error, Result};
use crate::thermal::debinding::{DebindSettings, debind};
use crate::thermal::material::ThermalMaterial;
use crate::thermal::part::{CuboidPose, PartGeometry};
use crate::thermal::program::FurnaceProgram;
use crate::thermal::sintering::{self, ShrinkageModel};
use crate::thermal::spec;
use serde::Serialize;

/// The master sintering curve's parameters and the facts behind them.
#[derive(Clone, Debug, Serialize)]
pub struct SinterFit {
    pub ln_theta_onset: f64,
    pub ln_theta_reference: f64,
    pub progress_reference: f64,
    pub msc_ln_theta_mid: f64,
    pub msc_width: f64,
    pub facts: Vec<Fact>,
}

/// Fits the MSC from the TMA onset and the reference program's densification; the reference
/// program is the one the shrinkage table was measured with (the shipped study program).
pub fn fit_sintering(material: &ThermalMaterial, reference: &FurnaceProgram) -> Result<SinterFit> {
    let s = &material.sintering;
    let q = s.msc_activation_kj_per_mol;
    let tma =
        FurnaceProgram::constant_ramp(s.tma_rate_c_per_min, s.tma_onset_c, reference.room_temp_c)?;
    let ln_on = sintering::ln_theta_end(&tma, q);
    let ln_ref = sintering::ln_theta_end(reference, q);
    let psi_ref = sintering::reference_progress(s);
    let logit = |p: f64| (p / (1.0 - p)).ln();
    let width = (ln_ref - ln_on) / (logit(psi_ref) - logit(s.tma_onset_progress));
    if !(width.is_finite() && width > 0.0) {
        return Err(Error::input(
            format!("{}: [sintering]", material.origin),
            "the TMA onset and the reference program give no rising master sintering curve",
            "check tma_onset_c, tma_rate_c_per_min and the reference program",
        ));
    }
    let mid = ln_ref - width * logit(psi_ref);
    let mut fitted = material.clone();
    fitted.sintering.msc_ln_theta_mid = mid;
    fitted.sintering.msc_width = width;
    fitted.sintering.msc_ln_theta_reference = ln_ref;
    let facts = sintering_facts(&fitted, reference)?;
    Ok(SinterFit {
        ln_theta_onset: ln_on,
        ln_theta_reference: ln_ref,
        progress_reference: psi_ref,
        msc_ln_theta_mid: mid,
        msc_width: width,
        facts,
    })
}

/// The shrinkage facts of SPEC §3 against `material` on the reference program (both
/// models; the kinetic one runs the debinding model for its first-stage strain).
pub fn sintering_facts(
    material: &ThermalMaterial,
    reference: &FurnaceProgram,
) -> Result<Vec<Fact>> {
    use FactRole::*;
    let settings = DebindSettings {
        sample_dt_s: 120.0,
        ..DebindSettings::default()
    };
    let s = &material.sintering;
    let hollow = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
    let full = PartGeometry::calibration_cuboid(true, CuboidPose::Upright);
    let mut facts = Vec::new();
    let tma =
        FurnaceProgram::constant_ramp(s.tma_rate_c_per_min, s.tma_onset_c, reference.room_temp_c)?;
    let psi_on = sintering::msc_progress(
        s,
        sintering::ln_theta_end(&tma, s.msc_activation_kj_per_mol),
    );
    facts.push(fact(
        "tma_onset_progress",
        "TMA 3 °C/min: densification progress at 1086 °C (the onset)",
        "",
        s.tma_onset_progress,
        0.1 * s.tma_onset_progress,
        psi_on,
        Fitted,
    ));
    let deb_hollow = debind(material, reference, &hollow, false, &settings)?;
    let deb_full = debind(material, reference, &full, false, &settings)?;
    let kin_h = sintering::predict(
        material,
        reference,
        &hollow,
        ShrinkageModel::Kinetic,
        Some(&deb_hollow),
    )?;
    let kin_f = sintering::predict(
        material,
        reference,
        &full,
        ShrinkageModel::Kinetic,
        Some(&deb_full),
    )?;
    let emp_h = sintering::predict(
        material,
        reference,
        &hollow,
        ShrinkageModel::Empirical,
        None,
    )?;
    let emp_f = sintering::predict(material, reference, &full, ShrinkageModel::Empirical, None)?;
    let (tl, tp) = (spec::TOTAL_HOLLOW_LD_PCT, spec::TOTAL_HOLLOW_PD_PCT);
    // 100 % infill totals are not measured: the product of SPEC's stage means, SD in quadrature.
    let comb = |a: (f64, f64), b: (f64, f64)| {
        (
            100.0 * (1.0 - (1.0 - a.0 / 100.0) * (1.0 - b.0 / 100.0)),
            (a.1 * a.1 + b.1 * b.1).sqrt(),
        )
    };
    let fl = comb(spec::PRESINTER_SOLID_LD_PCT, spec::SINTER_SOLID_LD_PCT);
    let fp = comb(spec::PRESINTER_SOLID_PD_PCT, spec::SINTER_SOLID_PD_PCT);
    for (key, desc, target, emp, kin) in [
        (
            "total_hollow_ld_pct",
            "0 % infill total shrinkage, LD",
            tl,
            emp_h.ld.total_pct,
            kin_h.ld.total_pct,
        ),
        (
            "total_hollow_pd_pct",
            "0 % infill total shrinkage, PD",
            tp,
            emp_h.pd.total_pct,
            kin_h.pd.total_pct,
        ),
        (
            "total_full_ld_pct",
            "100 % infill total shrinkage, LD (SPEC stages combined)",
            fl,
            emp_f.ld.total_pct,
            kin_f.ld.total_pct,
        ),
        (
            "total_full_pd_pct",
            "100 % infill total shrinkage, PD (SPEC stages combined)",
            fp,
            emp_f.pd.total_pct,
            kin_f.pd.total_pct,
        ),
    ] {
        facts.push(fact(key, desc, "%", target.0, target.1, emp, Fitted));
        let mut k = fact(key, desc, "%", target.0, target.1, kin, Fitted);
        k.key = match key {
            "total_hollow_ld_pct" => "kinetic_total_hollow_ld_pct",
            "total_hollow_pd_pct" => "kinetic_total_hollow_pd_pct",
            "total_full_ld_pct" => "kinetic_total_full_ld_pct",
            _ => "kinetic_total_full_pd_pct",
        };
        facts.push(k);
    }
    // Predictions.
    let cool = kin_h
        .ld
        .stages
        .iter()
        .find(|s| s.name == sintering::STAGE_COOLING)
        .map_or(f64::NAN, |s| s.pct);
    facts.push(fact(
        "cooling_contraction_pct",
        "contraction on cooling from 1600 °C: α·ΔT vs TMA's 1.34 %",
        "%",
        spec::TMA_COOLING_CONTRACTION_PCT,
        0.1,
        cool,
        Predicted,
    ));
    // Full infill PD after partial debinding (cumulative growth, negative shrinkage).
    let mut partial_prog = reference.clone();
    partial_prog.stages.truncate(1);
    let deb_p = debind(material, &partial_prog, &full, false, &settings)?;
    let kin_p = sintering::predict(
        material,
        &partial_prog,
        &full,
        ShrinkageModel::Kinetic,
        Some(&deb_p),
    )?;
    facts.push(fact(
        "partial_debind_full_pd_pct",
        "100 % infill PD after partial debinding (growth 0.1 ± 0.6 %)",
        "%",
        spec::PARTIAL_DEBIND_SOLID_PD_PCT.0,
        spec::PARTIAL_DEBIND_SOLID_PD_PCT.1,
        kin_p.pd.total_pct,
        Predicted,
    ));
    Ok(facts)
}
