//! The whole bridge: a sintered shape → DEM bodies → a packing → its analysis → the verdict.

use super::analysis::{PackingAnalysis, analyse};
use super::sintered::{AnisotropicScale, SinteredShape, sinter};
use super::verdict::{Detail, StrengthOptions, StrengthProfile, Verdict, judge};
use crate::dem::scene::{BodySpec, Progress, RunOptions};
use crate::dem::scene::{ContainerDiameter, LoadSection};
use crate::dem::{self, BodyTemplate, Packing, SceneConfig, SceneKind};
use crate::error::{Error, Result};
use crate::geometry::{Capsule, Resolution, Shape, measure};
use serde::Serialize;
use std::path::PathBuf;

/// Speed/accuracy presets of the bridge: packing size and the DEM preset.
///
/// `paper` is the study's set-up (SPEC §4): a 350 mm pour bed in the 100 mm cylinder, or a
/// compression cylinder of 10 particle lengths filled to twice its diameter, with the DEM's
/// `paper` preset (the profile's dt). `standard` packs a 200 mm bed or 6 L × 1.5 D with dt =
/// tcol/20, settling for 2·sqrt(2h/g) from a lattice 1 dp apart; `fast` a 100 mm bed or 4 L × 1 D
/// with the DEM's `fast` preset, settling for 1.5·sqrt(2h/g) from a lattice 0.5 dp apart (the
/// fall from the lattice takes sqrt(2h/g); SPEC's factor 3 is generous). The cylinder is
/// never narrower than 8 volume-equivalent diameters ([`MIN_COMPRESS_DIAMETER_DEQ`]), so that
/// near-spherical bodies still have a few across. The measured trade (wall time, deviation of
/// porosity and k from `paper`) is in docs/dem_bridge.md.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct BridgePreset {
    pub fidelity: dem::Fidelity,
    /// Pour: target bed height, mm.
    pub pour_bed_mm: f64,
    /// Compression: cylinder diameter in particle lengths, and fill height in diameters.
    pub compress_diameter_lengths: f64,
    pub compress_height_diameters: f64,
    /// Compression: settle time factor (× sqrt(2h/g)) and lattice gap (× dp); SPEC: 3 and 1.5.
    pub compress_settle_factor: f64,
    pub compress_lattice_gap_dp: f64,
}

impl BridgePreset {
    pub fn of(f: dem::Fidelity) -> BridgePreset {
        match f {
            dem::Fidelity::Fast => BridgePreset {
                fidelity: f,
                pour_bed_mm: 100.0,
                compress_diameter_lengths: 4.0,
                compress_height_diameters: 1.0,
                compress_settle_factor: 1.5,
                compress_lattice_gap_dp: 0.5,
            },
            dem::Fidelity::Standard => BridgePreset {
                fidelity: f,
                pour_bed_mm: 200.0,
                compress_diameter_lengths: 6.0,
                compress_height_diameters: 1.5,
                compress_settle_factor: 2.0,
                compress_lattice_gap_dp: 1.0,
            },
            dem::Fidelity::Paper => BridgePreset {
                fidelity: f,
                pour_bed_mm: 350.0,
                compress_diameter_lengths: 10.0,
                compress_height_diameters: 2.0,
                compress_settle_factor: 3.0,
                compress_lattice_gap_dp: 1.5,
            },
        }
    }
}

/// What body to pack.
#[derive(Clone, Debug)]
pub enum BodySource {
    /// A designed shape, shrunk by `scale` (identity: a compensated print, nominal size).
    Shape {
        shape: Shape,
        scale: AnisotropicScale,
    },
    /// Capsules as they are (already sintered, or custom).
    Capsules {
        name: String,
        capsules: Vec<Capsule>,
    },
}

/// How the packing is brought to the design load.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum LoadModel {
    /// A piston presses the finished bed to the design pressure and holds it until the bed is
    /// at rest; the verdict reads the elastic contact forces of that state.
    Piston,
    /// The scene's own load (a pour's weight, the compression's piston force) scaled in
    /// proportion to the design load: a screening estimate that ignores rearrangement.
    Linear,
}

impl LoadModel {
    /// The default of a preset: `fast` screens with the linear estimate, `standard` and
    /// `paper` load the bed.
    pub fn default_for(f: dem::Fidelity) -> LoadModel {
        match f {
            dem::Fidelity::Fast => LoadModel::Linear,
            _ => LoadModel::Piston,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            LoadModel::Piston => "piston",
            LoadModel::Linear => "linear",
        }
    }
}

