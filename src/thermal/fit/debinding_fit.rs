//! The debinding fit: the parameter vector, its bounds, the defect threshold, and the restarted
//! simplex over SPEC §3's fitted subset.

use super::simplex::nelder_mead;
use super::{CalibrationRuns, Fact, K_REF_PER_S, calibration_runs, debinding_facts, objective};
use crate::error::{Error, Result};
use crate::thermal::debinding::{DebindSettings, GAS_CONSTANT_J_PER_MOL_K};
use crate::thermal::material::{DebindingParams, ThermalMaterial};
use crate::thermal::program::KELVIN_OFFSET;
use crate::thermal::spec;
use serde::Serialize;

/// Indices of the fitted components: stearic acid, EVA deacetylation, EVA backbone.
const SA: usize = 0;
const EVA1: usize = 1;
const EVA2: usize = 2;

/// ln A (A in 1/s) of a first-order reaction whose rate peaks at `peak_c` under a constant
/// heating rate `rate_c_per_min`: Kissinger's condition, exact for first order,
/// `A = Ea·β/(R·Tp²)·exp(Ea/(R·Tp))`.
pub fn ln_a_for_peak(activation_kj_per_mol: f64, peak_c: f64, rate_c_per_min: f64) -> f64 {
    let ea = activation_kj_per_mol * 1e3;
    let tp = peak_c + KELVIN_OFFSET;
    let beta = rate_c_per_min / 60.0;
    (ea * beta / (GAS_CONSTANT_J_PER_MOL_K * tp * tp)).ln() + ea / (GAS_CONSTANT_J_PER_MOL_K * tp)
}

/// The fit's parameter vector: `[T_SA, log10 D, log10 δ, log10 m_SA, log10 D_w]`: the
/// temperature (°C) at which stearic acid's rate constant is 10⁻³/s, the melt diffusivity at
/// 230 °C (mm²/min), the oxidised skin's depth (mm), stearic acid's mobility, and the powder
/// bed's wicking diffusivity at 230 °C (mm²/min). The two EVA steps' ln A follow from their
/// intrinsic peaks at SPEC's 322 °C and 433 °C ([`ln_a_for_peak`]); the skin oxidises with the
/// first EVA step's kinetics; the pore-opening gain is fixed at [`PORE_OPENING_LN_GAIN`].
pub fn to_vector(p: &DebindingParams) -> Vec<f64> {
    let c = &p.components[SA];
    vec![
        c.activation_kj_per_mol * 1e3
            / (GAS_CONSTANT_J_PER_MOL_K * (c.ln_a_per_s - K_REF_PER_S.ln()))
            - KELVIN_OFFSET,
        p.diffusivity_mm2_per_min.log10(),
        p.skin_depth_mm.max(1e-9).log10(),
        c.mobility.log10(),
        p.powder_bed_wicking_mm2_per_min.max(1e-12).log10(),
    ]
}

/// ln of the transport gain once the binder is gone: gas diffusion in the open sub-µm pores
/// (Knudsen regime, ~1–10 mm²/s) against small molecules through a powder-filled polymer melt
/// (~10⁻⁴ mm²/s): about 10⁴.
pub const PORE_OPENING_LN_GAIN: f64 = 9.21;
/// Bounds of the skin depth, mm: a visible brown skin, 5–100 µm.
pub const SKIN_DEPTH_RANGE_MM: (f64, f64) = (0.005, 0.1);

/// Inverse of [`to_vector`] on top of `base` (which supplies everything not fitted).
pub fn from_vector(base: &DebindingParams, x: &[f64]) -> DebindingParams {
    let mut p = base.clone();
    let sa = &mut p.components[SA];
    sa.ln_a_per_s = K_REF_PER_S.ln()
        + sa.activation_kj_per_mol * 1e3 / (GAS_CONSTANT_J_PER_MOL_K * (x[0] + KELVIN_OFFSET));
    sa.mobility = 10f64.powf(x[3]);
    for (i, peak) in [(EVA1, spec::TGA_PEAK_1_C), (EVA2, spec::TGA_PEAK_2_C)] {
        let c = &mut p.components[i];
        c.ln_a_per_s = ln_a_for_peak(c.activation_kj_per_mol, peak, spec::TGA_RATE_C_PER_MIN);
    }
    p.diffusivity_mm2_per_min = 10f64.powf(x[1]);
    p.skin_depth_mm = 10f64.powf(x[2]);
    p.skin_oxidation_ln_a_per_s = p.components[EVA1].ln_a_per_s;
    p.skin_oxidation_activation_kj_per_mol = p.components[EVA1].activation_kj_per_mol;
    p.pore_opening_ln_gain = PORE_OPENING_LN_GAIN;
    p.powder_bed_wicking_mm2_per_min = 10f64.powf(x[4]);
    p
}

