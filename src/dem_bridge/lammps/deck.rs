//! The LAMMPS input deck of a scene: a data file of glued-sphere bodies, the input script that
//! replays the scene's schedule, and a manifest that lets [`super::import`] rebuild aggfab's
//! bodies from LAMMPS's dumps.
//!
//! Files written into the deck directory:
//! - `in.aggfab`: the input script (SI units; `atom_style hybrid sphere bond` for per-atom
//!   molecule ids; `fix rigid/small molecule` for bodies of several spheres, `fix nve/sphere`
//!   for single spheres; `pair_style gran/hooke/history ... limit_damping`; `fix wall/gran
//!   granular` floor and `zcylinder`; the piston as `fix wall/gran/region` on a moving plane);
//! - `data.aggfab`: the bodies present at the start (the pour's first batch, or the compression
//!   lattice); `batches/batch_NNNN.data`: each later pour batch, read with `read_data ... add
//!   append` at its step;
//! - `aggfab-deck.json`: the scene, templates, glued layouts, the schedule and the mapping;
//! - after the run (written by LAMMPS): `final_atoms.dump`, `final_pairs.dump`,
//!   `final_scene.txt`, `log.lammps`.
//!
//! **The contact law** (SPEC §4, [`crate::dem::law`]) maps onto `gran/hooke/history`
//! (`F = Kn δ − m_eff γn vn`, `Ft = −(Kt ξ + m_eff γt vt)` capped at `μ |Fn|`, `m_eff` the
//! reduced mass of the two *bodies*, which LAMMPS takes from `fix rigid/small`):
//! `Kn = kn/2`, `Kt = kt/2` (SPEC's pair springs are two particle springs in series);
//! `γn = ηn·sqrt(2 kn / m_ij)` and `γt = ηt·sqrt(2 kt / m_ij)` (LAMMPS's damping is mass-
//! normalised; SPEC's is `ηn·sqrt(2 m_ij kn)`), evaluated for the reference pair of two bodies of
//! the mean mass (`m_ij = m/2`) and for walls with `m_ij = m`; `limit_damping` keeps the normal
//! force from pulling, as aggfab's `max(0, …)` does. Exact for a monodisperse scene; with
//! polydispersity `p` the damping ratio of a pair of scales `s1, s2` is
//! `ηn·sqrt(m_ij/m_ref)` ([`LammpsContact::eta_n_range`]). Differences that remain: a capsule
//! pair touching along a line is one contact in aggfab and up to `k` sphere contacts in LAMMPS
//! (stiffer by up to `k`); LAMMPS caps the tangential force with the total normal force, SPEC
//! with its elastic part.

use super::glued::{GluedTemplate, MassFit};
use super::plan::{Protocol, ScenePlan, plan_scene};
use crate::dem::scene::BodySpec;
use crate::dem::{BodyTemplate, ContactLaw, Fidelity, SceneConfig, Vec3};
use crate::dem_bridge::sintered::SinteredShape;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Format version of `aggfab-deck.json`.
pub const MANIFEST_VERSION: u32 = 1;
pub const MANIFEST_FILE: &str = "aggfab-deck.json";
pub const INPUT_FILE: &str = "in.aggfab";
pub const DATA_FILE: &str = "data.aggfab";
pub const ATOMS_DUMP: &str = "final_atoms.dump";
pub const PAIRS_DUMP: &str = "final_pairs.dump";
pub const SCENE_FILE: &str = "final_scene.txt";
pub const LOG_FILE: &str = "log.lammps";

/// Largest groove between neighbouring spheres that `auto` accepts, in capsule diameters.
pub const AUTO_GROOVE_DP: f64 = 0.05;

/// Atom types: spheres of multi-sphere (rigid) bodies, and single-sphere bodies.
pub const TYPE_CLUMP: u32 = 1;
pub const TYPE_LONE: u32 = 2;

/// How many spheres per capsule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SpheresPerCapsule {
    /// Per template, the fewest with grooves between neighbouring spheres no deeper than
    /// [`AUTO_GROOVE_DP`] (spacing ≤ 0.87 r).
    Auto,
    Fixed(usize),
}

impl std::str::FromStr for SpheresPerCapsule {
    type Err = Error;
    /// As `--lammps-spheres` gives it ([`SpheresPerCapsule::parse_option`]).
    fn from_str(s: &str) -> Result<Self> {
        Self::parse_option(s, "--lammps-spheres")
    }
}

