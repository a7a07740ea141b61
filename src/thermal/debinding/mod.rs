//! Debinding: binder decomposition kinetics coupled to transport across the walls.
//!
//! Model (per wall class, a slab of thickness `L` vented at one face, SPEC §3):
//! - each binder component `i` (mass share `w_i`) converts as
//!   `dβ_i/dt = −A_i·exp(−Ea_i/RT)·β_i^n_i`, `β = 1 − α` the unconverted share, releasing a
//!   mobile species (stearic acid vapour/melt, acetic acid, backbone fragments);
//! - the released species diffuse to the vented face,
//!   each species its own: `∂c_i/∂t = m_i·D(T)·∂²c_i/∂x² + w_i·A_i·exp(−Ea_i/RT)·β_i^n_i`, no
//!   flux at `x = 0`, and leave through the surface skin with flux `m_i·h·c_i(L)`. `m_i` is the
//!   species' mobility relative to the gases (the liquid stearic acid migrates by capillarity
//!   far faster than acetic acid diffuses);
//! - the skin is the dense brown oxidised layer that forms on the surface in air (SPEC §3): its
//!   resistance `1/h` grows with the oxidation time at temperature, `1/h = G·τ`,
//!   `τ = ∫ exp(−E_t/R·(1/T − 1/T_ref)) dt`; a part buried in a powder bed (which wicks the melt
//!   away) grows none (a perfect sink, or the profile's finite coefficient);
//! - in air the binder in a surface zone of depth `δ` oxidises (the brown skin itself) and its
//!   products leave at once: `dσ/dt = −k_ox(T)·σ` for the zone's unoxidised share `σ`, the zone
//!   being `min(δ/L, 1)` of the wall — the extra loss of thin walls, which grows with the
//!   surface-to-volume ratio (SPEC §3);
//! - in a powder bed the unconverted melt itself is wicked out by capillarity (SPEC §3):
//!   `∂β_i/∂t += m_i·D_w·∂²β_i/∂x²` with the bed as a sink at the surface; in air the melt
//!   cannot leave as a liquid;
//! - `D` and `h` follow one Arrhenius law from their values at `diffusivity_ref_c`, and grow
//!   as the binder leaves and opens the pore network: `× exp(κ·φ)`, `φ` the local converted
//!   share of the binder (cell by cell; the skin with its cell's). Before any removal the
//!   species must diffuse through the binder melt; once it is gone, through open pores.
//!
//! Mass loss is what has left through the surface. A part is the volume-weighted sum of its
//! wall classes. Discretised by finite volumes (cell-centred), integrated by the stiff
//! Rosenbrock-W method of [`super::stiff`] with a structured (diagonal + tridiagonal) solve.
//!
//! **Defect criterion** (bloating, SPEC §3: decomposition gas that cannot escape leaves voids
//! and swollen faces in full-infill parts; hollow parts did not bloat). The gas-forming steps
//! release gas faster than the wall vents it, and the gas held at the wall's centre — the most
//! confined binder — sets the pressure there (dissolved gas in equilibrium with the pores,
//! Henry's law). A wall bloats when that content exceeds a critical value `c_crit`: the
//! pressure-build-up picture of binder burnout (Calvert & Cima, J. Am. Ceram. Soc. 73, 1990;
//! Lewis, Annu. Rev. Mater. Sci. 27, 1997), in which the safe heating rate falls with the square
//! of the section. `c_crit` is placed between SPEC's passing and failing cases (see `fit`);
//! each wall class gets its index, the part their volume-weighted mean ([`defect`]).

mod class_run;
mod defect;
mod kinetics;
mod peaks;
pub mod range;
mod slab;
mod slab_system;

pub use class_run::{ClassRun, simulate_class};
pub use defect::{ClassRisk, DEFECT_CRITERION, DefectRisk};
use peaks::find_peaks;
pub use range::DebindCalibration;
pub use slab::{ClassSample, Surface};

use super::material::ThermalMaterial;
use super::part::PartGeometry;
use super::program::{FurnaceProgram, KELVIN_OFFSET, StageRole, Timeline};
use super::stiff::{StepStats, Tolerances};
use crate::error::{Error, Result};
use serde::Serialize;

