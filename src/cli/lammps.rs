//! `aggfab validate --lammps-deck DIR`: the validation's scene as a LAMMPS deck, written and
//! described, not run (the read-back, `--from-lammps`, prints through `validate`'s report).

use super::validate::ValidateArgs;
use aggfab::Result;
use aggfab::dem_bridge::lammps::{self, SpheresPerCapsule};
use aggfab::dem_bridge::validate::{ValidateRequest, prepare};
use aggfab::geometry::Capsule;
use serde::Serialize;
use std::path::Path;

/// The JSON `--lammps-deck ... --json` prints.
#[derive(Serialize)]
struct DeckSummary {
    deck_dir: String,
    files: Vec<String>,
    scene: &'static str,
    bodies: usize,
    atoms: u64,
    spheres_per_capsule: Vec<usize>,
    spheres_per_body: Vec<usize>,
    /// Shape error of the glued body against the capsule body (first template).
    departure: lammps::Departure,
    warnings: Vec<String>,
    run: String,
    read_back: String,
}

/// Writes the deck of `req`'s scene into `dir` and says how to run and read it.
pub fn write(dir: &Path, args: &ValidateArgs, req: &ValidateRequest) -> Result<()> {
    let spheres: SpheresPerCapsule = args.lammps_spheres.parse()?;
    let prepared = prepare(req)?;
    let deck = lammps::deck_of(&prepared, req.fidelity, spheres, req.seed)?;
    let inputs: Vec<&Path> = req.profile.iter().map(|p| p.as_path()).collect();
    let files = lammps::write_deck(dir, &deck, &inputs)?;
    // The departure is measured on the body in mm, as the geometry module measures shapes.
    let caps_mm: Vec<Capsule> = prepared
        .template
        .capsules
        .iter()
        .map(|c| Capsule::new(c.a_m * 1e3, c.b_m * 1e3, c.radius_m * 1e3))
        .collect();
    let departure = lammps::departure(&caps_mm, deck.glued[0].spheres_per_capsule, req.resolution)?;
    let run = format!(
        "cd {} && mpirun -np 2 lmp -in {} -log {}",
        dir.display(),
        lammps::deck::INPUT_FILE,
        lammps::deck::LOG_FILE
    );
    let read_back = format!("aggfab validate --from-lammps {} --json", dir.display());
    let summary = DeckSummary {
        deck_dir: dir.display().to_string(),
        files: files.iter().map(|p| p.display().to_string()).collect(),
        scene: deck.plan.kind.name(),
        bodies: deck.bodies.len(),
        atoms: deck.atoms,
        spheres_per_capsule: deck.glued.iter().map(|g| g.spheres_per_capsule).collect(),
        spheres_per_body: deck.glued.iter().map(|g| g.spheres.len()).collect(),
        departure,
        warnings: deck.warnings.clone(),
        run,
        read_back,
    };
    if args.json {
        return super::print_json(&summary);
    }
    let d = &summary.departure;
    outln!(
        "LAMMPS deck of the {} scene: {} {} bodies, {} atoms ({} spheres per capsule, {} per body), {} files in {}",
        summary.scene,
        summary.bodies,
        prepared.body_name,
        summary.atoms,
        d.spheres_per_capsule,
        d.spheres,
        summary.files.len(),
        summary.deck_dir
    );
    outln!(
        "  glued body  volume {:.1} % of the capsule body, Ψ {:.3} vs {:.3} ({:+.3}), grooves {:.3} dp deep",
        100.0 * d.volume_ratio,
        d.glued_sphericity,
        d.capsule_sphericity,
        d.sphericity_change,
        d.groove_depth_dp
    );
    for w in &summary.warnings {
        outln!("  warning     {w}");
    }
    outln!("  run         {}", summary.run);
    outln!("  read back   {}", summary.read_back);
    Ok(())
}