impl SpheresPerCapsule {
    /// `auto` or a count from 2 to 1000, as the command-line option `option` gives it (the
    /// error names that option).
    pub fn parse_option(s: &str, option: &str) -> Result<Self> {
        if s == "auto" {
            return Ok(SpheresPerCapsule::Auto);
        }
        let bad = || {
            Error::input(
                option,
                format!("'{s}' is not a number of spheres per capsule"),
                "give auto or a whole number from 2 to 1000",
            )
        };
        let k: usize = s.parse().map_err(|_| bad())?;
        if !(super::glued::MIN_SPHERES_PER_CAPSULE..=super::glued::MAX_SPHERES_PER_CAPSULE)
            .contains(&k)
        {
            return Err(bad());
        }
        Ok(SpheresPerCapsule::Fixed(k))
    }

    /// `k` for a template.
    pub fn for_template(self, t: &BodyTemplate) -> usize {
        match self {
            SpheresPerCapsule::Fixed(k) => k,
            SpheresPerCapsule::Auto => {
                // Groove depth (r − sqrt(r² − s²/4)) ≤ g·2r  ⇔  s ≤ 2r·sqrt(1 − (1 − 2g)²).
                let f = 2.0 * (1.0 - (1.0 - 2.0 * AUTO_GROOVE_DP).powi(2)).sqrt();
                t.capsules
                    .iter()
                    .map(|c| {
                        let len = (c.b_m - c.a_m).norm();
                        ((len / (f * c.radius_m)).ceil() as usize + 1)
                            .max(super::glued::MIN_SPHERES_PER_CAPSULE)
                    })
                    .max()
                    .unwrap_or(super::glued::MIN_SPHERES_PER_CAPSULE)
                    .min(super::glued::MAX_SPHERES_PER_CAPSULE)
            }
        }
    }
}

/// SPEC §4's contact law in `gran/hooke/history` terms. SI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LammpsContact {
    pub kn_n_per_m: f64,
    pub kt_n_per_m: f64,
    /// Mass-normalised normal and tangential damping, 1/s (particle pairs).
    pub gamma_n_per_s: f64,
    pub gamma_t_per_s: f64,
    pub mu: f64,
    pub wall_gamma_n_per_s: f64,
    pub wall_gamma_t_per_s: f64,
    pub mu_wall: f64,
    /// The body mass the damping is set for, kg (mean over the scene's templates).
    pub reference_body_mass_kg: f64,
    /// Damping ratio ηn that LAMMPS's constant γn gives to the lightest and heaviest pairs of
    /// the scene (equal to SPEC's ηn when monodisperse).
    pub eta_n_range: [f64; 2],
    /// The SPEC law it came from.
    pub law: ContactLaw,
}

impl LammpsContact {
    /// The mapping for `law` with bodies of mean mass `m_ref_kg` and size scales in
    /// `[1 − p, 1 + p]`.
    pub fn from_law(law: &ContactLaw, m_ref_kg: f64, polydispersity: f64) -> LammpsContact {
        let mij = 0.5 * m_ref_kg;
        let lo = (1.0 - polydispersity).powf(1.5);
        let hi = (1.0 + polydispersity).powf(1.5);
        LammpsContact {
            kn_n_per_m: 0.5 * law.kn_n_per_m,
            kt_n_per_m: 0.5 * law.kt_n_per_m,
            gamma_n_per_s: law.eta_n * (2.0 * law.kn_n_per_m / mij).sqrt(),
            gamma_t_per_s: law.eta_t * (2.0 * law.kt_n_per_m / mij).sqrt(),
            mu: law.mu,
            wall_gamma_n_per_s: law.eta_n * (2.0 * law.kn_n_per_m / m_ref_kg).sqrt(),
            wall_gamma_t_per_s: law.eta_t * (2.0 * law.kt_n_per_m / m_ref_kg).sqrt(),
            mu_wall: law.mu_wall,
            reference_body_mass_kg: m_ref_kg,
            eta_n_range: [law.eta_n * lo, law.eta_n * hi],
            law: *law,
        }
    }

    /// Damping ratio this mapping gives a pair of reduced mass `m_ij_kg` (SPEC's ηn when
    /// `m_ij` is the reference pair's).
    pub fn eta_n_for(&self, m_ij_kg: f64) -> f64 {
        self.gamma_n_per_s * (m_ij_kg / (2.0 * self.law.kn_n_per_m)).sqrt()
    }
}