fn plausible(x: &[f64]) -> bool {
    (100.0..600.0).contains(&x[0])
        && (-9.0..2.0).contains(&x[1])
        && (SKIN_DEPTH_RANGE_MM.0.log10()..=SKIN_DEPTH_RANGE_MM.1.log10()).contains(&x[2])
        && (-1.0..6.0).contains(&x[3])
        && (-12.0..2.0).contains(&x[4])
}

/// The outcome of a debinding fit.
#[derive(Clone, Debug, Serialize)]
pub struct DebindFit {
    pub params: DebindingParams,
    pub vector: Vec<f64>,
    pub objective: f64,
    pub evaluations: usize,
    pub facts: Vec<Fact>,
    pub defect: DefectCalibration,
}

/// The defect threshold and the cases that place it.
#[derive(Clone, Debug, Serialize)]
pub struct DefectCalibration {
    /// Peak gas held at the wall centre in each case, % of the local mass.
    pub optimised_hollow_pct: f64,
    pub optimised_full_pct: f64,
    pub tga_hollow_pct: f64,
    pub critical_pct: f64,
    /// The passing case is below the failing ones (a threshold exists).
    pub separable: bool,
}

/// Places c_crit between the passing and failing cases of SPEC §3 (runs with the full program).
pub fn defect_threshold(runs: &CalibrationRuns) -> DefectCalibration {
    let pass = runs.hollow.defect.trapped_gas_pct;
    let tga = runs
        .hollow_tga
        .as_ref()
        .map_or(f64::NAN, |r| r.defect.trapped_gas_pct);
    let fail = runs.full.defect.trapped_gas_pct.min(tga);
    DefectCalibration {
        optimised_hollow_pct: pass,
        optimised_full_pct: runs.full.defect.trapped_gas_pct,
        tga_hollow_pct: tga,
        critical_pct: (pass * fail).sqrt(),
        separable: pass < fail,
    }
}

/// Fits the debinding parameters starting from `start`'s (at most `max_evals` objective
/// evaluations), then places the defect threshold and tabulates all facts.
pub fn fit_debinding(
    start: &ThermalMaterial,
    settings: &DebindSettings,
    max_evals: usize,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<DebindFit> {
    if start.debinding.components.len() != 3
        || start.debinding.components[EVA1].order != 1.0
        || start.debinding.components[EVA2].order != 1.0
    {
        return Err(Error::input(
            format!("{}: [debinding]", start.origin),
            "the fit expects three components (stearic acid, then the two first-order EVA steps)",
            "start the fit from the shipped profile",
        ));
    }
    let base = start.debinding.clone();
    let eval = |x: &[f64]| -> f64 {
        if !plausible(x) {
            return 1e12;
        }
        let mut m = start.clone();
        m.debinding = from_vector(&base, x);
        match calibration_runs(&m, settings, false) {
            Ok(r) => objective(&r),
            Err(_) => 1e12,
        }
    };
    let x0 = to_vector(&base);
    let steps = [15.0, 0.3, 0.2, 0.5, 0.3];
    // Restarted simplex: a fresh simplex around the best point until a restart gains nothing.
    let (mut x, mut fx, mut evals) = nelder_mead(&eval, &x0, &steps, max_evals, 1e-6, progress);
    while evals < max_evals {
        let (x2, f2, e2) = nelder_mead(&eval, &x, &steps, max_evals - evals, 1e-6, progress);
        evals += e2;
        let gain = fx - f2;
        if f2 < fx {
            x = x2;
            fx = f2;
        }
        if gain < 1e-4 {
            break;
        }
    }
    let mut fitted = start.clone();
    fitted.debinding = from_vector(&base, &x);
    let runs = calibration_runs(&fitted, settings, true)?;
    let defect = defect_threshold(&runs);
    fitted.debinding.defect_critical_trapped_gas_pct = defect.critical_pct;
    let runs = calibration_runs(&fitted, settings, true)?;
    Ok(DebindFit {
        params: fitted.debinding.clone(),
        vector: x,
        objective: fx,
        evaluations: evals,
        facts: debinding_facts(&runs),
        defect,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_vector_round_trips() {
        let m = ThermalMaterial::study();
        let x = to_vector(&m.debinding);
        let y = to_vector(&from_vector(&m.debinding, &x));
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b).abs() < 1e-9, "{x:?} vs {y:?}");
        }
        // The shipped ln A of the EVA steps are the Kissinger values of SPEC's peaks (to the
        // profile's 6 decimals).
        let p = from_vector(&m.debinding, &x);
        for (a, b) in p.components.iter().zip(&m.debinding.components) {
            assert!((a.ln_a_per_s - b.ln_a_per_s).abs() < 1e-5, "{}", a.name);
        }
    }
}
