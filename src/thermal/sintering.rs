//! Anisotropic linear shrinkage, per direction (PD: build axis; LD: layer plane) and per stage,
//! at two fidelities (SPEC §3).
//!
//! **Empirical** (fast, no kinetics): SPEC's cuboid table, interpolated linearly in the part's
//! infill weight (0 = hollow cuboid, 1 = 100 % infill cuboid), applied per stage the program
//! reaches: debinding + pre-sintering once it reaches the pre-sintering plateau, sintering and
//! the cooling contraction once it reaches the sintering plateau. It is the shrinkage *of the
//! reference program*; a different ramp or dwell does not move it.
//!
//! **Kinetic**: follows the program's temperature history.
//! - Debinding + pre-sintering strain grows with the binder removed: `ε₁(t) = ε₁·m(t)/m_org`
//!   (the mass-loss curve of the debinding model; binder removal lets the powder rearrange, and
//!   in full-infill PD the trapped gas pushes the aligned platelets apart, a negative `ε₁`).
//! - Densification follows a master sintering curve (Su & Johnson, J. Am. Ceram. Soc. 79, 1996):
//!   the work of sintering `Θ(t) = ∫ exp(−Q/RT)/T dt` fixes the progress
//!   `Ψ = 1/(1 + exp(−(ln Θ − a)/b))` from the brown to full density, `ρ = ρ_b + (1 − ρ_b)·Ψ`;
//!   the linear densification strain per direction is the table's, scaled by
//!   `ln(ρ/ρ_b) / ln(ρ_ref/ρ_b)` (1 for the reference program), so the anisotropy factor
//!   `ε_PD/ε_LD` is the calibration's and a longer dwell or slower ramp densifies more.
//! - Thermal strain `α·(T − T_room)` is followed along the way (it is what the curve shows
//!   during heating and the contraction on cooling); final values are at room temperature.
//!
//! Uncertainty at both fidelities: the calibration spread (SD) of the table at the part's
//! infill weight; the kinetic model's own error on other programs is not quantified by SPEC.

use super::debinding::{DebindingResult, GAS_CONSTANT_J_PER_MOL_K};
use super::material::{ShrinkageRow, SinteringParams, ThermalMaterial};
use super::part::PartGeometry;
use super::program::{FurnaceProgram, KELVIN_OFFSET, Timeline};
use crate::error::{Error, Result};
use serde::Serialize;

/// Which shrinkage model runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fidelity {
    /// The calibration table: no kinetics at all.
    Empirical,
    /// Master sintering curve over the program plus debinding-driven strain.
    Kinetic,
}