/// One body of the deck: its molecule id and atom ids.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeckBody {
    pub template: u32,
    pub scale: f64,
    /// LAMMPS molecule id (= body index + 1).
    pub mol: u64,
    /// First atom id; the body's atoms are `first_atom .. first_atom + atoms`.
    pub first_atom: u64,
    pub atoms: u32,
}

/// Everything the importer needs, as `aggfab-deck.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Deck {
    pub version: u32,
    pub body_name: String,
    /// Ψ of the capsule body (for the permeability estimate of the analysis).
    pub sphericity: f64,
    pub body_volume_mm3: f64,
    pub sintered: Option<SinteredShape>,
    pub fidelity: Fidelity,
    pub scene: SceneConfig,
    pub templates: Vec<BodyTemplate>,
    pub glued: Vec<GluedTemplate>,
    pub plan: ScenePlan,
    pub bodies: Vec<DeckBody>,
    pub contact: LammpsContact,
    pub atoms: u64,
    pub skin_m: f64,
    /// `comm_modify cutoff`: reaches across a whole body plus the pair cutoff and skin, m.
    pub comm_cutoff_m: f64,
    /// Simulation box [lo, hi] per axis, m.
    pub box_m: [[f64; 2]; 3],
    pub warnings: Vec<String>,
}

/// What to put into a deck besides the scene.
#[derive(Clone, Debug)]
pub struct DeckRequest {
    pub body_name: String,
    pub sphericity: f64,
    pub body_volume_mm3: f64,
    pub sintered: Option<SinteredShape>,
    pub fidelity: Fidelity,
    pub spheres: SpheresPerCapsule,
    pub seed: u64,
}

/// The step of glued bodies of up to `k_max` spheres per capsule: the scene's step `ts`, cut to
/// keep a line contact of `k_max` springs in parallel within the integrator's stability limit
/// (see [`build_deck`]).
pub fn glued_time_step_s(cfg: &SceneConfig, ts: &crate::dem::scene::TimeStep, k_max: usize) -> f64 {
    let dt_line =
        ts.tcol_s * (2.0 / k_max.max(2) as f64).sqrt() * cfg.time.integrator.stable_tcol_fraction();
    ts.dt_s.min(dt_line)
}