/// Molar gas constant, J/(mol·K) (CODATA 2018).
pub const GAS_CONSTANT_J_PER_MOL_K: f64 = 8.314_462_618;

/// Numerical settings of a debinding run.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct DebindSettings {
    /// Finite-volume cells across each wall.
    pub cells: usize,
    pub tolerances: Tolerances,
    /// Output sampling interval, s (piece boundaries are always sampled too).
    pub sample_dt_s: f64,
}

impl Default for DebindSettings {
    fn default() -> Self {
        DebindSettings {
            cells: 12,
            tolerances: Tolerances {
                rtol: 1e-4,
                atol: 1e-8,
                h_max_s: f64::INFINITY,
            },
            sample_dt_s: 30.0,
        }
    }
}

impl DebindSettings {
    pub fn validate(&self) -> Result<()> {
        if !(1..=400).contains(&self.cells) {
            return Err(Error::input(
                "debinding cells",
                format!("{} cells", self.cells),
                "use 1..400 cells across a wall",
            ));
        }
        let t = &self.tolerances;
        let rtol_ok = t.rtol.is_finite() && t.rtol > 0.0 && t.rtol < 1.0;
        let atol_ok = t.atol.is_finite() && t.atol > 0.0;
        let hmax_ok = t.h_max_s > 0.0; // false for NaN too
        if !(rtol_ok && atol_ok && hmax_ok) {
            return Err(Error::input(
                "debinding tolerances",
                format!("rtol {} / atol {} / h_max {} s", t.rtol, t.atol, t.h_max_s),
                "use 0 < rtol < 1, atol > 0, h_max > 0",
            ));
        }
        if !(self.sample_dt_s.is_finite() && self.sample_dt_s > 0.0) {
            return Err(Error::input(
                "debinding sample interval",
                format!("{} s", self.sample_dt_s),
                "use a positive interval",
            ));
        }
        Ok(())
    }
}

/// A point of the mass-loss curve.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct DebindPoint {
    pub time_min: f64,
    pub temp_c: f64,
    /// Cumulative mass loss, % of the printed mass.
    pub mass_loss_pct: f64,
    /// Mass-loss rate, %/min.
    pub rate_pct_per_min: f64,
}

/// Mass loss at the end of one program stage.
#[derive(Clone, Debug, Serialize)]
pub struct StageLoss {
    pub name: String,
    pub role: StageRole,
    pub end_time_min: f64,
    /// Lost during this stage, %.
    pub loss_pct: f64,
    /// Cumulative at its end, %.
    pub cumulative_pct: f64,
}

/// A local maximum of the mass-loss rate (a DTG peak).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RatePeak {
    pub temp_c: f64,
    pub time_min: f64,
    pub rate_pct_per_min: f64,
}

/// Everything the debinding model says about a part in a program.
#[derive(Clone, Debug, Serialize)]
pub struct DebindingResult {
    pub curve: Vec<DebindPoint>,
    pub stages: Vec<StageLoss>,
    /// Organic content of the feedstock, % (the ceiling of the mass loss).
    pub organic_pct: f64,
    pub mass_loss_total_pct: f64,
    /// Binder still in the part at the end (unconverted or released but trapped), %.
    pub residual_binder_pct: f64,
    pub peak_rate_pct_per_min: f64,
    pub peak_rate_temp_c: f64,
    pub peak_rate_time_min: f64,
    pub rate_peaks: Vec<RatePeak>,
    pub defect: DefectRisk,
    /// Where the prediction stands against the debinding calibration.
    pub calibration: DebindCalibration,
    pub powder_bed: bool,
    pub stats: StepStats,
}

impl DebindingResult {
    /// Cumulative loss at the end of the first stage with `role`, %.
    pub fn loss_after_role(&self, role: StageRole) -> Option<f64> {
        self.stages
            .iter()
            .find(|s| s.role == role)
            .map(|s| s.cumulative_pct)
    }

    /// Mass loss at `time_min` (linear between samples), %.
    pub fn loss_at_min(&self, time_min: f64) -> f64 {
        let c = &self.curve;
        let i = c.partition_point(|p| p.time_min < time_min);
        if i == 0 {
            return c[0].mass_loss_pct;
        }
        if i >= c.len() {
            return c[c.len() - 1].mass_loss_pct;
        }
        let (a, b) = (c[i - 1], c[i]);
        let s = (time_min - a.time_min) / (b.time_min - a.time_min).max(1e-300);
        a.mass_loss_pct + s * (b.mass_loss_pct - a.mass_loss_pct)
    }
}