impl std::str::FromStr for Fidelity {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "empirical" => Ok(Fidelity::Empirical),
            "kinetic" => Ok(Fidelity::Kinetic),
            other => Err(Error::input(
                "--fidelity",
                format!("unknown fidelity '{other}'"),
                "use --fidelity empirical (table, fast) or --fidelity kinetic (follows the program)",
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

/// A point of the shrinkage history (kinetic fidelity): at the furnace temperature, so heating
/// shows thermal expansion.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ShrinkagePoint {
    pub time_min: f64,
    pub temp_c: f64,
    pub ld_pct: f64,
    pub pd_pct: f64,
}

/// The shrinkage prediction for one part and program.
#[derive(Clone, Debug, Serialize)]
pub struct ShrinkagePrediction {
    pub fidelity: Fidelity,
    /// Interpolation weight between the hollow (0) and full (1) calibration cuboids.
    pub infill_weight: f64,
    pub ld: DirectionShrinkage,
    pub pd: DirectionShrinkage,
    /// Shrinkage history (kinetic only).
    pub curve: Option<Vec<ShrinkagePoint>>,
    /// Densification progress Ψ and relative density at the end (kinetic only).
    pub densification_progress: Option<f64>,
    pub relative_density: Option<f64>,
    /// Master-sintering-curve integrand evaluations (0 at the empirical fidelity: no kinetics).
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct ShrinkageTotals {
    pub ld_pct: f64,
    pub ld_sd_pct: f64,
    pub pd_pct: f64,
    pub pd_sd_pct: f64,
}

/// The table at a weight: per stage, (LD, PD) means and SDs, %.
#[derive(Clone, Copy, Debug)]
struct Row {
    pre: [f64; 2],
    pre_sd: [f64; 2],
    sin: [f64; 2],
    sin_sd: [f64; 2],
    tot_sd: [f64; 2],
}

fn row_of(r: &ShrinkageRow) -> Row {
    let q = |a: f64, b: f64| (a * a + b * b).sqrt();
    Row {
        pre: [r.presinter_ld_pct, r.presinter_pd_pct],
        pre_sd: [r.presinter_ld_sd_pct, r.presinter_pd_sd_pct],
        sin: [r.sinter_ld_pct, r.sinter_pd_pct],
        sin_sd: [r.sinter_ld_sd_pct, r.sinter_pd_sd_pct],
        tot_sd: [
            r.total_ld_sd_pct
                .unwrap_or_else(|| q(r.presinter_ld_sd_pct, r.sinter_ld_sd_pct)),
            r.total_pd_sd_pct
                .unwrap_or_else(|| q(r.presinter_pd_sd_pct, r.sinter_pd_sd_pct)),
        ],
    }
}

fn table_at(s: &SinteringParams, w: f64) -> Row {
    let (a, b) = (row_of(&s.hollow), row_of(&s.solid));
    let l = |x: [f64; 2], y: [f64; 2]| [x[0] + w * (y[0] - x[0]), x[1] + w * (y[1] - x[1])];
    Row {
        pre: l(a.pre, b.pre),
        pre_sd: l(a.pre_sd, b.pre_sd),
        sin: l(a.sin, b.sin),
        sin_sd: l(a.sin_sd, b.sin_sd),
        tot_sd: l(a.tot_sd, b.tot_sd),
    }
}

/// Combines fractional stage shrinkages: `1 − Π(1 − s)`.
fn combine(stages: &[f64]) -> f64 {
    1.0 - stages.iter().map(|s| 1.0 - s).product::<f64>()
}

/// Brown (after pre-sintering) and reference (after the reference sintering) relative densities
/// of the hollow calibration cuboid: the green alumina fraction (SPEC §2) divided by the volume
/// ratios of its measured stage shrinkages.
pub fn reference_densities(s: &SinteringParams) -> (f64, f64) {
    let h = &s.hollow;
    let vol = |ld: f64, pd: f64| (1.0 - ld / 100.0).powi(2) * (1.0 - pd / 100.0);
    let brown = s.green_solid_fraction / vol(h.presinter_ld_pct, h.presinter_pd_pct);
    let reference = brown / vol(h.sinter_ld_pct, h.sinter_pd_pct);
    (brown, reference)
}

/// Densification progress of the reference program, from [`reference_densities`].
pub fn reference_progress(s: &SinteringParams) -> f64 {
    let (b, r) = reference_densities(s);
    (r - b) / (1.0 - b)
}

/// Master-sintering-curve progress at `ln_theta`.
pub fn msc_progress(s: &SinteringParams, ln_theta: f64) -> f64 {
    let z = (ln_theta - s.msc_ln_theta_mid) / s.msc_width;
    1.0 / (1.0 + (-z).exp())
}

/// Five-point Gauss–Legendre nodes and weights on [−1, 1].
const GL5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Cumulative work of sintering Θ (s/K) at each of `times` (sorted, piece boundaries among
/// them so that no interval straddles a change of temperature law), and the number of
/// integrand evaluations.
pub fn theta_series(timeline: &Timeline, times: &[f64], q_j_per_mol: f64) -> (Vec<f64>, usize) {
    let q_over_r = q_j_per_mol / GAS_CONSTANT_J_PER_MOL_K;
    let mut theta = Vec::with_capacity(times.len());
    let mut acc = 0.0;
    let mut evals = 0;
    let mut prev = times.first().copied().unwrap_or(0.0);
    for &t in times {
        if t > prev {
            let piece = timeline.piece_at(0.5 * (prev + t));
            let half = 0.5 * (t - prev);
            let mid = 0.5 * (t + prev);
            for (x, w) in GL5 {
                let temp = piece.temp_k(mid + half * x);
                acc += w * half * (-q_over_r / temp).exp() / temp;
            }
            evals += GL5.len();
        }
        theta.push(acc);
        prev = t;
    }
    (theta, evals)
}

/// ln Θ at the end of a program, with `points_per_piece` intervals per piece.
pub fn ln_theta_end(program: &FurnaceProgram, q_kj_per_mol: f64) -> f64 {
    let tl = program.timeline();
    let mut times = Vec::new();
    for p in &tl.pieces {
        for k in 0..=400 {
            times.push(p.t0_s + (p.t1_s - p.t0_s) * k as f64 / 400.0);
        }
    }
    times.dedup();
    let (th, _) = theta_series(&tl, &times, q_kj_per_mol * 1e3);
    th.last().copied().unwrap_or(0.0).ln()
}

/// Predicts the shrinkage of `part` in `program`. The kinetic fidelity needs the debinding
/// result of the same part and program (its mass-loss curve drives the first-stage strain);
/// the empirical one needs neither and computes no kinetics.
pub fn predict(
    material: &ThermalMaterial,
    program: &FurnaceProgram,
    part: &PartGeometry,
    fidelity: Fidelity,
    debinding: Option<&DebindingResult>,
) -> Result<ShrinkagePrediction> {
    let s = &material.sintering;
    let w = part.infill_weight();
    let row = table_at(s, w);
    match fidelity {
        Fidelity::Empirical => Ok(empirical(s, program, w, &row)),
        Fidelity::Kinetic => {
            let d = debinding.ok_or_else(|| {
                Error::Internal("the kinetic shrinkage model needs the debinding curve".into())
            })?;
            Ok(kinetic(material, program, w, &row, d))
        }
    }
}

fn empirical(
    s: &SinteringParams,
    program: &FurnaceProgram,
    w: f64,
    row: &Row,
) -> ShrinkagePrediction {
    let peak = program.peak_temp_c();
    let pre_on = peak >= s.presinter_reference_c - 1.0;
    let sin_on = peak >= s.sinter_reference_c - 1.0;
    let mut notes = Vec::new();
    if !pre_on {
        notes.push(format!(
            "the program peaks at {peak} °C, below the table's pre-sintering plateau ({} °C): no stage of the table applies; use --fidelity kinetic to follow partial debinding",
            s.presinter_reference_c
        ));
    } else if !sin_on {
        notes.push(format!(
            "the program peaks at {peak} °C, between the table's pre-sintering ({} °C) and sintering ({} °C) plateaus: only the first stage applies; use --fidelity kinetic for partial sintering",
            s.presinter_reference_c, s.sinter_reference_c
        ));
    } else if (peak - s.sinter_reference_c).abs() > 1.0 {
        notes.push(format!(
            "the program peaks at {peak} °C, not the table's {} °C: the table gives the reference program's shrinkage; use --fidelity kinetic to follow this program",
            s.sinter_reference_c
        ));
    }
    notes.push(
        "empirical fidelity: SPEC §3's cuboid table for the study's program, interpolated in infill weight; ramps and dwells do not move it"
            .into(),
    );
    let cool = s.cooling_contraction_pct / 100.0;
    let dir = |k: usize| {
        let s1 = if pre_on { row.pre[k] / 100.0 } else { 0.0 };
        let s2 = if sin_on { row.sin[k] / 100.0 } else { 0.0 };
        let sc = if sin_on { cool } else { 0.0 };
        let s2hot = 1.0 - (1.0 - s2) / (1.0 - sc);
        let total = combine(&[s1, s2]);
        let sd = if sin_on {
            row.tot_sd[k]
        } else if pre_on {
            row.pre_sd[k]
        } else {
            0.0
        };
        DirectionShrinkage {
            total_pct: 100.0 * total,
            sd_pct: sd,
            stages: vec![
                StageShrinkage {
                    name: STAGE_PRESINTER,
                    pct: 100.0 * s1,
                    sd_pct: if pre_on { row.pre_sd[k] } else { 0.0 },
                },
                StageShrinkage {
                    name: STAGE_SINTER,
                    pct: 100.0 * s2hot,
                    sd_pct: if sin_on { row.sin_sd[k] } else { 0.0 },
                },
                StageShrinkage {
                    name: STAGE_COOLING,
                    pct: 100.0 * sc,
                    sd_pct: 0.0,
                },
            ],
        }
    };
    ShrinkagePrediction {
        fidelity: Fidelity::Empirical,
        infill_weight: w,
        ld: dir(0),
        pd: dir(1),
        curve: None,
        densification_progress: None,
        relative_density: None,
        kinetic_evaluations: 0,
        notes,
    }
}

fn kinetic(
    material: &ThermalMaterial,
    program: &FurnaceProgram,
    w: f64,
    row: &Row,
    deb: &DebindingResult,
) -> ShrinkagePrediction {
    let s = &material.sintering;
    let tl = program.timeline();
    let times: Vec<f64> = deb.curve.iter().map(|p| p.time_min * 60.0).collect();
    let (theta, evals) = theta_series(&tl, &times, s.msc_activation_kj_per_mol * 1e3);
    let (rho_b, rho_ref) = reference_densities(s);
    let ref_strain = (rho_ref / rho_b).ln();
    let progress = |th: f64| msc_progress(s, if th > 0.0 { th.ln() } else { f64::NEG_INFINITY });
    let dens_scale =
        |psi: f64| (((rho_b + (1.0 - rho_b) * psi) / rho_b).ln() / ref_strain).max(0.0);
    let organic = deb.organic_pct.max(1e-12);
    // True strains of the calibration at this weight (positive = shrink).
    let e1 = [
        -(1.0 - row.pre[0] / 100.0).ln(),
        -(1.0 - row.pre[1] / 100.0).ln(),
    ];
    let e2 = [
        -(1.0 - row.sin[0] / 100.0).ln(),
        -(1.0 - row.sin[1] / 100.0).ln(),
    ];
    let alpha = s.thermal_expansion_per_k;
    let room_k = tl.room_k;
    let mut curve = Vec::with_capacity(times.len());
    let mut peak_k: f64 = room_k;
    let mut last_peak_k: f64 = room_k;
    for (k, p) in deb.curve.iter().enumerate() {
        let frac = (p.mass_loss_pct / organic).clamp(0.0, 1.0);
        let g = dens_scale(progress(theta[k]));
        let temp_k = p.temp_c + KELVIN_OFFSET;
        if temp_k > peak_k {
            peak_k = temp_k;
        }
        let th = -alpha * (temp_k - room_k);
        let at = |d: usize| 100.0 * (1.0 - (-(e1[d] * frac + e2[d] * g + th)).exp());
        curve.push(ShrinkagePoint {
            time_min: p.time_min,
            temp_c: p.temp_c,
            ld_pct: at(0),
            pd_pct: at(1),
        });
        last_peak_k = peak_k;
    }
    let last = deb.curve.last().copied();
    let frac = last.map_or(0.0, |p| (p.mass_loss_pct / organic).clamp(0.0, 1.0));
    let psi = progress(theta.last().copied().unwrap_or(0.0));
    let g = dens_scale(psi);
    let cool = 1.0 - (-alpha * (last_peak_k - room_k)).exp();
    let dir = |d: usize| {
        let eps1 = e1[d] * frac;
        let eps2 = e2[d] * g;
        let total = 1.0 - (-(eps1 + eps2)).exp();
        let s1 = 1.0 - (-eps1).exp();
        let s2 = 1.0 - (1.0 - total) / ((1.0 - s1) * (1.0 - cool));
        DirectionShrinkage {
            total_pct: 100.0 * total,
            sd_pct: row.tot_sd[d],
            stages: vec![
                StageShrinkage {
                    name: STAGE_PRESINTER,
                    pct: 100.0 * s1,
                    sd_pct: row.pre_sd[d],
                },
                StageShrinkage {
                    name: STAGE_SINTER,
                    pct: 100.0 * s2,
                    sd_pct: row.sin_sd[d],
                },
                StageShrinkage {
                    name: STAGE_COOLING,
                    pct: 100.0 * cool,
                    sd_pct: 0.0,
                },
            ],
        }
    };
    let notes = vec![format!(
        "kinetic fidelity: master sintering curve (Q = {} kJ/mol) over this program, debinding-driven first-stage strain; SD is the calibration spread",
        s.msc_activation_kj_per_mol
    )];
    ShrinkagePrediction {
        fidelity: Fidelity::Kinetic,
        infill_weight: w,
        ld: dir(0),
        pd: dir(1),
        curve: Some(curve),
        densification_progress: Some(psi),
        relative_density: Some(rho_b + (1.0 - rho_b) * psi),
        kinetic_evaluations: evals,
        notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::thermal::spec;

    #[test]
    fn reference_densities_follow_spec_green_fraction_and_hollow_table() {
        let m = ThermalMaterial::study();
        let (b, r) = reference_densities(&m.sintering);
        // 0.50 / ((1 − 0.0131)²(1 − 0.012)) = 0.5196; ÷ ((1 − 0.161)²(1 − 0.185)) = 0.906
        assert!((b - 0.5196).abs() < 5e-4, "{b}");
        assert!((r - 0.9058).abs() < 2e-3, "{r}");
    }

    #[test]
    fn empirical_table_reproduces_spec_totals_at_both_ends() {
        let m = ThermalMaterial::study();
        let p = FurnaceProgram::study();
        let hollow =
            PartGeometry::calibration_cuboid(false, crate::thermal::part::CuboidPose::Upright);
        let e = predict(&m, &p, &hollow, Fidelity::Empirical, None).unwrap();
        let (ld, sd) = spec::TOTAL_HOLLOW_LD_PCT;
        assert!((e.ld.total_pct - ld).abs() < sd, "{}", e.ld.total_pct);
        let (pd, sd) = spec::TOTAL_HOLLOW_PD_PCT;
        assert!((e.pd.total_pct - pd).abs() < sd, "{}", e.pd.total_pct);
        assert_eq!(e.kinetic_evaluations, 0);
        // stages multiply to the total
        for d in [&e.ld, &e.pd] {
            let f: Vec<f64> = d.stages.iter().map(|s| s.pct / 100.0).collect();
            assert!((100.0 * combine(&f) - d.total_pct).abs() < 1e-9);
        }
    }

    #[test]
    fn theta_of_an_isothermal_hold_is_exact() {
        // A dwell: Θ = t·exp(−Q/RT)/T exactly.
        let p = FurnaceProgram::from_toml_str(
            "name = \"x\"\nroom_temp_c = 25.0\nstart_temp_c = 1500.0\n[[stage]]\nname = \"d\"\n[[stage.segment]]\nkind = \"dwell\"\ntime_min = 60.0\n",
            "t",
        )
        .unwrap();
        let t = 1500.0 + KELVIN_OFFSET;
        let q = 600e3;
        let exact = 3600.0 * (-q / (GAS_CONSTANT_J_PER_MOL_K * t)).exp() / t;
        assert!((ln_theta_end(&p, 600.0) - exact.ln()).abs() < 1e-9);
    }
}