/// Builds the deck of `cfg` with `spec`'s bodies.
pub fn build_deck(cfg: &SceneConfig, spec: &BodySpec, req: &DeckRequest) -> Result<Deck> {
    let glued: Vec<GluedTemplate> = spec
        .templates
        .iter()
        .enumerate()
        .map(|(i, t)| GluedTemplate::build(i as u32, t, req.spheres.for_template(t)))
        .collect::<Result<_>>()?;
    // A capsule lying on the floor or along a neighbour touches it with all its k spheres at
    // once: k springs in parallel where aggfab has at most two (its cap contacts), so that
    // contact's collision time is tcol·sqrt(2/k). The deck keeps dt within aggfab's own
    // stability limit (tcol × the integrator's fraction) for that contact too; without this,
    // k = 16 at the fast preset's tcol/10 launches bodies out of the box.
    let ts = crate::dem::scene::time_step(cfg, spec)?;
    let k_max = glued
        .iter()
        .map(|g| g.spheres_per_capsule)
        .max()
        .unwrap_or(2);
    let dt = glued_time_step_s(cfg, &ts, k_max);
    let plan = plan_scene(cfg, spec, req.seed, Some(dt))?;
    let poly = cfg.particles.polydispersity;
    let wsum: f64 = spec.weights.iter().sum();
    let m_ref = spec
        .templates
        .iter()
        .zip(&spec.weights)
        .map(|(t, w)| t.mass_kg * w / wsum)
        .sum::<f64>()
        // E[s³] for s uniform in [1 − p, 1 + p].
        * (1.0 + poly * poly);
    let contact = LammpsContact::from_law(&cfg.law(), m_ref, poly);
    let clump = |t: u32| glued[t as usize].spheres.len() > 1;
    let first = plan.batches[0];
    if plan.bodies.iter().any(|b| clump(b.template))
        && !plan.bodies[first.first..first.first + first.count]
            .iter()
            .any(|b| clump(b.template))
    {
        return Err(Error::input(
            "bodies",
            "the first batch has only single-sphere bodies but later ones have clusters",
            "give the cluster templates a larger weight, or deck spheres and clusters separately",
        ));
    }
    let mut bodies = Vec::with_capacity(plan.bodies.len());
    let mut next_atom = 1u64;
    for (i, b) in plan.bodies.iter().enumerate() {
        let n = glued[b.template as usize].spheres.len() as u32;
        bodies.push(DeckBody {
            template: b.template,
            scale: b.scale,
            mol: i as u64 + 1,
            first_atom: next_atom,
            atoms: n,
        });
        next_atom += n as u64;
    }
    let smax = 1.0 + poly;
    let r_max = glued
        .iter()
        .flat_map(|g| g.spheres.iter().map(|s| s.radius_m))
        .fold(0.0, f64::max)
        * smax;
    let extent = glued.iter().map(|g| g.extent_m()).fold(0.0, f64::max) * smax;
    let dp_min = spec
        .templates
        .iter()
        .map(|t| t.dp_min_m)
        .fold(f64::INFINITY, f64::min)
        * (1.0 - poly);
    let skin = cfg.time.skin_per_dp * dp_min;
    // rigid/small: a body's atoms lie within twice its extent of the atom that owns it.
    let comm_cutoff = 2.0 * extent + 2.0 * r_max + skin;
    let rc = plan.container_radius_m;
    let margin = 2.0 * r_max + skin;
    // A staged lattice's held layers are not in the box at the start: the script widens it
    // to each as it releases it (a box as tall as the whole lattice, metres for slender
    // bodies, would hold millions of empty neighbour bins).
    let present = match &plan.protocol {
        Protocol::Compress {
            release: Some(_), ..
        } => plan.batches[0].count,
        _ => plan.bodies.len(),
    };
    let z_top_plan = plan.bodies[..present]
        .iter()
        .map(|b| b.position_m.z)
        .fold(0.0, f64::max)
        + extent;
    let z_hi = z_top_plan.max(cfg.container.height_mm.unwrap_or(0.0) * 1e-3) + 2.0 * extent;
    let box_m = [
        [-rc - margin, rc + margin],
        [-rc - margin, rc + margin],
        [-margin, z_hi],
    ];
    let mut warnings = Vec::new();
    if dt < ts.dt_s {
        warnings.push(format!(
            "dt {:.3e} s where aggfab runs {:.3e} s: {k_max} spheres along a capsule touch a wall or a parallel neighbour as {k_max} springs in parallel, and dt stays within tcol·sqrt(2/k)·{:.2} for them",
            dt,
            ts.dt_s,
            cfg.time.integrator.stable_tcol_fraction()
        ));
    }
    for g in &glued {
        if g.fit != MassFit::MassComInertia {
            warnings.push(format!(
                "template {}: the sphere masses reproduce the union's {} only; rigid/small's inertia is off by {:.1} %",
                g.template,
                match g.fit {
                    MassFit::MassCom => "mass and centre of mass",
                    _ => "mass",
                },
                100.0 * g.inertia_rel_error
            ));
        }
    }
    if poly > 0.0 {
        warnings.push(format!(
            "polydispersity {poly}: LAMMPS's mass-normalised damping gives pairs damping ratios from {:.3} to {:.3} where SPEC has {:.3} for all",
            contact.eta_n_range[0], contact.eta_n_range[1], cfg.law().eta_n
        ));
    }
    Ok(Deck {
        version: MANIFEST_VERSION,
        body_name: req.body_name.clone(),
        sphericity: req.sphericity,
        body_volume_mm3: req.body_volume_mm3,
        sintered: req.sintered.clone(),
        fidelity: req.fidelity,
        scene: cfg.clone(),
        templates: spec.templates.clone(),
        glued,
        plan,
        bodies,
        contact,
        atoms: next_atom - 1,
        skin_m: skin,
        comm_cutoff_m: comm_cutoff,
        box_m,
        warnings,
    })
}

/// World positions, radii and masses of body `i`'s spheres at its insertion.
pub fn body_spheres(deck: &Deck, i: usize) -> Vec<(Vec3, f64, f64)> {
    let ins = &deck.plan.bodies[i];
    let g = &deck.glued[ins.template as usize];
    let r = ins.orientation.matrix();
    let s = ins.scale;
    g.spheres
        .iter()
        .map(|sp| {
            let p = ins.position_m + r * (sp.centre_m * s);
            (p, sp.radius_m * s, sp.mass_kg * s * s * s)
        })
        .collect()
}

pub(super) fn atom_type(deck: &Deck, template: u32) -> u32 {
    if deck.glued[template as usize].spheres.len() > 1 {
        TYPE_CLUMP
    } else {
        TYPE_LONE
    }
}

