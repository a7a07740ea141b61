//! The strength verdict: the expected share of particles that break at the design load
//! (SPEC §5, issue 12).
//!
//! Each particle's local peak tensile stress and Weibull failure probability under its own
//! contact forces ([`super::strength`]); the packing's expected broken share is their mean over
//! the analysed bodies. The verdict passes when that share at the design load is below the
//! profile's `allowed_broken_fraction`; the safety factor is the load at which 0.1 % are expected
//! to break over the design load.
//!
//! Assumptions, stated in every verdict:
//! - **load model** (`load_model`): a bed pressed by a piston to the design pressure and held at
//!   rest is judged on its elastic contact forces as they are (scale ≈ 1); otherwise the
//!   packing's contact forces are scaled linearly from the simulated load (the piston force of a
//!   compression, or the bed's weight on the floor for a pour) to the design load, valid while
//!   the contact network does not change with load;
//! - **linear elasticity**: every particle's stress field is proportional to its loads, so one
//!   stress solve per particle gives its failure probability at every load (risk `λ^m R`), and
//!   the broken share against load is a curve from the same solves;
//! - the averaged particle stress `(1/V) Σ F ⊗ r` is kept only as the packing's heterogeneity
//!   figure (`heterogeneity`), never as the verdict.

use super::analysis::PackingAnalysis;
use super::strength::fe::{DEFAULT_FE, FeOptions};
use super::strength::packing::{BodyLoads, PackingStrength, analyse_bodies, body_loads};
use super::strength::weibull::{self, CurvePoint};
use super::strength::{Material, StrengthModel};
use super::stress::quantile_sorted;
use crate::dem::{Packing, SceneKind};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

pub use super::strength::material::{StrengthProfile, StrengthTest, study_strength};

/// How the verdict computes particle stresses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrengthOptions {
    pub model: StrengthModel,
    /// `paper`: the number of bodies (largest `fast` risk first) re-analysed by FE.
    pub fe_top_n: usize,
    pub fe: FeOptions,
}

/// The FE re-analyses `paper` runs by default: the worst-particle list's length.
pub const DEFAULT_FE_TOP_N: usize = 10;
/// Worst particles listed.
pub const WORST_LISTED: usize = 10;

impl StrengthOptions {
    pub fn of(model: StrengthModel) -> StrengthOptions {
        StrengthOptions {
            model,
            fe_top_n: DEFAULT_FE_TOP_N,
            fe: DEFAULT_FE,
        }
    }
}

/// Where on the particle, for a worst particle.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct WorstParticle {
    pub body: usize,
    pub shape: String,
    pub peak_tensile_stress_mpa: f64,
    /// Largest principal magnitude of the old averaged tensor of the same body at the same load.
    pub averaged_stress_mpa: f64,
    pub failure_probability: f64,
    /// `peak_tensile_stress_mpa / averaged_stress_mpa`.
    pub peak_to_averaged: f64,
    pub model: String,
    pub peak_region: String,
    pub peak_capsule: usize,
    pub peak_axis_fraction: f64,
    /// From the body's centre of mass, world axes, mm.
    pub peak_location_mm: [f64; 3],
    pub contacts: usize,
    /// The frame model's peak and failure probability where FE replaced it (`paper`).
    pub frame_peak_mpa: Option<f64>,
    pub frame_failure_probability: Option<f64>,
    pub fe_wall_s: Option<f64>,
}

/// The averaged-stress figures of the old check: how the load is shared, not a strength check.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Heterogeneity {
    pub label: String,
    /// Largest principal magnitude of `(1/V) Σ F ⊗ r` at the design load over the analysed
    /// bodies: mean, 99.9 % and maximum, MPa.
    pub stress_mean_mpa: f64,
    pub stress_q999_mpa: f64,
    pub stress_max_mpa: f64,
    /// `i = I1/<I1>` tail of the analysed bodies.
    pub max_stress_ratio: f64,
    pub q999_stress_ratio: f64,
}

