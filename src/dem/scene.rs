//! The scenes of SPEC §4 — pouring (porosity study) and lattice fill + settle + piston
//! compression (stress study) — their profiles, the fidelity knob, and the run loop with
//! progress, checkpoints and VTK frames.
//!
//! Profiles: `profiles/scenes/pour.toml` and `compress.toml` hold the SPEC values and are
//! embedded in the binary. A user profile is merged over the embedded one of its kind, key by
//! key, then read strictly (unknown keys, wrong types and out-of-range values are errors that
//! name the key).

use super::body::BodyTemplate;
use super::checkpoint::{self, Checkpoint};
use super::law::{ContactLaw, ETA_N_MAX, eta_for_restitution_clamped, restitution_clamped};
use super::packing::{self, Container, Packing, RunStats};
use super::rotation::Quat;
use super::sim::{BLOWUP_OVERLAP_FRACTION, Integrator, Sim, SimParams};
use super::walls::Wall;
use super::{Vec3, vtk};
use crate::error::{Error, Result};
use rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The embedded SPEC profiles.
pub const POUR_PROFILE: &str = include_str!("../../profiles/scenes/pour.toml");
pub const COMPRESS_PROFILE: &str = include_str!("../../profiles/scenes/compress.toml");

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSection {
    pub kind: SceneKind,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesSection {
    pub density_kg_per_m3: f64,
    pub polydispersity: f64,
    #[serde(default)]
    pub dp_mm: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    pub kn_n_per_m: f64,
    pub kt_n_per_m: f64,
    #[serde(default)]
    pub eta_n: Option<f64>,
    #[serde(default)]
    pub restitution: Option<f64>,
    pub eta_t: f64,
    pub mu: f64,
    pub mu_wall: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerSection {
    #[serde(default)]
    pub diameter_mm: Option<f64>,
    #[serde(default)]
    pub diameter_particle_lengths: Option<f64>,
    #[serde(default)]
    pub height_mm: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    #[serde(default)]
    pub dt_s: Option<f64>,
    pub tcol_steps: f64,
    pub integrator: Integrator,
    pub gravity_m_per_s2: f64,
    pub skin_per_dp: f64,
}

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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressSection {
    pub lattice_gap_dp: f64,
    pub speed_max_m_per_s: f64,
    pub settle_time_factor: f64,
    pub piston_speed_m_per_s: f64,
    pub target_force_n: f64,
    pub hold_s: f64,
    pub overlap_limit_dp: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    pub core_trim_mm: f64,
    pub vtk_frame_interval_s: f64,
}

/// A scene profile, as read and validated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    pub scene: SceneSection,
    pub particles: ParticlesSection,
    pub contact: ContactSection,
    pub container: ContainerSection,
    pub time: TimeSection,
    #[serde(default)]
    pub pour: Option<PourSection>,
    #[serde(default)]
    pub compress: Option<CompressSection>,
    pub output: OutputSection,
}

/// Speed/accuracy presets of the DEM stage. `paper` runs the profile as written (the SPEC
/// values); `standard` takes SPEC's own rule dt = tcol/20 instead of the fixed dt; `fast` halves
/// the body count (for callers that pick counts), takes dt = tcol/10, stops settling at 10×
/// the kinetic energy and after half the time. The measured trade is in docs/dem.md.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fidelity {
    Fast,
    Standard,
    Paper,
}

impl Fidelity {
    pub fn name(self) -> &'static str {
        match self {
            Fidelity::Fast => "fast",
            Fidelity::Standard => "standard",
            Fidelity::Paper => "paper",
        }
    }

    /// Scale for body counts chosen by a caller (the pipeline); explicit counts are kept.
    pub fn count_scale(self) -> f64 {
        match self {
            Fidelity::Fast => 0.5,
            _ => 1.0,
        }
    }

    /// The scene with this preset applied (call it before flags that override single keys).
    pub fn applied(self, cfg: &SceneConfig) -> SceneConfig {
        let mut c = cfg.clone();
        self.apply(&mut c);
        c
    }

    /// Applies the preset to a scene.
    pub fn apply(self, cfg: &mut SceneConfig) {
        match self {
            Fidelity::Paper => {}
            Fidelity::Standard => {
                cfg.time.dt_s = None;
                cfg.time.tcol_steps = 20.0;
            }
            Fidelity::Fast => {
                cfg.time.dt_s = None;
                cfg.time.tcol_steps = 10.0;
                if let Some(p) = cfg.pour.as_mut() {
                    p.settle_ke_per_body_j *= 10.0;
                    p.settle_max_s *= 0.5;
                    p.settle_min_s *= 0.5;
                }
            }
        }
    }
}

impl std::str::FromStr for Fidelity {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "fast" => Ok(Fidelity::Fast),
            "standard" => Ok(Fidelity::Standard),
            "paper" => Ok(Fidelity::Paper),
            _ => Err(Error::input(
                "--fidelity",
                format!("unknown fidelity '{s}'"),
                "use fast, standard or paper",
            )),
        }
    }
}

fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// `": [section] key"` for the line of `text` holding byte `pos`.
fn key_at(text: &str, pos: usize) -> String {
    let pos = pos.min(text.len());
    let line_start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let section = text[..line_start]
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('['))
        .map(|l| l.trim().to_string());
    match (section, line.split_once('=')) {
        (Some(s), Some((k, _))) => format!(": {s} {}", k.trim()),
        (None, Some((k, _))) => format!(": {}", k.trim()),
        (Some(s), None) => format!(": {s}"),
        _ => String::new(),
    }
}

impl SceneConfig {
    /// The embedded SPEC profile of a kind.
    pub fn spec(kind: SceneKind) -> SceneConfig {
        let text = match kind {
            SceneKind::Pour => POUR_PROFILE,
            SceneKind::Compress => COMPRESS_PROFILE,
        };
        Self::parse(text, "embedded scene profile", None)
            .expect("embedded scene profiles are valid")
    }