/// A validation request.
#[derive(Clone, Debug)]
pub struct ValidateRequest {
    pub body: BodySource,
    pub scene: SceneKind,
    /// A DEM scene profile over the SPEC defaults.
    pub profile: Option<PathBuf>,
    /// Bodies; `None`: from the preset (bed height / cylinder fill).
    pub count: Option<usize>,
    pub fidelity: dem::Fidelity,
    pub threads: Option<usize>,
    pub seed: u64,
    pub design_load_kpa: f64,
    /// How the design load reaches the packing.
    pub load_model: LoadModel,
    pub strength: StrengthProfile,
    pub powder_bed: bool,
    pub resolution: Resolution,
    /// How the verdict computes each particle's stress.
    pub strength_options: StrengthOptions,
    /// Write the DEM state here periodically; a file already there from this very scene is
    /// resumed ([`dem::scene::run_or_resume_scene`]).
    pub checkpoint: Option<PathBuf>,
    /// Wall-clock seconds between checkpoints.
    pub checkpoint_every_s: f64,
}

impl ValidateRequest {
    /// A request for `body` in `scene` at the study's settings: SPEC's scene (no profile), the
    /// preset's count, `fast`, seed 1, all threads, the study material at 700 kPa with the
    /// linear load model and the fast strength model, standard resolution, no checkpoint.
    /// Callers change what they need (`ValidateRequest { count: Some(500), ..study(…) }`).
    pub fn study(body: BodySource, scene: SceneKind) -> ValidateRequest {
        ValidateRequest {
            body,
            scene,
            profile: None,
            count: None,
            fidelity: dem::Fidelity::Fast,
            threads: None,
            seed: 1,
            design_load_kpa: 700.0,
            load_model: LoadModel::Linear,
            strength: super::strength::study_strength(),
            powder_bed: false,
            resolution: Resolution::Standard,
            strength_options: StrengthOptions::of(super::strength::StrengthModel::Fast),
            checkpoint: None,
            checkpoint_every_s: 60.0,
        }
    }
}

/// Everything a validation produced.
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    pub body_name: String,
    pub sintered: Option<SinteredShape>,
    pub sphericity: f64,
    pub body_volume_mm3: f64,
    pub preset: BridgePreset,
    pub count: usize,
    /// How the design load reached the packing.
    pub load_model: LoadModel,
    pub analysis: PackingAnalysis,
    pub verdict: Verdict,
    #[serde(skip)]
    pub packing: Packing,
    /// The per-body strength results behind the verdict (exports).
    #[serde(skip)]
    pub detail: Detail,
}

/// Narrowest compression cylinder, in volume-equivalent diameters: near-spherical bodies
/// (L ≈ d_eq) keep at least 8 across at every preset, as the `fast` preset's 4 L would leave
/// only 4. At `paper` the SPEC's 10 L is always wider, so the study's set-up is kept.
pub const MIN_COMPRESS_DIAMETER_DEQ: f64 = 8.0;

impl BridgePreset {
    /// Compression cylinder diameter, m, for a body of overall length `length_m` and
    /// volume-equivalent diameter `d_eq_m`: `compress_diameter_lengths` × L (SPEC §4: 10 L),
    /// never narrower than [`MIN_COMPRESS_DIAMETER_DEQ`] × d_eq.
    pub fn compress_diameter_m(&self, length_m: f64, d_eq_m: f64) -> f64 {
        (self.compress_diameter_lengths * length_m).max(MIN_COMPRESS_DIAMETER_DEQ * d_eq_m)
    }
}

/// Solid fraction a packing of this convexity reaches roughly, to size a bed: 0.6 for
/// spheres, falling with the square root of the convexity Ω (tetrapods, Ω ≈ 0.19, pack to
/// about 0.28, SPEC-scale pours measured in docs/dem.md).
fn expected_solid_fraction(convexity: f64) -> f64 {
    (0.6 * convexity.clamp(0.01, 1.0).sqrt()).clamp(0.05, 0.64)
}

/// Runs the bridge. `progress` receives the DEM's progress.
pub fn validate(
    req: &ValidateRequest,
    progress: Option<&mut (dyn FnMut(&Progress) + Send)>,
) -> Result<Validation> {
    let p = pack(req, progress)?;
    judge_packed(req, p)
}