/// Runs the debinding model for `part` in `program`.
pub fn debind(
    material: &ThermalMaterial,
    program: &FurnaceProgram,
    part: &PartGeometry,
    powder_bed: bool,
    settings: &DebindSettings,
) -> Result<DebindingResult> {
    settings.validate()?;
    part.validate(&part.label)?;
    let params = &material.debinding;
    let timeline = program.timeline();
    let times = timeline.sample_times(settings.sample_dt_s);
    let mut runs = Vec::with_capacity(part.walls.len());
    for w in part.walls.iter().filter(|w| w.volume_fraction > 0.0) {
        runs.push((
            w.volume_fraction,
            w.infilled,
            simulate_class(
                params,
                &timeline,
                w.thickness_mm,
                powder_bed,
                settings,
                &times,
            )?,
        ));
    }
    Ok(assemble(
        material, &timeline, &times, &runs, part, powder_bed,
    ))
}

fn assemble(
    material: &ThermalMaterial,
    timeline: &Timeline,
    times: &[f64],
    runs: &[(f64, bool, ClassRun)],
    part: &PartGeometry,
    powder_bed: bool,
) -> DebindingResult {
    let crit = material.debinding.defect_critical_trapped_gas_pct / 100.0;
    let mut curve = Vec::with_capacity(times.len());
    let mut stats = StepStats::default();
    for (_, _, r) in runs {
        stats += r.stats;
    }
    for (k, &t) in times.iter().enumerate() {
        let mut loss = 0.0;
        let mut rate = 0.0;
        for (vf, _, r) in runs {
            loss += vf * r.samples[k].loss;
            rate += vf * r.samples[k].rate_per_s;
        }
        curve.push(DebindPoint {
            time_min: t / 60.0,
            temp_c: timeline.temp_k(t) - KELVIN_OFFSET,
            mass_loss_pct: 100.0 * loss,
            rate_pct_per_min: 100.0 * 60.0 * rate,
        });
    }
    // A sample exactly at a piece boundary belongs to the earlier piece's law; use the
    // continuous timeline temperature (the laws agree there).
    let stage_ends = timeline.stage_end_s();
    let mut stages = Vec::new();
    let mut prev = 0.0;
    for (s, &end) in stage_ends.iter().enumerate() {
        let k = times
            .partition_point(|&t| t < end - 1e-6)
            .min(times.len() - 1);
        let cum = curve[k].mass_loss_pct;
        stages.push(StageLoss {
            name: timeline.stage_names[s].clone(),
            role: timeline.stage_roles[s],
            end_time_min: end / 60.0,
            loss_pct: cum - prev,
            cumulative_pct: cum,
        });
        prev = cum;
    }
    let (mut pk, mut pk_i) = (0.0, 0);
    for (i, p) in curve.iter().enumerate() {
        if p.rate_pct_per_min > pk {
            pk = p.rate_pct_per_min;
            pk_i = i;
        }
    }
    let rate_peaks = find_peaks(&curve, timeline);
    let defect = defect::assess(runs, crit);
    let last = curve.last().copied().unwrap_or(DebindPoint {
        time_min: 0.0,
        temp_c: 0.0,
        mass_loss_pct: 0.0,
        rate_pct_per_min: 0.0,
    });
    let residual: f64 = runs
        .iter()
        .map(|(vf, _, r)| {
            let s = r.samples.last().copied().unwrap_or_default();
            vf * (s.unconverted + s.retained)
        })
        .sum();
    DebindingResult {
        organic_pct: material.organic_pct(),
        mass_loss_total_pct: last.mass_loss_pct,
        residual_binder_pct: 100.0 * residual,
        peak_rate_pct_per_min: pk,
        peak_rate_temp_c: curve.get(pk_i).map_or(0.0, |p| p.temp_c),
        peak_rate_time_min: curve.get(pk_i).map_or(0.0, |p| p.time_min),
        rate_peaks,
        defect,
        calibration: range::place(timeline, part),
        stages,
        curve,
        powder_bed,
        stats,
    }
}