    /// Reads a scene profile file; `kind` (from the command line) is used when the file has no
    /// `[scene] kind`.
    pub fn from_file(path: &Path, kind: Option<SceneKind>) -> Result<SceneConfig> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable(path, &e))?;
        Self::parse(&text, &path.display().to_string(), kind)
    }

    /// Parses profile text merged over the embedded profile of its kind, then validates.
    pub fn parse(text: &str, origin: &str, kind: Option<SceneKind>) -> Result<SceneConfig> {
        let user = crate::profile::parse_table(text, origin)?;
        let file_kind = match user.get("scene").and_then(|s| s.get("kind")) {
            None => None,
            Some(toml::Value::String(s)) => Some(s.parse::<SceneKind>().map_err(|_| {
                Error::input(
                    format!("{origin}: [scene] kind"),
                    format!("unknown scene '{s}'"),
                    "use pour or compress",
                )
            })?),
            Some(other) => {
                return Err(Error::input(
                    format!("{origin}: [scene] kind"),
                    format!("expected a string, found a {}", other.type_str()),
                    "write kind = \"pour\" or kind = \"compress\"",
                ));
            }
        };
        let kind = file_kind.or(kind).unwrap_or(SceneKind::Pour);
        let other = match kind {
            SceneKind::Pour => "compress",
            SceneKind::Compress => "pour",
        };
        if user.contains_key(other) {
            return Err(Error::input(
                format!("{origin}: [{other}]"),
                format!("section is not used by a {} scene", kind.name()),
                format!("remove it, or set [scene] kind = \"{other}\""),
            ));
        }
        let base_text = match kind {
            SceneKind::Pour => POUR_PROFILE,
            SceneKind::Compress => COMPRESS_PROFILE,
        };
        let mut table = crate::profile::parse_table(base_text, "embedded scene profile")?;
        if let Some(toml::Value::Table(c)) = user.get("contact") {
            // eta_n and restitution are alternatives: the user's choice replaces the default's.
            if c.contains_key("restitution") && !c.contains_key("eta_n") {
                if let Some(toml::Value::Table(bc)) = table.get_mut("contact") {
                    bc.remove("eta_n");
                }
            }
        }
        if let Some(toml::Value::Table(c)) = user.get("container") {
            if let Some(toml::Value::Table(bc)) = table.get_mut("container") {
                if c.contains_key("diameter_mm") && !c.contains_key("diameter_particle_lengths") {
                    bc.remove("diameter_particle_lengths");
                }
                if c.contains_key("diameter_particle_lengths") && !c.contains_key("diameter_mm") {
                    bc.remove("diameter_mm");
                }
            }
        }
        if let Some(toml::Value::Table(t)) = user.get("time") {
            if let Some(toml::Value::Table(bt)) = table.get_mut("time") {
                if t.get("dt_s").is_some_and(|v| v.as_str() == Some("auto")) {
                    bt.remove("dt_s");
                }
            }
        }
        let mut user = user;
        if let Some(toml::Value::Table(t)) = user.get_mut("time") {
            if t.get("dt_s").is_some_and(|v| v.as_str() == Some("auto")) {
                t.remove("dt_s");
            }
        }
        merge(&mut table, user);
        // Read through TOML text so that a type error can be traced to its key and section.
        let text = toml::to_string(&table)
            .map_err(|e| Error::Internal(format!("profile re-encoding: {e}")))?;
        let cfg: SceneConfig = toml::from_str(&text).map_err(|e| {
            let place = e.span().map(|span| key_at(&text, span.start)).unwrap_or_default();
            Error::input(
                format!("{origin}{place}"),
                e.message().to_string(),
                "check the key names, types and units against profiles/scenes/pour.toml or compress.toml",
            )
        })?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    pub fn kind(&self) -> SceneKind {
        self.scene.kind
    }

    /// Checks every value; errors name the key and the fix.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let bad = |key: &str, v: f64, want: &str| {
            Error::input(
                format!("{origin}: {key}"),
                format!("{v} is not {want}"),
                format!("give {key} {want}"),
            )
        };
        let pos = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(key, v, "a positive finite number"))
            }
        };
        let nonneg = |key: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(key, v, "a finite number >= 0"))
            }
        };
        pos(
            "[particles] density_kg_per_m3",
            self.particles.density_kg_per_m3,
        )?;
        let p = self.particles.polydispersity;
        if !(p.is_finite() && (0.0..0.5).contains(&p)) {
            return Err(bad("[particles] polydispersity", p, "in [0, 0.5)"));
        }
        if let Some(d) = self.particles.dp_mm {
            pos("[particles] dp_mm", d)?;
        }
        let c = &self.contact;
        match (c.eta_n, c.restitution) {
            (Some(_), Some(_)) => {
                return Err(Error::input(
                    format!("{origin}: [contact]"),
                    "both eta_n and restitution are given",
                    "give one of them: eta_n (damping ratio) or restitution (solved for eta_n)",
                ));
            }
            (None, None) => {
                return Err(Error::input(
                    format!("{origin}: [contact]"),
                    "neither eta_n nor restitution is given",
                    "give eta_n = 0.35 (SPEC) or restitution = E",
                ));
            }
            (None, Some(e)) => {
                if !(e.is_finite() && e > 0.0 && e <= 1.0) {
                    return Err(bad("[contact] restitution", e, "in (0, 1]"));
                }
                // The floored (no-pull) dashpot cannot bounce less than at ηn = 0.999, the
                // largest damping accepted: a lower restitution would silently become that one.
                let e_min = restitution_clamped(ETA_N_MAX);
                if e < e_min {
                    return Err(Error::input(
                        format!("{origin}: [contact] restitution"),
                        format!(
                            "{e} is below {e_min:.4}, the least restitution of the contact law (a dashpot that never pulls, at the largest damping eta_n = {ETA_N_MAX})"
                        ),
                        format!("give restitution >= {:.4}", (e_min * 1e4).ceil() / 1e4),
                    ));
                }
            }
            _ => {}
        }
        self.law().validate(origin)?;
        match (
            self.container.diameter_mm,
            self.container.diameter_particle_lengths,
        ) {
            (Some(d), None) => pos("[container] diameter_mm", d)?,
            (None, Some(f)) => pos("[container] diameter_particle_lengths", f)?,
            _ => {
                return Err(Error::input(
                    format!("{origin}: [container]"),
                    "give exactly one of diameter_mm and diameter_particle_lengths",
                    "keep one of the two keys",
                ));
            }
        }
        if let Some(h) = self.container.height_mm {
            pos("[container] height_mm", h)?;
        }
        let t = &self.time;
        if let Some(dt) = t.dt_s {
            pos("[time] dt_s", dt)?;
        }
        if !(t.tcol_steps.is_finite() && t.tcol_steps >= 1.0) {
            return Err(bad("[time] tcol_steps", t.tcol_steps, ">= 1 (SPEC: 20)"));
        }
        if !(t.gravity_m_per_s2.is_finite() && t.gravity_m_per_s2 >= 0.0) {
            return Err(bad(
                "[time] gravity_m_per_s2",
                t.gravity_m_per_s2,
                "a finite number >= 0",
            ));
        }
        if !(t.skin_per_dp.is_finite() && t.skin_per_dp > 0.0 && t.skin_per_dp <= 2.0) {
            return Err(bad("[time] skin_per_dp", t.skin_per_dp, "in (0, 2]"));
        }
        pos("[output] core_trim_mm", self.output.core_trim_mm + 1.0)
            .map_err(|_| bad("[output] core_trim_mm", self.output.core_trim_mm, ">= 0"))?;
        nonneg("[output] core_trim_mm", self.output.core_trim_mm)?;
        pos(
            "[output] vtk_frame_interval_s",
            self.output.vtk_frame_interval_s,
        )?;
        match self.scene.kind {
            SceneKind::Pour => {
                if self.compress.is_some() {
                    return Err(Error::input(
                        format!("{origin}: [compress]"),
                        "section is not used by a pour scene",
                        "remove it, or set [scene] kind = \"compress\"",
                    ));
                }
                let Some(p) = &self.pour else {
                    return Err(Error::input(
                        format!("{origin}: [pour]"),
                        "missing",
                        "add the [pour] section",
                    ));
                };
                pos("[pour] insertion_height_mm", p.insertion_height_mm)?;
                if p.batch_grid == 0 || p.batch_grid > 100 {
                    return Err(bad("[pour] batch_grid", p.batch_grid as f64, "in 1..=100"));
                }
                pos("[pour] batch_interval_s", p.batch_interval_s)?;
                nonneg(
                    "[pour] horizontal_speed_max_m_per_s",
                    p.horizontal_speed_max_m_per_s,
                )?;
                nonneg("[pour] settle_min_s", p.settle_min_s)?;
                pos("[pour] settle_max_s", p.settle_max_s)?;
                if p.settle_max_s < p.settle_min_s {
                    return Err(bad(
                        "[pour] settle_max_s",
                        p.settle_max_s,
                        ">= settle_min_s",
                    ));
                }
                nonneg("[pour] settle_ke_per_body_j", p.settle_ke_per_body_j)?;
                match self.container.height_mm {
                    None => {
                        return Err(Error::input(
                            format!("{origin}: [container] height_mm"),
                            "missing for a pour scene",
                            "give the cylinder height, mm (SPEC: 700)",
                        ));
                    }
                    Some(h) if h <= p.insertion_height_mm => {
                        return Err(bad(
                            "[pour] insertion_height_mm",
                            p.insertion_height_mm,
                            "below [container] height_mm",
                        ));
                    }
                    _ => {}
                }
            }
            SceneKind::Compress => {
                if self.pour.is_some() {
                    return Err(Error::input(
                        format!("{origin}: [pour]"),
                        "section is not used by a compress scene",
                        "remove it, or set [scene] kind = \"pour\"",
                    ));
                }
                let Some(c) = &self.compress else {
                    return Err(Error::input(
                        format!("{origin}: [compress]"),
                        "missing",
                        "add the [compress] section",
                    ));
                };
                nonneg("[compress] lattice_gap_dp", c.lattice_gap_dp)?;
                nonneg("[compress] speed_max_m_per_s", c.speed_max_m_per_s)?;
                nonneg("[compress] settle_time_factor", c.settle_time_factor)?;
                pos("[compress] piston_speed_m_per_s", c.piston_speed_m_per_s)?;
                pos("[compress] target_force_n", c.target_force_n)?;
                nonneg("[compress] hold_s", c.hold_s)?;
                pos("[compress] overlap_limit_dp", c.overlap_limit_dp)?;
            }
        }
        Ok(())
    }

    /// The contact law, with `restitution` turned into ηn when given.
    pub fn law(&self) -> ContactLaw {
        let c = &self.contact;
        ContactLaw {
            kn_n_per_m: c.kn_n_per_m,
            kt_n_per_m: c.kt_n_per_m,
            eta_n: c
                .eta_n
                .unwrap_or_else(|| eta_for_restitution_clamped(c.restitution.unwrap_or(1.0))),
            eta_t: c.eta_t,
            mu: c.mu,
            mu_wall: c.mu_wall,
        }
    }
}