/// The analysis and verdict half of [`validate`], on a packing made for `req`.
pub fn judge_packed(req: &ValidateRequest, p: Packed) -> Result<Validation> {
    let analysis = analyse(&p.packing, p.sphericity);
    let (verdict, detail) = judge(
        &p.packing,
        &analysis,
        req.design_load_kpa,
        &req.strength,
        req.powder_bed,
        &req.strength_options,
    )?;
    Ok(Validation {
        body_name: p.body_name,
        sintered: p.sintered,
        sphericity: p.sphericity,
        body_volume_mm3: p.body_volume_mm3,
        preset: p.preset,
        count: p.count,
        load_model: req.load_model,
        analysis,
        verdict,
        packing: p.packing,
        detail,
    })
}

/// A finished packing of sintered bodies, before analysis and verdict.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Packed {
    pub body_name: String,
    pub sintered: Option<SinteredShape>,
    pub sphericity: f64,
    pub body_volume_mm3: f64,
    pub preset: BridgePreset,
    pub count: usize,
    pub packing: Packing,
}

/// A validation's scene, prepared but not run: the body and the scene exactly as the DEM will
/// run them (for [`validate`], and for decks of other engines: [`super::lammps`]).
#[derive(Clone, Debug)]
pub struct PreparedScene {
    pub body_name: String,
    pub sintered: Option<SinteredShape>,
    pub metrics: crate::geometry::Metrics,
    pub template: BodyTemplate,
    pub cfg: SceneConfig,
    pub count: usize,
    pub preset: BridgePreset,
}

/// Prepares the scene of a validation request: sinters the body, sizes the bed, applies the
/// preset and the material density.
pub fn prepare(req: &ValidateRequest) -> Result<PreparedScene> {
    req.strength.validate("material profile")?;
    let (name, capsules, sintered) = match &req.body {
        BodySource::Shape { shape, scale } => {
            let s = sinter(shape, scale, req.resolution)?;
            (shape.kind.name().to_string(), s.capsules.clone(), Some(s))
        }
        BodySource::Capsules { name, capsules } => (name.clone(), capsules.clone(), None),
    };
    let body_shape = Shape::custom(capsules.clone(), [0.0, 0.0, 1.0])?;
    let metrics = measure(&body_shape, req.resolution);
    let template = BodyTemplate::from_capsules(
        &name,
        &capsules,
        req.strength.sintered_density_kg_per_m3,
        req.resolution,
    )?;
    let mut cfg = match &req.profile {
        Some(p) => SceneConfig::from_file(p, Some(req.scene))?,
        None => SceneConfig::spec(req.scene),
    };
    if cfg.kind() != req.scene {
        return Err(Error::input(
            "--scene",
            format!("the profile is a {} scene", cfg.kind().name()),
            "drop --scene or use a matching profile",
        ));
    }
    let preset = BridgePreset::of(req.fidelity);
    // The body carries the material's density. To keep the scene dynamically similar to its
    // calibration (SPEC §4 tuned kn, kt and the piston force for its model density), stiffness
    // and target force scale with the density: collision times, overlaps under self-weight and
    // the motion stay those of the calibrated scene, and every force scales by the same ratio,
    // which the verdict's linear load scaling absorbs anyway.
    let density_ratio = req.strength.sintered_density_kg_per_m3 / cfg.particles.density_kg_per_m3;
    cfg.particles.density_kg_per_m3 = req.strength.sintered_density_kg_per_m3;
    cfg.contact.kn_n_per_m *= density_ratio;
    cfg.contact.kt_n_per_m *= density_ratio;
    if let Some(c) = cfg.compress_mut() {
        c.target_force_n *= density_ratio;
    }
    cfg.apply_preset(req.fidelity);
    let v_body_m3 = template.volume_m3;
    let phi = expected_solid_fraction(metrics.convexity);
    // Without a profile the compression cylinder is the preset's (whatever the count): the
    // SPEC cylinder (10 L) with the piston force for its full bed would press a small explicit
    // count of bodies into the floor. The force scales with the area to keep SPEC's pressure.
    if req.scene == SceneKind::Compress && req.profile.is_none() {
        let d_eq = (6.0 * v_body_m3 / std::f64::consts::PI).cbrt();
        let d = preset.compress_diameter_m(template.length_m, d_eq);
        let spec_d = cfg.container.diameter.diameter_m(template.length_m);
        if let Some(c) = cfg.compress_mut() {
            c.target_force_n *= (d / spec_d).powi(2);
        }
        cfg.container.diameter = ContainerDiameter::Mm(d * 1e3);
    }
    let d_container = cfg.container.diameter.diameter_m(template.length_m);
    let count = match (req.count, req.scene) {
        (Some(n), _) => n,
        (None, SceneKind::Pour) => {
            let r = d_container / 2.0;
            let v = std::f64::consts::PI * r * r * preset.pour_bed_mm * 1e-3;
            ((phi * v / v_body_m3).ceil() as usize).max(20)
        }
        (None, SceneKind::Compress) => {
            let d = d_container;
            let v = std::f64::consts::PI * d * d / 4.0 * preset.compress_height_diameters * d;
            ((phi * v / v_body_m3).ceil() as usize).max(20)
        }
    };
    if req.profile.is_none() {
        if let Some(c) = cfg.compress_mut() {
            c.settle_time_factor = preset.compress_settle_factor;
            c.lattice_gap_dp = preset.compress_lattice_gap_dp;
        }
    }
    // The design load: pressed on the bed by a piston at rest (issue 12), or the scene's own
    // load scaled linearly by the verdict (the `fast` estimate). A profile's own [load] stays.
    if req.load_model == LoadModel::Piston && cfg.load.is_none() {
        cfg.load = Some(LoadSection::pressure(req.design_load_kpa));
    }
    cfg.validate("scene")?;
    Ok(PreparedScene {
        body_name: name,
        sintered,
        metrics,
        template,
        cfg,
        count,
        preset,
    })
}

