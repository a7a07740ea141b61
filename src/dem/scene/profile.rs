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

use crate::dem::law::{ContactLaw, ETA_N_MAX, eta_for_restitution_clamped, restitution_clamped};
use crate::dem::sim::Integrator;
use crate::error::{Bounds, Error, Result, require_in};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The embedded SPEC profiles.
pub const POUR_PROFILE: &str = include_str!("../../../profiles/scenes/pour.toml");
pub const COMPRESS_PROFILE: &str = include_str!("../../../profiles/scenes/compress.toml");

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
    pub output: OutputSection,
}

// ---- the file's flat layout -------------------------------------------------------------

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSceneSection {
    kind: SceneKind,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawContact {
    kn_n_per_m: f64,
    kt_n_per_m: f64,
    #[serde(default)]
    eta_n: Option<f64>,
    #[serde(default)]
    restitution: Option<f64>,
    eta_t: f64,
    mu: f64,
    mu_wall: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawContainer {
    #[serde(default)]
    diameter_mm: Option<f64>,
    #[serde(default)]
    diameter_particle_lengths: Option<f64>,
    #[serde(default)]
    height_mm: Option<f64>,
}

/// The profile as the file lays it out.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSceneConfig {
    scene: RawSceneSection,
    particles: ParticlesSection,
    contact: RawContact,
    container: RawContainer,
    time: TimeSection,
    #[serde(default)]
    pour: Option<PourSection>,
    #[serde(default)]
    compress: Option<CompressSection>,
    #[serde(default)]
    load: Option<LoadSection>,
    output: OutputSection,
}

impl From<SceneConfig> for RawSceneConfig {
    fn from(c: SceneConfig) -> RawSceneConfig {
        let (eta_n, restitution) = match c.contact.damping {
            Damping::EtaN(e) => (Some(e), None),
            Damping::Restitution(e) => (None, Some(e)),
        };
        let (diameter_mm, diameter_particle_lengths) = match c.container.diameter {
            ContainerDiameter::Mm(d) => (Some(d), None),
            ContainerDiameter::ParticleLengths(f) => (None, Some(f)),
        };
        let (kind, pour, compress) = match c.protocol {
            Protocol::Pour(p) => (SceneKind::Pour, Some(p), None),
            Protocol::Compress(k) => (SceneKind::Compress, None, Some(k)),
        };
        RawSceneConfig {
            scene: RawSceneSection { kind },
            particles: c.particles,
            contact: RawContact {
                kn_n_per_m: c.contact.kn_n_per_m,
                kt_n_per_m: c.contact.kt_n_per_m,
                eta_n,
                restitution,
                eta_t: c.contact.eta_t,
                mu: c.contact.mu,
                mu_wall: c.contact.mu_wall,
            },
            container: RawContainer {
                diameter_mm,
                diameter_particle_lengths,
                height_mm: c.container.height_mm,
            },
            time: c.time,
            pour,
            compress,
            load: c.load,
            output: c.output,
        }
    }
}

impl TryFrom<RawSceneConfig> for SceneConfig {
    type Error = Error;
    fn try_from(r: RawSceneConfig) -> Result<SceneConfig> {
        SceneConfig::from_raw(r, "scene")
    }
}

// ---- reading ----------------------------------------------------------------------------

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

/// Removes from the embedded table `base` the alternative of every either/or key the user
/// gives (`restitution` replaces `eta_n`, one container diameter replaces the other,
/// `dt_s = "auto"` removes the fixed step).
fn drop_replaced_alternatives(base: &mut toml::Table, user: &mut toml::Table) {
    let alternatives = [
        ("contact", "restitution", "eta_n"),
        ("contact", "eta_n", "restitution"),
        ("container", "diameter_mm", "diameter_particle_lengths"),
        ("container", "diameter_particle_lengths", "diameter_mm"),
    ];
    for (section, given, replaced) in alternatives {
        let gives = |t: &toml::Table| {
            t.get(section)
                .and_then(|s| s.as_table())
                .is_some_and(|s| s.contains_key(given) && !s.contains_key(replaced))
        };
        if gives(user) {
            if let Some(toml::Value::Table(b)) = base.get_mut(section) {
                b.remove(replaced);
            }
        }
    }
    let auto_dt = user
        .get("time")
        .and_then(|t| t.get("dt_s"))
        .is_some_and(|v| v.as_str() == Some("auto"));
    if auto_dt {
        for t in [base, user] {
            if let Some(toml::Value::Table(time)) = t.get_mut("time") {
                time.remove("dt_s");
            }
        }
    }
}

impl SceneConfig {
    /// The embedded SPEC profile of a kind.
    pub fn spec(kind: SceneKind) -> SceneConfig {
        Self::parse(kind.embedded_profile(), "embedded scene profile", None)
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
        let mut user = crate::profile::parse_table(text, origin)?;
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
        let mut table =
            crate::profile::parse_table(kind.embedded_profile(), "embedded scene profile")?;
        drop_replaced_alternatives(&mut table, &mut user);
        merge(&mut table, user);
        // Read through TOML text so that a type error can be traced to its key and section.
        let text = toml::to_string(&table)
            .map_err(|e| Error::Internal(format!("profile re-encoding: {e}")))?;
        let raw: RawSceneConfig = toml::from_str(&text).map_err(|e| {
            let place = e.span().map(|span| key_at(&text, span.start)).unwrap_or_default();
            Error::input(
                format!("{origin}{place}"),
                e.message().to_string(),
                "check the key names, types and units against profiles/scenes/pour.toml or compress.toml",
            )
        })?;
        Self::from_raw(raw, origin)
    }

    /// The typed scene of a file's sections, every value checked (errors name `origin` and
    /// the key).
    fn from_raw(r: RawSceneConfig, origin: &str) -> Result<SceneConfig> {
        let damping = match (r.contact.eta_n, r.contact.restitution) {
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
            (Some(eta), None) => Damping::EtaN(eta),
            (None, Some(e)) => Damping::Restitution(e),
        };
        let diameter = match (
            r.container.diameter_mm,
            r.container.diameter_particle_lengths,
        ) {
            (Some(d), None) => ContainerDiameter::Mm(d),
            (None, Some(f)) => ContainerDiameter::ParticleLengths(f),
            _ => {
                return Err(Error::input(
                    format!("{origin}: [container]"),
                    "give exactly one of diameter_mm and diameter_particle_lengths",
                    "keep one of the two keys",
                ));
            }
        };
        let protocol = match (r.scene.kind, r.pour, r.compress) {
            (SceneKind::Pour, Some(p), None) => Protocol::Pour(p),
            (SceneKind::Compress, None, Some(c)) => Protocol::Compress(c),
            (kind, _, _) => {
                let (own, other) = match kind {
                    SceneKind::Pour => ("pour", "compress"),
                    SceneKind::Compress => ("compress", "pour"),
                };
                return Err(Error::input(
                    format!("{origin}: [{own}]"),
                    format!("a {own} scene needs its [{own}] section and no [{other}]"),
                    format!("give [{own}], or set [scene] kind = \"{other}\""),
                ));
            }
        };
        let cfg = SceneConfig {
            particles: r.particles,
            contact: ContactSection {
                kn_n_per_m: r.contact.kn_n_per_m,
                kt_n_per_m: r.contact.kt_n_per_m,
                damping,
                eta_t: r.contact.eta_t,
                mu: r.contact.mu,
                mu_wall: r.contact.mu_wall,
            },
            container: ContainerSection {
                diameter,
                height_mm: r.container.height_mm,
            },
            time: r.time,
            protocol,
            load: r.load,
            output: r.output,
        };
        cfg.validate(origin)?;
        Ok(cfg)
    }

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

    /// Checks every value; errors name the key and the fix. (The enums already rule out the
    /// either/or mistakes; this checks the ranges, which a caller may have changed.)
    pub fn validate(&self, origin: &str) -> Result<()> {
        use Bounds::*;
        let check = |key: &str, v: f64, b: Bounds, unit: &str| {
            require_in(&format!("{origin}: {key}"), v, b, unit, "").map(|_| ())
        };
        check(
            "[particles] density_kg_per_m3",
            self.particles.density_kg_per_m3,
            Positive,
            "kg/m³",
        )?;
        check(
            "[particles] polydispersity",
            self.particles.polydispersity,
            ClosedOpen(0.0, 0.5),
            "",
        )?;
        if let Some(d) = self.particles.dp_mm {
            check("[particles] dp_mm", d, Positive, "mm")?;
        }
        if let Damping::Restitution(e) = self.contact.damping {
            check("[contact] restitution", e, OpenClosed(0.0, 1.0), "")?;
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
        self.law().validate(origin)?;
        match self.container.diameter {
            ContainerDiameter::Mm(d) => check("[container] diameter_mm", d, Positive, "mm")?,
            ContainerDiameter::ParticleLengths(f) => {
                check("[container] diameter_particle_lengths", f, Positive, "")?
            }
        }
        if let Some(h) = self.container.height_mm {
            check("[container] height_mm", h, Positive, "mm")?;
        }
        let t = &self.time;
        if let Some(dt) = t.dt_s {
            check("[time] dt_s", dt, Positive, "s")?;
        }
        require_in(
            &format!("{origin}: [time] tcol_steps"),
            t.tcol_steps,
            AtLeast(1.0),
            "",
            "SPEC: 20",
        )?;
        check(
            "[time] gravity_m_per_s2",
            t.gravity_m_per_s2,
            NonNegative,
            "m/s²",
        )?;
        check(
            "[time] skin_per_dp",
            t.skin_per_dp,
            OpenClosed(0.0, 2.0),
            "",
        )?;
        check(
            "[output] core_trim_mm",
            self.output.core_trim_mm,
            NonNegative,
            "mm",
        )?;
        check(
            "[output] vtk_frame_interval_s",
            self.output.vtk_frame_interval_s,
            Positive,
            "s",
        )?;
        match &self.protocol {
            Protocol::Pour(p) => {
                check(
                    "[pour] insertion_height_mm",
                    p.insertion_height_mm,
                    Positive,
                    "mm",
                )?;
                check(
                    "[pour] batch_grid",
                    p.batch_grid as f64,
                    Closed(1.0, 100.0),
                    "",
                )?;
                check("[pour] batch_interval_s", p.batch_interval_s, Positive, "s")?;
                check(
                    "[pour] horizontal_speed_max_m_per_s",
                    p.horizontal_speed_max_m_per_s,
                    NonNegative,
                    "m/s",
                )?;
                check("[pour] settle_min_s", p.settle_min_s, NonNegative, "s")?;
                check(
                    "[pour] settle_max_s",
                    p.settle_max_s,
                    AtLeast(p.settle_min_s.max(f64::MIN_POSITIVE)),
                    "s",
                )?;
                check(
                    "[pour] settle_ke_per_body_j",
                    p.settle_ke_per_body_j,
                    NonNegative,
                    "J",
                )?;
                match self.container.height_mm {
                    None => {
                        return Err(Error::input(
                            format!("{origin}: [container] height_mm"),
                            "missing for a pour scene",
                            "give the cylinder height, mm (SPEC: 700)",
                        ));
                    }
                    Some(h) if h <= p.insertion_height_mm => {
                        return Err(Error::input(
                            format!("{origin}: [pour] insertion_height_mm"),
                            format!(
                                "{} mm is not below [container] height_mm = {h} mm",
                                p.insertion_height_mm
                            ),
                            "insert below the top of the cylinder",
                        ));
                    }
                    _ => {}
                }
            }
            Protocol::Compress(c) => {
                check(
                    "[compress] lattice_gap_dp",
                    c.lattice_gap_dp,
                    NonNegative,
                    "dp",
                )?;
                check(
                    "[compress] speed_max_m_per_s",
                    c.speed_max_m_per_s,
                    NonNegative,
                    "m/s",
                )?;
                check(
                    "[compress] settle_time_factor",
                    c.settle_time_factor,
                    NonNegative,
                    "",
                )?;
                check(
                    "[compress] piston_speed_m_per_s",
                    c.piston_speed_m_per_s,
                    Positive,
                    "m/s",
                )?;
                check("[compress] target_force_n", c.target_force_n, Positive, "N")?;
                check("[compress] hold_s", c.hold_s, NonNegative, "s")?;
                check(
                    "[compress] overlap_limit_dp",
                    c.overlap_limit_dp,
                    Positive,
                    "dp",
                )?;
                check(
                    "[compress] rest_unbalanced_force",
                    c.rest_unbalanced_force,
                    OpenClosed(0.0, 1.0),
                    "",
                )?;
                check(
                    "[compress] hold_max_s",
                    c.hold_max_s,
                    AtLeast(c.hold_s),
                    "s",
                )?;
            }
        }
        if let Some(l) = &self.load {
            check("[load] pressure_kpa", l.pressure_kpa, Positive, "kPa")?;
            check(
                "[load] overlap_dp",
                l.overlap_dp,
                OpenClosed(0.0, 0.05),
                "dp",
            )?;
            check(
                "[load] piston_speed_m_per_s",
                l.piston_speed_m_per_s,
                Positive,
                "m/s",
            )?;
            check(
                "[load] rest_unbalanced_force",
                l.rest_unbalanced_force,
                OpenClosed(0.0, 1.0),
                "",
            )?;
            check("[load] hold_max_s", l.hold_max_s, Positive, "s")?;
        }
        Ok(())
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
