//! Scene profiles: the TOML files of `profiles/scenes/` read into a [`SceneConfig`] that cannot
//! hold an invalid state.
//!
//! `profiles/scenes/pour.toml` and `compress.toml` hold the SPEC §4 values and are embedded in
//! the binary. A user profile is merged over the embedded one of its kind, key by key, then
//! read strictly (unknown keys, wrong types and out-of-range values are errors that name the
//! key). The file keeps its flat layout (`[contact] eta_n` or `restitution`, `[container]
//! diameter_mm` or `diameter_particle_lengths`, a `[pour]` or a `[compress]` section); in
//! memory each either/or is an enum ([`Damping`], [`ContainerDiameter`], [`Protocol`]), so a
//! scene with both or neither cannot be built.
//!
//! [`raw`] holds the file's layout and the reading, [`check`] the range checks.

mod check;
mod raw;

pub use raw::RawSceneConfig;

use crate::dem::law::{ContactLaw, ETA_N_MAX, eta_for_restitution_clamped, restitution_clamped};
use crate::dem::sim::{DashpotVelocity, Integrator};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The embedded SPEC profiles.
pub const POUR_PROFILE: &str = include_str!("../../../../profiles/scenes/pour.toml");
pub const COMPRESS_PROFILE: &str = include_str!("../../../../profiles/scenes/compress.toml");

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    Pour,
    Compress,
}

impl SceneKind {
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::Pour => "pour",
            SceneKind::Compress => "compress",
        }
    }

    fn embedded_profile(self) -> &'static str {
        match self {
            SceneKind::Pour => POUR_PROFILE,
            SceneKind::Compress => COMPRESS_PROFILE,
        }
    }
}

impl std::str::FromStr for SceneKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "pour" => Ok(SceneKind::Pour),
            "compress" => Ok(SceneKind::Compress),
            _ => Err(Error::input(
                "--scene",
                format!("unknown scene '{s}'"),
                "use pour or compress",
            )),
        }
    }
}

/// `[particles]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesSection {
    pub density_kg_per_m3: f64,
    /// Size scale uniform in `[1 − p, 1 + p]`, `0 ≤ p < 0.5`.
    pub polydispersity: f64,
    /// Default capsule diameter when the command gives no size, mm.
    #[serde(default)]
    pub dp_mm: Option<f64>,
}

/// How the normal dashpot is given: as SPEC's damping ratio or as the restitution it yields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Damping {
    /// Normal damping ratio ηn in [0, 0.999].
    EtaN(f64),
    /// Restitution e of the floored law; ηn is solved for it.
    Restitution(f64),
}

impl Damping {
    /// ηn of the law.
    pub fn eta_n(self) -> f64 {
        match self {
            Damping::EtaN(eta) => eta,
            Damping::Restitution(e) => eta_for_restitution_clamped(e),
        }
    }
}

/// `[contact]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactSection {
    pub kn_n_per_m: f64,
    pub kt_n_per_m: f64,
    pub damping: Damping,
    pub eta_t: f64,
    pub mu: f64,
    pub mu_wall: f64,
    /// `merge` (default true): the capsule contacts of one body pair, or of a body and a
    /// wall, are merged into physical contacts (issue 12, the model). `false` gives every
    /// capsule contact its own spring, as LAMMPS's glued spheres have them: only for
    /// comparing with such engines (docs/lammps.md); k and the coordination then count
    /// capsule contacts.
    pub merge: bool,
}

/// The cylinder's inner diameter: fixed, or in particle lengths (SPEC §4 compression: 10 L).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContainerDiameter {
    Mm(f64),
    ParticleLengths(f64),
}

impl ContainerDiameter {
    /// The diameter, m, for particles of overall length `length_m`.
    pub fn diameter_m(self, length_m: f64) -> f64 {
        match self {
            ContainerDiameter::Mm(d) => d * 1e-3,
            ContainerDiameter::ParticleLengths(f) => f * length_m,
        }
    }
}

/// `[container]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ContainerSection {
    pub diameter: ContainerDiameter,
    /// Cylinder height, mm (a pour needs it: insertion happens below it).
    pub height_mm: Option<f64>,
}