/// The packing half of [`validate`] (the design load and strength are not read, except the
/// material density).
pub fn pack(
    req: &ValidateRequest,
    progress: Option<&mut (dyn FnMut(&Progress) + Send)>,
) -> Result<Packed> {
    pack_prepared(req, prepare(req)?, progress)
}

/// Runs a prepared scene of `req` (for [`pack`], and for stand-in bodies:
/// [`super::lammps::validate_glued`]).
pub fn pack_prepared(
    req: &ValidateRequest,
    prepared: PreparedScene,
    progress: Option<&mut (dyn FnMut(&Progress) + Send)>,
) -> Result<Packed> {
    let PreparedScene {
        body_name: name,
        sintered,
        metrics,
        template,
        cfg,
        count,
        preset,
    } = prepared;
    let opts = RunOptions {
        threads: req.threads,
        seed: req.seed,
        fidelity: req.fidelity,
        checkpoint: req.checkpoint.clone(),
        checkpoint_interval_s: req.checkpoint_every_s,
        vtk_dir: None,
        progress,
        inputs: req.profile.iter().cloned().collect(),
    };
    let packing = dem::scene::run_or_resume_scene(&cfg, &BodySpec::single(template, count), opts)?;
    Ok(Packed {
        body_name: name,
        sintered,
        sphericity: metrics.sphericity,
        body_volume_mm3: metrics.volume_mm3,
        preset,
        count,
        packing,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_compression_cylinder_is_the_spec_10_lengths() {
        // SPEC §4: cylinder diameter 10 L. A sphere of dp 5 mm (L = d_eq = 5 mm) gets 50 mm,
        // a star of L/dp 3 at dp 5 (L 15 mm, d_eq 10.7 mm) 150 mm.
        let paper = BridgePreset::of(dem::Fidelity::Paper);
        assert!((paper.compress_diameter_m(5e-3, 5e-3) - 50e-3).abs() < 1e-12);
        assert!((paper.compress_diameter_m(15e-3, 10.7e-3) - 150e-3).abs() < 1e-12);
        // Long bodies are sized by their length at every preset.
        for f in [dem::Fidelity::Fast, dem::Fidelity::Standard] {
            let p = BridgePreset::of(f);
            let d = p.compress_diameter_m(55e-3, 17.8e-3);
            assert!((d - p.compress_diameter_lengths * 55e-3).abs() < 1e-12);
        }
    }

    #[test]
    fn near_spheres_keep_eight_diameters_across_at_fast_and_standard() {
        for f in [dem::Fidelity::Fast, dem::Fidelity::Standard] {
            let d = BridgePreset::of(f).compress_diameter_m(5e-3, 5e-3);
            assert!((d - 40e-3).abs() < 1e-12, "{f:?}: {d}");
        }
    }
}