/// The verdict of one packing under a design load.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Verdict {
    pub design_load_kpa: f64,
    /// Vertical pressure of the simulated load (piston, or bed weight on the floor), kPa.
    pub simulated_load_kpa: f64,
    pub load_scale: f64,
    /// How the design load was put on the packing.
    pub load_model: String,
    /// `fast` or `paper` (FE for the `fe_top_n` worst by the fast model).
    pub strength_model: String,
    pub fe_top_n: usize,
    pub material: Material,
    pub strength_source: String,
    pub powder_bed: bool,
    /// Expected share of the analysed particles broken at the design load.
    pub broken_fraction: f64,
    pub allowed_broken_fraction: f64,
    pub pass: bool,
    /// Loads at which 0.1 % and 1 % are expected to break, kPa (`None`: never, too few loaded).
    pub load_at_0p1pct_broken_kpa: Option<f64>,
    pub load_at_1pct_broken_kpa: Option<f64>,
    /// `load_at_0p1pct_broken_kpa / design_load_kpa`.
    pub safety_factor: Option<f64>,
    /// Particles in the verdict (the stress region), those of them without contacts (no load,
    /// counted as unbroken), and the region ("core" or "all").
    pub particles_analysed: usize,
    pub particles_without_contacts: usize,
    pub stress_region: String,
    pub worst_particles: Vec<WorstParticle>,
    pub broken_fraction_curve: Vec<CurvePoint>,
    /// Hertz check over the analysed particles: the largest contact pressure and ring tension
    /// at a contact edge, MPa (reported, not judged: see [`super::strength::hertz`]).
    pub max_contact_pressure_mpa: f64,
    pub max_contact_ring_stress_mpa: f64,
    /// Load imbalance removed by inertia relief: largest and median share of the applied forces.
    pub max_imbalance: f64,
    pub median_imbalance: f64,
    pub heterogeneity: Heterogeneity,
    /// Kept at the top level for the issue-5 keys: the averaged-stress ratios.
    pub max_stress_ratio: f64,
    pub q999_stress_ratio: f64,
    /// Wall time of the strength computation: fast pass over all bodies, FE pass, s.
    pub strength_fast_wall_s: f64,
    pub strength_fe_wall_s: f64,
    pub assumption: String,
}

/// What a verdict computed besides its figures: the per-body load sets and results (exports).
#[derive(Clone, Debug)]
pub struct Detail {
    pub strength: PackingStrength,
    pub loads: Vec<BodyLoads>,
    pub material: Material,
}

/// The load the packing carries in the simulation, kPa, and what it is: the piston's force
/// where there is a piston (a compression, or a bed pressed to the design load), else the bed's
/// weight on the floor (a pour).
pub fn simulated_load_kpa(packing: &Packing) -> Result<(f64, &'static str)> {
    let c = &packing.container;
    let area = std::f64::consts::PI * c.radius_m * c.radius_m;
    let (force, what) = match (packing.scene.kind(), c.piston_force_n) {
        (_, Some(f)) => (f, "the piston force"),
        (SceneKind::Compress, None) => (0.0, "the piston force"),
        (SceneKind::Pour, None) => (c.floor_force_n, "the bed's weight on the floor"),
    };
    if !(force > 0.0) {
        return Err(Error::numerical(
            "verdict",
            format!("the packing carries no load ({what} is {force:.3e} N): no stress to scale"),
            "run a compress scene, or pour enough bodies to form a bed",
        ));
    }
    Ok((force / area / 1e3, what))
}