/// `[time]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    /// Fixed time step, s; `None`: tcol / `tcol_steps`.
    #[serde(default)]
    pub dt_s: Option<f64>,
    pub tcol_steps: f64,
    pub integrator: Integrator,
    pub gravity_m_per_s2: f64,
    pub skin_per_dp: f64,
    /// Which velocity the Verlet step's forces see: `predicted` (second-order; SPEC's
    /// standard and paper steps) or `half_step` (stabler: `fast`'s tcol/10 sets it).
    #[serde(default)]
    pub dashpot_velocity: DashpotVelocity,
}

/// `[pour]`: SPEC §4's batches falling from the insertion height.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PourSection {
    pub insertion_height_mm: f64,
    pub batch_grid: u32,
    pub batch_interval_s: f64,
    pub horizontal_speed_max_m_per_s: f64,
    pub settle_min_s: f64,
    pub settle_max_s: f64,
    pub settle_ke_per_body_j: f64,
}

/// `[compress]`: SPEC §4's lattice fill, settle and piston.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressSection {
    pub lattice_gap_dp: f64,
    pub speed_max_m_per_s: f64,
    pub settle_time_factor: f64,
    pub piston_speed_m_per_s: f64,
    pub target_force_n: f64,
    /// Least time the piston is held at the target force, s.
    pub hold_s: f64,
    pub overlap_limit_dp: f64,
    /// The packing is at rest once the mean net force on a body is below this fraction of the
    /// mean contact force (the unbalanced-force ratio) while the piston holds the target.
    #[serde(default = "default_rest_unbalanced")]
    pub rest_unbalanced_force: f64,
    /// Longest hold before giving up on rest (the run then warns), s.
    #[serde(default = "default_hold_max")]
    pub hold_max_s: f64,
    /// Overlap, in dp, that a central impact of the heaviest pair onto the bed may reach when
    /// the lattice comes down: a lattice taller than the drop height this allows is released
    /// in stages ([`crate::dem::scene::release`]).
    #[serde(default = "default_release_impact_overlap")]
    pub release_impact_overlap_dp: f64,
}

/// `[load]` (optional, either kind): after the bed is built, a piston presses it to a design
/// pressure and holds it there until it is at rest (the pavement case, issue 12).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadSection {
    /// Vertical pressure on the bed's top, kPa.
    pub pressure_kpa: f64,
    /// Mean contact overlap the load may cause, in capsule diameters: the contact stiffness
    /// of the load phase is raised (never lowered) so that the expected mean contact force at
    /// this pressure gives this overlap (rigid-particle limit: the force network does not
    /// depend on the stiffness while overlaps are small).
    #[serde(default = "default_load_overlap")]
    pub overlap_dp: f64,
    /// Piston speed on its way down, m/s.
    #[serde(default = "default_piston_speed")]
    pub piston_speed_m_per_s: f64,
    /// At rest: mean net force on a body below this fraction of the mean contact force while
    /// the pressure holds.
    #[serde(default = "default_rest_unbalanced")]
    pub rest_unbalanced_force: f64,
    /// Longest hold before giving up on rest (the run then warns), s.
    #[serde(default = "default_hold_max")]
    pub hold_max_s: f64,
}

fn default_rest_unbalanced() -> f64 {
    5e-3
}
fn default_hold_max() -> f64 {
    1.0
}
/// Default `[compress] release_impact_overlap_dp`, dp: the blow-up limit. The central impact
/// of the heaviest pair overestimates the measured impacts about twofold (docs/dem.md), so a
/// staged lattice's impacts stay near half the limit, while every lattice that ran whole
/// before (the default scene's tetrahedra) stays whole as in SPEC.
pub const RELEASE_IMPACT_OVERLAP_DP_DEFAULT: f64 = 0.3;
fn default_release_impact_overlap() -> f64 {
    RELEASE_IMPACT_OVERLAP_DP_DEFAULT
}
fn default_load_overlap() -> f64 {
    0.005
}
fn default_piston_speed() -> f64 {
    0.25
}

