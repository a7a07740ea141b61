//! The profile file's flat layout (`[contact] eta_n` or `restitution`, `[container]
//! diameter_mm` or `diameter_particle_lengths`, `[pour]` or `[compress]`) and the reading: a
//! user profile merged key by key over the embedded one of its kind, read strictly, then turned
//! into the typed [`SceneConfig`]. [`RawSceneConfig`] is also the serialized form (JSON records,
//! checkpoints).

use super::*;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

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
    #[serde(default = "yes")]
    merge: bool,
}

fn yes() -> bool {
    true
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
    #[serde(default)]
    sleep: Option<SleepSection>,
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
                merge: c.contact.merge,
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
            sleep: Some(c.sleep),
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
                merge: r.contact.merge,
            },
            container: ContainerSection {
                diameter,
                height_mm: r.container.height_mm,
            },
            time: r.time,
            protocol,
            load: r.load,
            sleep: r.sleep.unwrap_or_default(),
            output: r.output,
        };
        cfg.validate(origin)?;
        Ok(cfg)
    }
}