/// Body templates of a scene and how often each is drawn.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BodySpec {
    pub templates: Vec<BodyTemplate>,
    /// Relative frequency of each template (same length, > 0).
    pub weights: Vec<f64>,
    pub count: usize,
}

impl BodySpec {
    pub fn single(template: BodyTemplate, count: usize) -> BodySpec {
        BodySpec {
            templates: vec![template],
            weights: vec![1.0],
            count,
        }
    }
}

/// Progress of a run, for a progress bar.
#[derive(Clone, Debug)]
pub struct Progress {
    pub phase: &'static str,
    pub simulated_s: f64,
    /// Estimate of the total simulated time, s.
    pub total_s: f64,
    pub steps: u64,
    pub bodies: usize,
    pub steps_per_s: f64,
}

/// How to run: threads, seed, side outputs.
pub struct RunOptions<'a> {
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    pub seed: u64,
    /// The preset the scene was prepared with ([`Fidelity::apply`]); recorded in the results.
    pub fidelity: Fidelity,
    /// Write the state here periodically (atomically).
    pub checkpoint: Option<PathBuf>,
    /// Wall-clock seconds between checkpoints.
    pub checkpoint_interval_s: f64,
    pub vtk_dir: Option<PathBuf>,
    pub progress: Option<&'a mut (dyn FnMut(&Progress) + Send)>,
    /// Files the run reads (never overwritten).
    pub inputs: Vec<PathBuf>,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        RunOptions {
            threads: None,
            seed: 1,
            fidelity: Fidelity::Paper,
            checkpoint: None,
            checkpoint_interval_s: 60.0,
            vtk_dir: None,
            progress: None,
            inputs: Vec::new(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    Insert,
    Settle,
    Approach,
    Hold,
    Done,
}

/// Where a scene is: everything besides the simulation that a checkpoint must restore.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SceneState {
    pub phase: Phase,
    pub inserted: usize,
    pub batch: u64,
    pub next_batch_s: f64,
    pub phase_start_s: f64,
    pub settle_until_s: f64,
    pub piston_index: Option<usize>,
    pub piston_z_m: f64,
    pub piston_v_m_per_s: f64,
    pub container_radius_m: f64,
    pub body_steps: u64,
    pub wall_s: f64,
    pub next_vtk_s: f64,
    pub vtk_frame: u32,
    pub warnings: Vec<String>,
    pub settled: bool,
    pub stop_reason: String,
    pub seed: u64,
}