/// The data file holding bodies `first .. first + count` (atom and molecule ids from 1: a later
/// batch is read with `add append`, which offsets both by what is already there).
pub fn data_file(deck: &Deck, first: usize, count: usize, title: &str) -> String {
    let atoms: u64 = deck.bodies[first..first + count]
        .iter()
        .map(|b| b.atoms as u64)
        .sum();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "LAMMPS data file written by aggfab: {title} (atoms: id type x y z diameter density molecule)\n"
    );
    let _ = writeln!(s, "{atoms} atoms\n2 atom types\n");
    for (k, ax) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(
            s,
            "{:e} {:e} {ax}lo {ax}hi",
            deck.box_m[k][0], deck.box_m[k][1]
        );
    }
    let _ = writeln!(
        s,
        // LAMMPS reads exactly `atoms` lines after the blank one: no comment line in between
        // (the columns are named in the title line).
        "\nAtoms # hybrid\n"
    );
    let mut id = 0u64;
    let mut vel = String::new();
    for (m, i) in (first..first + count).enumerate() {
        let ins = &deck.plan.bodies[i];
        let ty = atom_type(deck, ins.template);
        let v = ins.velocity_m_per_s;
        for (p, r, mass) in body_spheres(deck, i) {
            id += 1;
            let density = mass / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
            let _ = writeln!(
                s,
                "{id} {ty} {:e} {:e} {:e} {:e} {:e} {}",
                p.x,
                p.y,
                p.z,
                2.0 * r,
                density,
                m + 1
            );
            let _ = writeln!(vel, "{id} {:e} {:e} {:e} 0 0 0", v.x, v.y, v.z);
        }
    }
    let _ = write!(s, "\nVelocities\n\n{vel}");
    s
}

pub(super) fn batch_file(b: usize) -> String {
    format!("batches/batch_{b:04}.data")
}

/// Writes the deck into `dir` (created if missing; existing deck files are replaced, inputs
/// never). Returns the files written.
pub fn write_deck(dir: &Path, deck: &Deck, inputs: &[&Path]) -> Result<Vec<PathBuf>> {
    let batches_dir = dir.join("batches");
    std::fs::create_dir_all(&batches_dir).map_err(|e| {
        Error::input(
            dir.display().to_string(),
            format!("cannot create the deck directory ({e})"),
            "choose a writable --lammps-deck directory",
        )
    })?;
    // Batch files of an earlier, longer deck would sit there unused and mislead.
    if let Ok(entries) = std::fs::read_dir(&batches_dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("batch_") && name.ends_with(".data") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let mut out = Vec::new();
    let plan = &deck.plan;
    let b0 = plan.batches[0];
    let p = dir.join(DATA_FILE);
    let text = data_file(
        deck,
        b0.first,
        b0.count,
        &format!("{} bodies at t = 0", b0.count),
    );
    crate::output::write_bytes_atomic(&p, inputs, text.as_bytes())?;
    out.push(p);
    for (bi, b) in plan.batches.iter().enumerate().skip(1) {
        let p = dir.join(batch_file(bi));
        let text = data_file(
            deck,
            b.first,
            b.count,
            &format!(
                "batch {} ({} bodies) at t = {:.6} s",
                bi + 1,
                b.count,
                b.time_s
            ),
        );
        crate::output::write_bytes_atomic(&p, inputs, text.as_bytes())?;
        out.push(p);
    }
    if let Protocol::Compress {
        release: Some(r), ..
    } = &plan.protocol
    {
        for (k, l) in r.layers.iter().enumerate() {
            let p = dir.join(batch_file(k + 1));
            let text = data_file(
                deck,
                l.first,
                l.count,
                &format!(
                    "lattice layer held back ({} bodies at their sites; the script lowers them)",
                    l.count
                ),
            );
            crate::output::write_bytes_atomic(&p, inputs, text.as_bytes())?;
            out.push(p);
        }
    }
    let p = dir.join(INPUT_FILE);
    crate::output::write_bytes_atomic(&p, inputs, super::script::input_script(deck).as_bytes())?;
    out.push(p);
    let p = dir.join(MANIFEST_FILE);
    let json = serde_json::to_vec_pretty(deck)
        .map_err(|e| Error::Internal(format!("encoding the deck manifest: {e}")))?;
    crate::output::write_bytes_atomic(&p, inputs, &json)?;
    out.push(p);
    // Results of an earlier run of another deck would be read back as this one's.
    for stale in [ATOMS_DUMP, PAIRS_DUMP, SCENE_FILE] {
        let p = dir.join(stale);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, "remove the stale result", e))?;
        }
    }
    Ok(out)
}