/// Judges `packing` (analysed as `analysis`) under `design_load_kpa` with the strength model of
/// `opts`.
pub fn judge(
    packing: &Packing,
    analysis: &PackingAnalysis,
    design_load_kpa: f64,
    profile: &StrengthProfile,
    powder_bed: bool,
    opts: &StrengthOptions,
) -> Result<(Verdict, Detail)> {
    crate::error::require_positive("design load (design_load_kpa)", design_load_kpa, "kPa")?;
    let material = profile.material(powder_bed)?;
    let (simulated_kpa, what) = simulated_load_kpa(packing)?;
    let scale = design_load_kpa / simulated_kpa;
    let loads = body_loads(packing, scale);
    let strength = analyse_bodies(&loads, &material, opts.model, opts.fe_top_n, &opts.fe)?;
    let selected: Vec<usize> = (0..packing.bodies.len())
        .filter(|&i| analysis.stress_region == "all" || analysis.core[i])
        .collect();
    if !selected.iter().any(|&i| strength.bodies[i].is_some()) {
        return Err(Error::numerical(
            "verdict",
            "no analysed body has a contact: nothing carries the load",
            "pack more bodies",
        ));
    }
    let risks: Vec<f64> = selected
        .iter()
        .map(|&i| {
            strength.bodies[i]
                .as_ref()
                .map_or(0.0, |b| b.best().risk_of_rupture)
        })
        .collect();
    let m = material.weibull_modulus;
    let broken = weibull::broken_fraction(&risks, m, 1.0);
    let l01 = weibull::load_factor_at(&risks, m, 1e-3).map(|l| l * design_load_kpa);
    let l1 = weibull::load_factor_at(&risks, m, 1e-2).map(|l| l * design_load_kpa);
    let allowed = profile.allowed_broken_fraction();
    let mut worst: Vec<usize> = selected
        .iter()
        .copied()
        .filter(|&i| strength.bodies[i].is_some())
        .collect();
    let key = |i: usize| {
        let b = strength.bodies[i].as_ref().unwrap().best();
        (b.failure_probability, b.peak_tensile_stress_mpa)
    };
    worst.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        kb.0.total_cmp(&ka.0)
            .then(kb.1.total_cmp(&ka.1))
            .then(a.cmp(&b))
    });
    worst.truncate(WORST_LISTED);
    let shape_of = |i: usize| {
        packing.templates[packing.bodies[i].template as usize]
            .name
            .clone()
    };
    let worst_particles = worst
        .iter()
        .map(|&i| {
            let b = strength.bodies[i].as_ref().unwrap();
            let s = b.best();
            let averaged = analysis.particle_stresses[i].max_abs_principal_pa * scale / 1e6;
            WorstParticle {
                body: i,
                shape: shape_of(i),
                peak_tensile_stress_mpa: s.peak_tensile_stress_mpa,
                averaged_stress_mpa: averaged,
                failure_probability: s.failure_probability,
                peak_to_averaged: s.peak_tensile_stress_mpa / averaged,
                model: s.model.clone(),
                peak_region: s.peak_region.clone(),
                peak_capsule: s.peak_capsule,
                peak_axis_fraction: s.peak_axis_fraction,
                peak_location_mm: s.peak_location_mm,
                contacts: s.contacts,
                frame_peak_mpa: b.paper.as_ref().map(|_| b.fast.peak_tensile_stress_mpa),
                frame_failure_probability: b.paper.as_ref().map(|_| b.fast.failure_probability),
                fe_wall_s: b.paper.as_ref().map(|p| p.wall_s),
            }
        })
        .collect();
    let analysed: Vec<&super::strength::ParticleStrength> = selected
        .iter()
        .filter_map(|&i| strength.bodies[i].as_ref().map(|b| b.best()))
        .collect();
    let ring = |s: &super::strength::ParticleStrength| {
        s.hertz.map_or(0.0, |h| h.max_ring_tensile_stress_mpa)
    };
    let mut imbalance: Vec<f64> = analysed.iter().map(|s| s.imbalance).collect();
    imbalance.sort_by(f64::total_cmp);
    // The old averaged-stress figures, over the loaded (≥ 2 contacts) analysed bodies.
    let mut averaged: Vec<f64> = selected
        .iter()
        .filter(|&&i| analysis.particle_stresses[i].contacts >= 2)
        .map(|&i| analysis.particle_stresses[i].max_abs_principal_pa * scale / 1e6)
        .collect();
    averaged.sort_by(f64::total_cmp);
    let (max_ratio, q999_ratio) = analysis
        .stress
        .as_ref()
        .map_or((f64::NAN, f64::NAN), |d| (d.max_ratio, d.q999_ratio));
    let heterogeneity = Heterogeneity {
        label: "averaged particle stress (1/V) Σ F ⊗ r: how the load is shared (SPEC §4), not the stress that breaks a particle; not the verdict".into(),
        stress_mean_mpa: averaged.iter().sum::<f64>() / averaged.len().max(1) as f64,
        stress_q999_mpa: quantile_sorted(&averaged, 0.999),
        stress_max_mpa: averaged.last().copied().unwrap_or(f64::NAN),
        max_stress_ratio: max_ratio,
        q999_stress_ratio: q999_ratio,
    };
    let load_model = match &packing.scene.load {
        Some(l) => format!(
            "piston: the bed pressed to {:.1} kPa and held at rest, the elastic contact forces read as they are (× {scale:.4}: the design load over the held piston's {simulated_kpa:.3} kPa)",
            l.pressure_kpa
        ),
        None => format!(
            "linear scaling of the packing's contact forces from the simulated load ({what}, {simulated_kpa:.3} kPa) to the design load (× {scale:.4}); a pour's weight is scaled with them by inertia relief"
        ),
    };
    let model_text = match opts.model {
        StrengthModel::Fast => "fast: frame of Timoshenko beams on the capsule skeleton, diametral-compression estimate for compact bodies".to_string(),
        StrengthModel::Paper => format!("paper: FE (quadratic tetrahedra, cell {:.3} dp) for the {} bodies of largest fast risk, fast for the rest", opts.fe.cell_dp, opts.fe_top_n),
    };
    let verdict = Verdict {
        design_load_kpa,
        simulated_load_kpa: simulated_kpa,
        load_scale: scale,
        assumption: format!(
            "{load_model}; stresses linear in the loads, so the broken share at λ × the design load uses the risks λ^m R of one solve per particle; {model_text}; expected broken share over the {} {} bodies (bodies without contacts count as unbroken); contact damage (Hertz) and the averaged stress are reported, not judged",
            selected.len(),
            if analysis.stress_region == "core" {
                "core"
            } else {
                "packed"
            }
        ),
        load_model,
        strength_model: opts.model.name().into(),
        fe_top_n: if opts.model == StrengthModel::Paper {
            opts.fe_top_n
        } else {
            0
        },
        material,
        strength_source: profile.strength_source.clone(),
        powder_bed,
        broken_fraction: broken,
        allowed_broken_fraction: allowed,
        pass: broken < allowed,
        load_at_0p1pct_broken_kpa: l01,
        load_at_1pct_broken_kpa: l1,
        safety_factor: l01.map(|l| l / design_load_kpa),
        particles_analysed: selected.len(),
        particles_without_contacts: selected
            .iter()
            .filter(|&&i| strength.bodies[i].is_none())
            .count(),
        stress_region: analysis.stress_region.into(),
        worst_particles,
        broken_fraction_curve: weibull::curve(&risks, m, design_load_kpa, 40),
        max_contact_ring_stress_mpa: analysed.iter().map(|s| ring(s)).fold(0.0, f64::max),
        max_contact_pressure_mpa: analysed
            .iter()
            .map(|s| s.hertz.map_or(0.0, |h| h.max_contact_pressure_mpa))
            .fold(0.0, f64::max),
        max_imbalance: imbalance.last().copied().unwrap_or(0.0),
        median_imbalance: quantile_sorted(&imbalance, 0.5),
        max_stress_ratio: max_ratio,
        q999_stress_ratio: q999_ratio,
        heterogeneity,
        strength_fast_wall_s: strength.fast_wall_s,
        strength_fe_wall_s: strength.paper_wall_s,
    };
    Ok((
        verdict,
        Detail {
            strength,
            loads,
            material,
        },
    ))
}

impl Detail {
    /// Writes the stress fields of the verdict's worst particles (VTK).
    pub fn write_worst_vtk(
        &self,
        path: &std::path::Path,
        verdict: &Verdict,
        opts: &StrengthOptions,
    ) -> Result<()> {
        let bodies: Vec<usize> = verdict.worst_particles.iter().map(|w| w.body).collect();
        super::strength::vtk::write_worst_vtk(
            path,
            &bodies,
            &self.loads,
            &self.strength,
            &self.material,
            &opts.fe,
        )
    }
}