/// Derived numbers of a scene.
#[derive(Clone, Copy, Debug)]
pub struct TimeStep {
    pub dt_s: f64,
    pub tcol_s: f64,
    pub dt_stable_max_s: f64,
}

/// The time step of a scene for its lightest body pair, with the stability check.
pub fn time_step(cfg: &SceneConfig, spec: &BodySpec) -> Result<TimeStep> {
    let mmin = spec
        .templates
        .iter()
        .map(|t| t.mass_kg)
        .fold(f64::INFINITY, f64::min)
        * (1.0 - cfg.particles.polydispersity).powi(3);
    let law = cfg.law();
    let tcol = law.tcol_s(0.5 * mmin);
    // SPEC's tcol grows as 1/sqrt(1 − ηn²) with the damping, but damping does not make an
    // explicit step any more stable (the spring's frequency is unchanged and the dashpot adds
    // its own limit): near ηn = 1 the damped tcol is 20× the undamped one and a step of tcol/5
    // blows up (tests/it/robustness_extremes.rs). The limit is therefore taken from the undamped
    // contact, which is never longer.
    let tcol_undamped = ContactLaw { eta_n: 0.0, ..law }.tcol_s(0.5 * mmin);
    let dt_max = tcol_undamped * cfg.time.integrator.stable_tcol_fraction();
    let dt = cfg.time.dt_s.unwrap_or(tcol / cfg.time.tcol_steps);
    if dt > dt_max {
        return Err(Error::input(
            "[time] dt_s",
            format!(
                "{dt:.3e} s is above the stability limit {dt_max:.3e} s of {} (tcol = {tcol:.3e} s for the lightest pair, {tcol_undamped:.3e} s undamped; the limit is the undamped tcol × {:.3})",
                cfg.time.integrator.name(),
                cfg.time.integrator.stable_tcol_fraction()
            ),
            format!(
                "use dt_s <= {:.3e} s (SPEC: tcol/20 = {:.3e} s{}), or raise the particle mass / lower kn",
                dt_max,
                tcol / 20.0,
                if tcol / 20.0 > dt_max {
                    ", too long here: the damping stretches tcol"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(TimeStep {
        dt_s: dt,
        tcol_s: tcol,
        dt_stable_max_s: dt_max,
    })
}

/// The random stream `stream` of a run seeded `seed` (also used by the LAMMPS deck writer, so
/// that its insertions are the same as aggfab's).
pub(crate) fn rng_for(seed: u64, stream: u64) -> rand_pcg::Pcg64Mcg {
    // SplitMix64 of (seed, stream): independent, reproducible streams per batch.
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    rand_pcg::Pcg64Mcg::seed_from_u64(z ^ (z >> 31))
}

/// A uniform draw in [0, 1) with 53 random bits.
pub(crate) fn uniform(rng: &mut rand_pcg::Pcg64Mcg) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The template a uniform draw `u` picks, by the spec's weights.
pub(crate) fn pick_template(spec: &BodySpec, u: f64) -> usize {
    let total: f64 = spec.weights.iter().sum();
    let mut acc = 0.0;
    for (i, w) in spec.weights.iter().enumerate() {
        acc += w / total;
        if u < acc {
            return i;
        }
    }
    spec.weights.len() - 1
}

/// One body of a pour batch, as drawn: template, size factor, place, orientation, velocity.
pub(crate) struct PourDraw {
    pub template: usize,
    pub scale: f64,
    pub position_m: Vec3,
    pub orientation: Quat,
    pub velocity_m_per_s: Vec3,
}

/// The `n` bodies of pour batch `batch` (SPEC §4: a square grid at the insertion height when it
/// fits, else random non-overlapping places in a slab above it), clear of the bodies already
/// in the container (`existing_m`, centres). `first_body` only names the body in the error.
/// The DEM run and the LAMMPS deck writer both insert through this, so they draw the same
/// bodies from the same seed.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pour_batch(
    cfg: &SceneConfig,
    spec: &BodySpec,
    seed: u64,
    batch: u64,
    first_body: usize,
    n: usize,
    container_radius_m: f64,
    existing_m: &[Vec3],
) -> Result<Vec<PourDraw>> {
    let p = cfg.pour.as_ref().expect("pour scene");
    let poly = cfg.particles.polydispersity;
    let g = p.batch_grid as usize;
    let mut rng = rng_for(seed, batch);
    let rb = spec
        .templates
        .iter()
        .map(|t| t.bounding_radius_m)
        .fold(0.0, f64::max)
        * (1.0 + poly);
    let rc = container_radius_m;
    let z0 = p.insertion_height_mm * 1e-3;
    let gap = 0.05 * rb;
    let s = 2.0 * rb + gap;
    let half = 0.5 * (g as f64 - 1.0);
    let fits = half * s * std::f64::consts::SQRT_2 + rb <= rc - gap;
    let top = cfg.container.height_mm.unwrap_or(f64::INFINITY) * 1e-3;
    let existing: Vec<&Vec3> = existing_m.iter().filter(|x| x.z > z0 - 4.0 * rb).collect();
    let lim = (2.0 * rb + gap) * (2.0 * rb + gap);
    let free = |c: &Vec3, placed: &[Vec3]| {
        placed
            .iter()
            .chain(existing.iter().copied())
            .all(|q| (c - q).norm_squared() >= lim)
    };
    let mut placed: Vec<Vec3> = Vec::with_capacity(n);
    for k in 0..n {
        let mut site = None;
        if fits {
            let (i, j) = (k % g, k / g);
            let c = Vec3::new((i as f64 - half) * s, (j as f64 - half) * s, z0);
            if free(&c, &placed) {
                site = Some(c);
            }
        }
        let mut slab = 4.0 * rb;
        let mut tries = 0;
        while site.is_none() {
            let rr = (rc - rb - gap) * uniform(&mut rng).sqrt();
            let th = std::f64::consts::TAU * uniform(&mut rng);
            let c = Vec3::new(rr * th.cos(), rr * th.sin(), z0 + slab * uniform(&mut rng));
            if free(&c, &placed) {
                site = Some(c);
            }
            tries += 1;
            if tries % 500 == 0 {
                slab += 2.0 * rb;
            }
            if z0 + slab > top + 20.0 * rb {
                return Err(Error::input(
                    "[pour]",
                    format!(
                        "no free place for body {} near the insertion height {:.0} mm: the container is full",
                        first_body + k,
                        z0 * 1e3
                    ),
                    "lower --count, widen the container or raise insertion_height_mm",
                ));
            }
        }
        placed.push(site.expect("placed"));
    }
    let vmax = p.horizontal_speed_max_m_per_s;
    Ok(placed
        .into_iter()
        .map(|x| {
            let template = pick_template(spec, uniform(&mut rng));
            let scale = 1.0 + poly * (2.0 * uniform(&mut rng) - 1.0);
            let orientation =
                Quat::uniform(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng));
            let velocity_m_per_s = Vec3::new(
                vmax * (2.0 * uniform(&mut rng) - 1.0),
                vmax * (2.0 * uniform(&mut rng) - 1.0),
                0.0,
            );
            PourDraw {
                template,
                scale,
                position_m: x,
                orientation,
                velocity_m_per_s,
            }
        })
        .collect())
}

/// A scene being run.
pub struct SceneRun {
    pub cfg: SceneConfig,
    pub spec: BodySpec,
    pub sim: Sim,
    pub state: SceneState,
    pub fidelity: Fidelity,
    ts: TimeStep,
}

impl SceneRun {
    /// Sets up a scene (walls, time step); bodies come in as the run proceeds.
    pub fn new(
        cfg: &SceneConfig,
        spec: &BodySpec,
        seed: u64,
        fidelity: Fidelity,
    ) -> Result<SceneRun> {
        let cfg = cfg.clone();
        cfg.validate("scene")?;
        if spec.templates.is_empty()
            || spec.templates.len() != spec.weights.len()
            || spec.weights.iter().any(|w| !(w.is_finite() && *w > 0.0))
        {
            return Err(Error::input(
                "bodies",
                "templates and weights do not match",
                "give one positive weight per template",
            ));
        }
        if spec.count == 0 {
            return Err(Error::input(
                "--count",
                "0 bodies",
                "give --count N with N >= 1",
            ));
        }
        let ts = time_step(&cfg, spec)?;
        let law = cfg.law();
        let dp_min = spec
            .templates
            .iter()
            .map(|t| t.dp_min_m)
            .fold(f64::INFINITY, f64::min)
            * (1.0 - cfg.particles.polydispersity);
        let length = spec
            .templates
            .iter()
            .map(|t| t.length_m)
            .fold(0.0, f64::max);
        let radius = match (
            cfg.container.diameter_mm,
            cfg.container.diameter_particle_lengths,
        ) {
            (Some(d), _) => 0.5 * d * 1e-3,
            (_, Some(f)) => 0.5 * f * length,
            _ => unreachable!("validated"),
        };
        let rb = spec
            .templates
            .iter()
            .map(|t| t.bounding_radius_m)
            .fold(0.0, f64::max)
            * (1.0 + cfg.particles.polydispersity);
        if radius < 1.5 * rb {
            return Err(Error::input(
                "[container]",
                format!(
                    "the cylinder radius {:.1} mm does not hold a particle of bounding radius {:.1} mm",
                    radius * 1e3,
                    rb * 1e3
                ),
                "make the container wider or the particles smaller",
            ));
        }
        let params = SimParams {
            law,
            dt_s: ts.dt_s,
            gravity_m_per_s2: Vec3::new(0.0, 0.0, -cfg.time.gravity_m_per_s2),
            integrator: cfg.time.integrator,
            skin_m: cfg.time.skin_per_dp * dp_min,
            blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
        };
        let mut walls = vec![
            Wall::Plane {
                point_m: Vec3::zeros(),
                normal: Vec3::z(),
                velocity_m_per_s: Vec3::zeros(),
            },
            Wall::Cylinder {
                center_x_m: 0.0,
                center_y_m: 0.0,
                radius_m: radius,
            },
        ];
        let mut piston_index = None;
        if cfg.kind() == SceneKind::Compress {
            // Parked far above until the settle ends.
            walls.push(Wall::Plane {
                point_m: Vec3::new(0.0, 0.0, 1e6),
                normal: -Vec3::z(),
                velocity_m_per_s: Vec3::zeros(),
            });
            piston_index = Some(2);
        }
        let sim = Sim::new(params, spec.templates.clone(), walls)?;
        let mut warnings = Vec::new();
        if ts.dt_s > ts.tcol_s / 20.0 * (1.0 + 1e-9) {
            warnings.push(format!(
                "dt {:.3e} s is above SPEC's tcol/20 = {:.3e} s: stable, but less accurate than the study's setting",
                ts.dt_s,
                ts.tcol_s / 20.0
            ));
        }
        let state = SceneState {
            phase: Phase::Insert,
            inserted: 0,
            batch: 0,
            next_batch_s: 0.0,
            phase_start_s: 0.0,
            settle_until_s: 0.0,
            piston_index,
            piston_z_m: 1e6,
            piston_v_m_per_s: 0.0,
            container_radius_m: radius,
            body_steps: 0,
            wall_s: 0.0,
            next_vtk_s: 0.0,
            vtk_frame: 0,
            warnings,
            settled: false,
            stop_reason: String::new(),
            seed,
        };
        Ok(SceneRun {
            cfg,
            spec: spec.clone(),
            sim,
            state,
            fidelity,
            ts,
        })
    }

    /// Inserts the next pour batch ([`pour_batch`]).
    fn insert_batch(&mut self) -> Result<()> {
        let n = (self.cfg.pour.as_ref().expect("pour scene").batch_grid as usize)
            .pow(2)
            .min(self.spec.count - self.state.inserted);
        let existing: Vec<Vec3> = (0..self.sim.n_bodies())
            .map(|i| self.sim.position(i))
            .collect();
        let draws = pour_batch(
            &self.cfg,
            &self.spec,
            self.state.seed,
            self.state.batch,
            self.state.inserted,
            n,
            self.state.container_radius_m,
            &existing,
        )?;
        for d in draws {
            self.sim.add_body(
                d.template,
                d.scale,
                d.position_m,
                d.orientation,
                d.velocity_m_per_s,
                Vec3::zeros(),
            )?;
        }
        self.state.inserted += n;
        self.state.batch += 1;
        self.state.next_batch_s =
            self.state.batch as f64 * self.cfg.pour.as_ref().expect("pour scene").batch_interval_s;
        Ok(())
    }

    /// Compression scene: all bodies on a square lattice (free gap `lattice_gap_dp`·dp between
    /// sites sized by the particle length), random orientations and velocities.
    fn fill_lattice(&mut self) -> Result<()> {
        let c = self.cfg.compress.clone().expect("compress scene");
        let mut rng = rng_for(self.state.seed, u64::MAX);
        let poly = self.cfg.particles.polydispersity;
        let len = self
            .spec
            .templates
            .iter()
            .map(|t| t.length_m)
            .fold(0.0, f64::max)
            * (1.0 + poly);
        let dp = self
            .spec
            .templates
            .iter()
            .map(|t| t.dp_min_m)
            .fold(f64::INFINITY, f64::min);
        // A body reaches its bounding radius from its centre of mass in any orientation, which
        // for non-convex or lopsided shapes (a tetrahedron frame) is more than half its length.
        let reach = self
            .spec
            .templates
            .iter()
            .map(|t| t.bounding_radius_m)
            .fold(0.0, f64::max)
            * (1.0 + poly);
        let a = len.max(2.0 * reach) + c.lattice_gap_dp * dp;
        let rc = self.state.container_radius_m;
        let m = (rc / a).ceil() as i64 + 1;
        let mut layer = Vec::new();
        for j in -m..=m {
            for i in -m..=m {
                let (x, y) = (i as f64 * a, j as f64 * a);
                if (x * x + y * y).sqrt() + reach + 0.25 * c.lattice_gap_dp * dp <= rc {
                    layer.push((x, y));
                }
            }
        }
        if layer.is_empty() {
            return Err(Error::input(
                "[container]",
                "no lattice site fits in the cylinder",
                "make the container wider",
            ));
        }
        let n = self.spec.count;
        let mut top: f64 = 0.0;
        for k in 0..n {
            let (x, y) = layer[k % layer.len()];
            let z = reach + 0.5 * c.lattice_gap_dp * dp + (k / layer.len()) as f64 * a;
            top = top.max(z + reach);
            let t = pick_template(&self.spec, uniform(&mut rng));
            let scale = 1.0 + poly * (2.0 * uniform(&mut rng) - 1.0);
            let q = Quat::uniform(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng));
            let vm = c.speed_max_m_per_s;
            let v = Vec3::new(
                vm * (2.0 * uniform(&mut rng) - 1.0),
                vm * (2.0 * uniform(&mut rng) - 1.0),
                vm * (2.0 * uniform(&mut rng) - 1.0),
            );
            self.sim
                .add_body(t, scale, Vec3::new(x, y, z), q, v, Vec3::zeros())?;
        }
        self.state.inserted = n;
        let g = self.cfg.time.gravity_m_per_s2.max(1e-9);
        self.state.settle_until_s =
            self.sim.time_s() + c.settle_time_factor * (2.0 * top / g).sqrt();
        let diameter = 2.0 * rc;
        let packed_height =
            n as f64 * self.spec.templates[0].volume_m3 / (0.6 * std::f64::consts::PI * rc * rc);
        if packed_height < 2.0 * diameter {
            self.state.warnings.push(format!(
                "the packing will be about {:.0} mm high, less than 2 × the diameter {:.0} mm that SPEC §4 asks for: raise --count",
                packed_height * 1e3,
                diameter * 1e3
            ));
        }
        Ok(())
    }

    fn total_estimate_s(&self) -> f64 {
        match self.cfg.kind() {
            SceneKind::Pour => {
                let p = self.cfg.pour.as_ref().expect("pour");
                let g = (p.batch_grid * p.batch_grid) as f64;
                (self.spec.count as f64 / g).ceil().max(1.0) * p.batch_interval_s
                    - p.batch_interval_s
                    + p.settle_max_s
            }
            SceneKind::Compress => {
                let c = self.cfg.compress.as_ref().expect("compress");
                self.state.settle_until_s.max(self.sim.time_s()) + 0.02 + c.hold_s
            }
        }
    }

    /// Advances the scene's phase logic before a step. Returns false when done.
    fn advance_phase(&mut self) -> Result<bool> {
        let t = self.sim.time_s();
        match (self.cfg.kind(), self.state.phase) {
            (_, Phase::Done) => return Ok(false),
            (SceneKind::Pour, Phase::Insert) => {
                if t >= self.state.next_batch_s - 1e-12 {
                    self.insert_batch()?;
                    if self.state.inserted >= self.spec.count {
                        self.state.phase = Phase::Settle;
                        self.state.phase_start_s = t;
                    }
                }
            }
            (SceneKind::Pour, Phase::Settle) => {
                let p = self.cfg.pour.as_ref().expect("pour");
                let since = t - self.state.phase_start_s;
                let ke_body = self.sim.kinetic_energy_j() / self.sim.n_bodies().max(1) as f64;
                if since >= p.settle_min_s && ke_body < p.settle_ke_per_body_j {
                    self.state.settled = true;
                    self.state.stop_reason = format!(
                        "settled: kinetic energy per body {ke_body:.2e} J < {:.1e} J",
                        p.settle_ke_per_body_j
                    );
                    self.state.phase = Phase::Done;
                } else if since >= p.settle_max_s {
                    self.state.settled = ke_body < p.settle_ke_per_body_j;
                    self.state.stop_reason = format!(
                        "settle time {:.3} s reached (kinetic energy per body {ke_body:.2e} J)",
                        p.settle_max_s
                    );
                    self.state.phase = Phase::Done;
                }
            }
            (SceneKind::Compress, Phase::Insert) => {
                self.fill_lattice()?;
                self.state.phase = Phase::Settle;
                self.state.phase_start_s = t;
            }
            (SceneKind::Compress, Phase::Settle) => {
                if t >= self.state.settle_until_s {
                    let bodies = Packing::body_records(&self.sim);
                    let top = packing::bed_top_m(&bodies);
                    let dp = self
                        .spec
                        .templates
                        .iter()
                        .map(|t| t.dp_min_m)
                        .fold(f64::INFINITY, f64::min);
                    let c = self.cfg.compress.as_ref().expect("compress");
                    self.state.piston_z_m = top + 0.5 * dp;
                    self.state.piston_v_m_per_s = -c.piston_speed_m_per_s;
                    self.state.phase = Phase::Approach;
                    self.state.phase_start_s = t;
                    self.update_piston();
                }
            }
            (SceneKind::Compress, Phase::Approach) => {
                let c = self.cfg.compress.as_ref().expect("compress");
                let f = self.piston_force();
                if f >= c.target_force_n {
                    if c.hold_s > 0.0 {
                        self.state.piston_v_m_per_s = 0.0;
                        self.update_piston();
                        self.state.phase = Phase::Hold;
                        self.state.phase_start_s = t;
                    } else {
                        // The packing as loaded: the force includes its viscous part.
                        self.state.settled = true;
                        self.state.stop_reason = format!(
                            "piston force {f:.1} N reached the target {:.1} N",
                            c.target_force_n
                        );
                        self.state.phase = Phase::Done;
                    }
                } else if self.state.piston_z_m <= 0.0 {
                    return Err(Error::numerical(
                        "compression",
                        "the piston reached the floor without the target force",
                        "lower target_force_n or raise --count",
                    ));
                } else {
                    self.state.piston_z_m += self.state.piston_v_m_per_s * self.sim.params.dt_s;
                    self.update_piston();
                }
            }
            (SceneKind::Compress, Phase::Hold) => {
                let c = self.cfg.compress.as_ref().expect("compress");
                if t - self.state.phase_start_s >= c.hold_s {
                    self.state.settled = true;
                    self.state.stop_reason = format!(
                        "piston force {:.1} N reached the target {:.1} N",
                        self.piston_force(),
                        c.target_force_n
                    );
                    self.state.phase = Phase::Done;
                }
            }
            (SceneKind::Pour, _) => unreachable!("pour phases"),
        }
        Ok(self.state.phase != Phase::Done)
    }

    fn update_piston(&mut self) {
        if let Some(i) = self.state.piston_index {
            self.sim.set_wall(
                i,
                Wall::Plane {
                    point_m: Vec3::new(0.0, 0.0, self.state.piston_z_m),
                    normal: -Vec3::z(),
                    velocity_m_per_s: Vec3::new(0.0, 0.0, self.state.piston_v_m_per_s),
                },
            );
        }
    }

    /// Upward force of the packing on the piston, N.
    pub fn piston_force(&self) -> f64 {
        self.state
            .piston_index
            .map_or(0.0, |i| self.sim.last.wall_force_n[i].z)
    }

    /// Runs to the end (or until `max_steps` more steps, for tests of interruption).
    pub fn run(&mut self, opts: &mut RunOptions, max_steps: Option<u64>) -> Result<bool> {
        let start = Instant::now();
        let wall_before = self.state.wall_s;
        let mut last_ckpt = Instant::now();
        let mut last_progress = Instant::now();
        let mut steps_at_progress = self.sim.steps();
        let budget_steps = max_steps.map(|m| self.sim.steps() + m);
        const CHECK_EVERY: u64 = 100;
        loop {
            if !self.advance_phase()? {
                break;
            }
            self.sim.step()?;
            self.state.body_steps += self.sim.n_bodies() as u64;
            self.sim.check_energy(0.02)?;
            if self.sim.steps() % CHECK_EVERY == 0 {
                self.state.wall_s = wall_before + start.elapsed().as_secs_f64();
                if let Some(dir) = &opts.vtk_dir {
                    if self.sim.time_s() >= self.state.next_vtk_s {
                        self.write_vtk_frame(dir)?;
                    }
                }
                if let Some(path) = &opts.checkpoint {
                    if last_ckpt.elapsed().as_secs_f64() >= opts.checkpoint_interval_s {
                        checkpoint::write(path, &self.checkpoint(), &opts.inputs)?;
                        last_ckpt = Instant::now();
                    }
                }
                if let Some(cb) = opts.progress.as_mut() {
                    let el = last_progress.elapsed().as_secs_f64();
                    if el >= 0.2 {
                        let sps = (self.sim.steps() - steps_at_progress) as f64 / el;
                        cb(&Progress {
                            phase: match self.state.phase {
                                Phase::Insert => "insert",
                                Phase::Settle => "settle",
                                Phase::Approach => "compress",
                                Phase::Hold => "hold",
                                Phase::Done => "done",
                            },
                            simulated_s: self.sim.time_s(),
                            total_s: self.total_estimate_s(),
                            steps: self.sim.steps(),
                            bodies: self.sim.n_bodies(),
                            steps_per_s: sps,
                        });
                        last_progress = Instant::now();
                        steps_at_progress = self.sim.steps();
                    }
                }
            }
            if budget_steps.is_some_and(|b| self.sim.steps() >= b) {
                self.state.wall_s = wall_before + start.elapsed().as_secs_f64();
                return Ok(false);
            }
        }
        self.state.wall_s = wall_before + start.elapsed().as_secs_f64();
        if let Some(dir) = &opts.vtk_dir {
            self.write_vtk_frame(dir)?;
        }
        if let Some(path) = &opts.checkpoint {
            checkpoint::write(path, &self.checkpoint(), &opts.inputs)?;
        }
        Ok(true)
    }

    fn write_vtk_frame(&mut self, dir: &Path) -> Result<()> {
        let path = dir.join(format!("bodies_{:05}.vtk", self.state.vtk_frame));
        vtk::write_bodies(&path, &self.sim)?;
        if self.state.vtk_frame == 0 {
            let h = self.cfg.container.height_mm.map_or_else(
                || packing::bed_top_m(&Packing::body_records(&self.sim)),
                |h| h * 1e-3,
            );
            vtk::write_container(&dir.join("container.vtk"), self.state.container_radius_m, h)?;
        }
        self.state.vtk_frame += 1;
        self.state.next_vtk_s = self.sim.time_s() + self.cfg.output.vtk_frame_interval_s;
        Ok(())
    }

    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            cfg: self.cfg.clone(),
            spec: self.spec.clone(),
            fidelity: self.fidelity,
            scene: self.state.clone(),
            sim: self.sim.state(),
        }
    }

    /// A run restored from a checkpoint.
    pub fn from_checkpoint(c: Checkpoint) -> Result<SceneRun> {
        let ts = time_step(&c.cfg, &c.spec)?;
        let mut run = SceneRun {
            sim: Sim::from_state(c.sim)?,
            cfg: c.cfg,
            spec: c.spec,
            state: c.scene,
            fidelity: c.fidelity,
            ts,
        };
        run.ts.dt_s = run.sim.params.dt_s;
        Ok(run)
    }

    /// The finished packing.
    pub fn packing(&self, threads: usize) -> Packing {
        let sim = &self.sim;
        let bodies = Packing::body_records(sim);
        let contacts = sim.contacts();
        let radius = self.state.container_radius_m;
        let top = match self.state.piston_index {
            Some(_) if self.state.phase != Phase::Insert && self.state.piston_z_m < 1e5 => {
                self.state.piston_z_m
            }
            _ => packing::bed_top_m(&bodies),
        };
        let trim = self.cfg.output.core_trim_mm * 1e-3;
        let porosity = packing::porosity_between(&self.spec.templates, &bodies, radius, 0.0, top);
        let porosity_core =
            packing::porosity_between(&self.spec.templates, &bodies, radius, trim, top - trim);
        let n = sim.n_bodies();
        let pair_contacts = contacts.iter().filter(|c| c.body_j.is_some()).count();
        let wall_contacts = contacts.len() - pair_contacts;
        let mut max_overlap: f64 = 0.0;
        for c in &contacts {
            let ri = sim
                .body_capsules(c.body_i as usize)
                .iter()
                .map(|k| k.radius)
                .fold(f64::INFINITY, f64::min);
            let rj = c.body_j.map_or(f64::INFINITY, |j| {
                sim.body_capsules(j as usize)
                    .iter()
                    .map(|k| k.radius)
                    .fold(f64::INFINITY, f64::min)
            });
            max_overlap = max_overlap.max(c.overlap_m / (2.0 * ri.min(rj)));
        }
        let mut warnings = self.state.warnings.clone();
        if let Some(c) = &self.cfg.compress {
            if sim.max_overlap_dp_run() > c.overlap_limit_dp {
                warnings.push(format!(
                    "the largest overlap during the run was {:.3} dp, above the {:.3} dp SPEC §4 allows: lower dt_s or raise kn",
                    sim.max_overlap_dp_run(),
                    c.overlap_limit_dp
                ));
            }
        }
        if !porosity_core.is_finite() {
            warnings.push(format!("the packing is lower than twice core_trim_mm ({:.0} mm): porosity_core is undefined", 2.0 * trim * 1e3));
        }
        let wall_s = self.state.wall_s.max(1e-9);
        let law = sim.params.law;
        let memory = sim.memory_bytes();
        let stats = RunStats {
            bodies: n,
            capsules: sim.n_capsules(),
            steps: sim.steps(),
            simulated_s: sim.time_s(),
            wall_s: self.state.wall_s,
            body_steps_per_s: self.state.body_steps as f64 / wall_s,
            capsule_steps_per_s: self.state.body_steps as f64 * sim.n_capsules() as f64
                / n.max(1) as f64
                / wall_s,
            threads,
            seed: self.state.seed,
            dt_s: sim.params.dt_s,
            tcol_s: self.ts.tcol_s,
            dt_stable_max_s: self.ts.dt_stable_max_s,
            integrator: sim.params.integrator.name().to_string(),
            fidelity: self.fidelity.name().to_string(),
            restitution_spec: law.restitution_spec(),
            restitution_effective: law.restitution_effective(),
            porosity,
            porosity_core: if porosity_core.is_finite() {
                porosity_core
            } else {
                0.0
            },
            bed_height_m: top,
            max_overlap_dp: max_overlap,
            max_overlap_dp_run: sim.max_overlap_dp_run(),
            kinetic_energy_j: sim.kinetic_energy_j(),
            kinetic_energy_per_body_j: sim.kinetic_energy_j() / n.max(1) as f64,
            contacts: pair_contacts,
            wall_contacts,
            coordination: 2.0 * pair_contacts as f64 / n.max(1) as f64,
            neighbor_builds: sim.neighbor_builds(),
            settled: self.state.settled,
            stop_reason: self.state.stop_reason.clone(),
            features: Some(sim.features),
            memory_bytes: memory,
            memory_bytes_per_body: memory as f64 / n.max(1) as f64,
            warnings,
        };
        let container = Container {
            radius_m: radius,
            floor_z_m: 0.0,
            height_m: self.cfg.container.height_mm.map_or(top, |h| h * 1e-3),
            piston_z_m: self.state.piston_index.map(|_| self.state.piston_z_m),
            piston_force_n: self.state.piston_index.map(|_| self.piston_force()),
            floor_force_n: -sim.last.wall_force_n[0].z,
        };
        Packing {
            templates: self.spec.templates.clone(),
            bodies,
            container,
            contacts,
            stats,
            scene: self.cfg.clone(),
        }
    }
}

