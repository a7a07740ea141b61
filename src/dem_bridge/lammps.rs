//! The route to packings beyond one machine: an aggfab scene as a LAMMPS input deck of
//! glued-sphere rigid bodies (`fix rigid/small`, `pair_style gran/hooke/history`, runnable under
//! MPI), and the importer that reads LAMMPS's final state back into a [`crate::dem::Packing`] so
//! that [`super::analysis::analyse`] and [`super::verdict::judge`] run on it unchanged.
//!
//! - [`glued`]: capsules → `k` spheres per capsule; per-sphere masses that carry the union's
//!   mass, centre of mass and inertia; the shape error of the approximation ([`glued::departure`]);
//! - [`plan`]: the scene's schedule (who enters when, where, how fast) without running it;
//! - [`deck`]: the contact-law mapping, the data files, the input script, the manifest;
//! - [`import`]: dumps → bodies (rigid fit of each molecule, rebuilt as capsules) and contacts.
//!
//! Method notes, the departure table and the validation against aggfab's DEM are in
//! `docs/lammps.md`.

mod contacts;
pub mod deck;
mod dumps;
pub mod glued;
pub mod import;
pub mod plan;
mod pose;
pub mod script;

pub use deck::{Deck, DeckRequest, LammpsContact, SpheresPerCapsule, build_deck, write_deck};
pub use glued::{Departure, GluedTemplate, MassFit, departure};
pub use import::{ImportReport, Imported, import};
pub use plan::{ScenePlan, plan_scene};

use super::validate::{BridgePreset, PreparedScene, Validation};
use super::verdict::{StrengthOptions, StrengthProfile, judge};
use crate::dem::scene::BodySpec;
use crate::error::{Error, Result};
use std::path::Path;

/// The deck of a prepared validation scene ([`super::validate::prepare`]).
pub fn deck_of(
    p: &PreparedScene,
    fidelity: crate::dem::Fidelity,
    spheres: SpheresPerCapsule,
    seed: u64,
) -> Result<Deck> {
    let spec = BodySpec::single(p.template.clone(), p.count);
    build_deck(
        &p.cfg,
        &spec,
        &DeckRequest {
            body_name: p.body_name.clone(),
            sphericity: p.metrics.sphericity,
            body_volume_mm3: p.metrics.volume_mm3,
            sintered: p.sintered.clone(),
            fidelity,
            spheres,
            seed,
        },
    )
}

/// Reads a LAMMPS run of a deck from `dir` and judges it as [`super::validate::validate`]
/// judges aggfab's own packings.
pub fn validate_from_lammps(
    dir: &Path,
    design_load_kpa: f64,
    strength: &StrengthProfile,
    powder_bed: bool,
    opts: &StrengthOptions,
) -> Result<(Validation, ImportReport)> {
    strength.validate("material profile")?;
    let imported = import(dir)?;
    let deck = &imported.deck;
    let rho = deck.templates[0].density_kg_per_m3;
    if (rho - strength.sintered_density_kg_per_m3).abs() > 1e-9 * rho {
        return Err(Error::input(
            "--material",
            format!(
                "the deck in {} was written for a sintered density of {rho} kg/m³, the material gives {}",
                dir.display(),
                strength.sintered_density_kg_per_m3
            ),
            "pass the --material the deck was written with",
        ));
    }
    let analysis = super::analysis::analyse(&imported.packing, deck.sphericity);
    let (verdict, detail) = judge(
        &imported.packing,
        &analysis,
        design_load_kpa,
        strength,
        powder_bed,
        opts,
    )?;
    Ok((
        Validation {
            body_name: deck.body_name.clone(),
            sintered: deck.sintered.clone(),
            sphericity: deck.sphericity,
            body_volume_mm3: deck.body_volume_mm3,
            preset: BridgePreset::of(deck.fidelity),
            count: deck.bodies.len(),
            load_model: super::validate::LoadModel::Linear,
            analysis,
            verdict,
            packing: imported.packing,
            detail,
        },
        imported.report,
    ))
}

/// Turns a prepared scene's body into the deck's glued spheres ([`glued::glued_body_template`],
/// `spheres` per capsule) and its step into the deck's ([`deck::glued_time_step_s`]); returns
/// the capsule body it replaced and k.
pub fn glue_prepared(
    p: &mut PreparedScene,
    spheres: SpheresPerCapsule,
) -> Result<(crate::dem::BodyTemplate, usize)> {
    let capsule_body = p.template.clone();
    let k = spheres.for_template(&capsule_body);
    let ts = crate::dem::scene::time_step(&p.cfg, &BodySpec::single(capsule_body.clone(), 1))?;
    p.cfg.time.dt_s = Some(deck::glued_time_step_s(&p.cfg, &ts, k));
    p.template = glued::glued_body_template(&capsule_body, k)?;
    Ok((capsule_body, k))
}

/// [`super::validate::validate`] with aggfab's DEM running the deck's bodies: each body is its
/// glued spheres ([`glued::glued_body_template`], `spheres` per capsule, the union's mass
/// properties) at the deck's step ([`deck::glued_time_step_s`]); the packing is then redrawn
/// as the capsule bodies in their final poses, as [`import`] rebuilds a LAMMPS run, and
/// judged as usual. With the profile's `[contact] merge = false` every sphere contact has its
/// own spring, as in LAMMPS: what is left between this and the LAMMPS run is the engine
/// (integrator, rigid-body update, insertion replay); between this and the capsule run, the
/// body model (docs/lammps.md, "Where the porosity bias comes from"). Returns k as well.
pub fn validate_glued(
    req: &super::validate::ValidateRequest,
    spheres: SpheresPerCapsule,
    progress: Option<&mut (dyn FnMut(&crate::dem::scene::Progress) + Send)>,
) -> Result<(Validation, usize)> {
    let mut p = super::validate::prepare(req)?;
    let (capsule_body, k) = glue_prepared(&mut p, spheres)?;
    let mut packed = super::validate::pack_prepared(req, p, progress)?;
    packed.packing = packed.packing.redrawn(vec![capsule_body]);
    packed.packing.stats.warnings.push(format!(
        "a diagnostic run: the bodies were {k} glued spheres per capsule (the LAMMPS deck's bodies){}; the porosity is of the capsule bodies in their final poses, but the contacts, k and the verdict are those of the sphere contacts: judge a design on a run without --glued-spheres",
        if packed.packing.scene.contact.merge {
            ", their sphere contacts merged"
        } else {
            ", every sphere contact its own spring ([contact] merge = false)"
        }
    ));
    Ok((super::validate::judge_packed(req, packed)?, k))
}