impl LoadSection {
    /// A design pressure with the default load-phase settings.
    pub fn pressure(pressure_kpa: f64) -> LoadSection {
        LoadSection {
            pressure_kpa,
            overlap_dp: default_load_overlap(),
            piston_speed_m_per_s: default_piston_speed(),
            rest_unbalanced_force: default_rest_unbalanced(),
            hold_max_s: default_hold_max(),
        }
    }
}

/// What a scene does: its kind and the section that drives it.
#[derive(Clone, Debug, PartialEq)]
pub enum Protocol {
    Pour(PourSection),
    Compress(CompressSection),
}

/// When `[sleep]` is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SleepMode {
    /// On at `fast` and `standard`, off at `paper` (docs/dem.md measures the change).
    Auto,
    On,
    Off,
}

/// `[sleep]`: resting bodies are not integrated until their load changes
/// ([`crate::dem::sim::sleep`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SleepSection {
    pub mode: SleepMode,
    pub speed_m_per_s: f64,
    pub force_ratio: f64,
    pub quiet_s: f64,
    pub wake_factor: f64,
}

impl Default for SleepSection {
    /// Off (a profile without `[sleep]`: a checkpoint of an earlier version).
    fn default() -> SleepSection {
        SleepSection {
            mode: SleepMode::Off,
            speed_m_per_s: 1e-3,
            force_ratio: 0.05,
            quiet_s: 0.02,
            wake_factor: 4.0,
        }
    }
}

impl SleepSection {
    /// The engine's sleeping at fidelity `f` (None: off).
    pub fn params(&self, f: crate::fidelity::Fidelity) -> Option<crate::dem::sim::SleepParams> {
        let on = match self.mode {
            SleepMode::On => true,
            SleepMode::Off => false,
            SleepMode::Auto => f != crate::fidelity::Fidelity::Paper,
        };
        on.then_some(crate::dem::sim::SleepParams {
            speed_m_per_s: self.speed_m_per_s,
            force_ratio: self.force_ratio,
            quiet_s: self.quiet_s,
            wake_factor: self.wake_factor,
        })
    }
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// `porosity_trimmed` leaves out this much at the bottom and top of the bed, mm.
    pub core_trim_mm: f64,
    pub vtk_frame_interval_s: f64,
}

/// A scene profile, as read and validated. Built only through [`SceneConfig::parse`] (or
/// serde, which goes the same way), so every value is in range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawSceneConfig", into = "RawSceneConfig")]
pub struct SceneConfig {
    pub particles: ParticlesSection,
    pub contact: ContactSection,
    pub container: ContainerSection,
    pub time: TimeSection,
    pub protocol: Protocol,
    /// A design load pressed on the finished bed (optional).
    pub load: Option<LoadSection>,
    pub sleep: SleepSection,
    pub output: OutputSection,
}

impl SceneConfig {
    pub fn kind(&self) -> SceneKind {
        match self.protocol {
            Protocol::Pour(_) => SceneKind::Pour,
            Protocol::Compress(_) => SceneKind::Compress,
        }
    }

    /// The `[pour]` section of a pour scene.
    pub fn pour(&self) -> Option<&PourSection> {
        match &self.protocol {
            Protocol::Pour(p) => Some(p),
            Protocol::Compress(_) => None,
        }
    }

    /// The `[compress]` section of a compression scene.
    pub fn compress(&self) -> Option<&CompressSection> {
        match &self.protocol {
            Protocol::Compress(c) => Some(c),
            Protocol::Pour(_) => None,
        }
    }

    pub fn compress_mut(&mut self) -> Option<&mut CompressSection> {
        match &mut self.protocol {
            Protocol::Compress(c) => Some(c),
            Protocol::Pour(_) => None,
        }
    }

    pub fn pour_mut(&mut self) -> Option<&mut PourSection> {
        match &mut self.protocol {
            Protocol::Pour(p) => Some(p),
            Protocol::Compress(_) => None,
        }
    }

    /// The contact law, with `restitution` turned into ηn when given.
    pub fn law(&self) -> ContactLaw {
        let c = &self.contact;
        ContactLaw {
            kn_n_per_m: c.kn_n_per_m,
            kt_n_per_m: c.kt_n_per_m,
            eta_n: c.damping.eta_n(),
            eta_t: c.eta_t,
            mu: c.mu,
            mu_wall: c.mu_wall,
        }
    }
}