fn with_pool<T: Send>(threads: Option<usize>, f: impl FnOnce(usize) -> T + Send) -> Result<T> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            return Err(Error::input(
                "--threads",
                "0 threads",
                "give --threads 1 or more",
            ));
        }
        b = b.num_threads(t);
    }
    let pool = b
        .build()
        .map_err(|e| Error::Internal(format!("thread pool: {e}")))?;
    let n = pool.current_num_threads();
    Ok(pool.install(|| f(n)))
}

/// Runs a scene from the start to the finished packing.
pub fn run_scene(cfg: &SceneConfig, spec: &BodySpec, mut opts: RunOptions) -> Result<Packing> {
    let mut run = SceneRun::new(cfg, spec, opts.seed, opts.fidelity)?;
    let threads = opts.threads;
    with_pool(threads, move |n| {
        run.run(&mut opts, None)?;
        Ok(run.packing(n))
    })?
}

/// Resumes a checkpointed run to the finished packing.
pub fn resume_scene(path: &Path, mut opts: RunOptions) -> Result<Packing> {
    let ck = checkpoint::read(path)?;
    let mut run = SceneRun::from_checkpoint(ck)?;
    let threads = opts.threads;
    with_pool(threads, move |n| {
        run.run(&mut opts, None)?;
        Ok(run.packing(n))
    })?
}

/// Runs `f` inside a pool of `threads` workers (for callers that drive a [`SceneRun`]).
pub fn in_pool<T: Send>(threads: Option<usize>, f: impl FnOnce(usize) -> T + Send) -> Result<T> {
    with_pool(threads, f)
}
