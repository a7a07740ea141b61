//! Cheap guard of the porosity curve of docs/dem_bridge.md (issue 5): poured tetrapods of the
//! study's 733 mm³ pack looser as the arms grow (sphericity falls). The full curve is made by
//! `scripts/dem_bridge_curves.sh`; this test pours 120 bodies into a narrower, lower scene so
//! that it runs in seconds (`cargo test --release`).

use aggfab::dem::{Fidelity, SceneKind};
use aggfab::dem_bridge::sintered::AnisotropicScale;
use aggfab::dem_bridge::strength::StrengthModel;
use aggfab::dem_bridge::validate::{BodySource, LoadModel, ValidateRequest, pack};
use aggfab::dem_bridge::verdict::{StrengthOptions, study_strength};
use aggfab::geometry::{Resolution, ShapeKind, ShapeRequest, resolve};
use std::path::Path;

/// A pour over the SPEC defaults: an 80 mm cylinder (wide enough for the AR 5 tetrapod's
/// 17 mm bounding radius) and insertion at 250 mm, so the bodies land sooner.
const SMALL_POUR: &str = "[scene]\nkind = \"pour\"\n[container]\ndiameter_mm = 80.0\nheight_mm = 400.0\n[pour]\ninsertion_height_mm = 250.0\n";

/// Bodies per pour: about four layers of the near-spheres.
const BODIES: usize = 120;

/// Whole-bed porosity and sphericity of a `fast` pour of tetrapods of 733 mm³ at `ar`.
fn pour_porosity(profile: &Path, ar: f64, seed: u64) -> (f64, f64) {
    let shape = resolve(
        ShapeKind::Tetrapod,
        &ShapeRequest {
            ar: Some(ar),
            dp_mm: None,
            volume_mm3: Some(733.0),
            sphericity: None,
            edge_mm: None,
        },
        None,
        Resolution::Standard,
    )
    .unwrap();
    let scale = AnisotropicScale::from_shrinkage_pct(0.0, 0.0, shape.pd).unwrap();
    let req = ValidateRequest {
        body: BodySource::Shape { shape, scale },
        scene: SceneKind::Pour,
        profile: Some(profile.to_path_buf()),
        count: Some(BODIES),
        fidelity: Fidelity::Fast,
        threads: Some(1),
        seed,
        load_model: LoadModel::Linear,
        design_load_kpa: 700.0,
        strength: study_strength(),
        powder_bed: false,
        resolution: Resolution::Standard,
        strength_options: StrengthOptions::of(StrengthModel::Fast),
        checkpoint: None,
        checkpoint_every_s: 60.0,
    };
    let p = pack(&req, None).unwrap();
    assert_eq!(p.packing.stats.bodies, BODIES);
    (p.packing.stats.porosity, p.sphericity)
}

#[test]
fn long_armed_tetrapods_pour_looser_than_near_spheres() {
    // Measured with this set-up (seeds 1, 2): AR 1.1 (Ψ 0.99) ε 0.535, 0.610; AR 5 (Ψ 0.51)
    // ε 0.800, 0.793. The full-size fast pours of the sweep give 0.433 and 0.757 (whole bed,
    // docs/dem_bridge.md). A margin of 0.10 leaves room for the seed-to-seed scatter of such
    // a small, wall-dominated bed (±0.04) while still failing if the trend is lost.
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("small_pour.toml");
    std::fs::write(&profile, SMALL_POUR).unwrap();
    let ((eps_round, psi_round), (eps_long, psi_long)) = std::thread::scope(|s| {
        let round = s.spawn(|| pour_porosity(&profile, 1.1, 1));
        let long = s.spawn(|| pour_porosity(&profile, 5.0, 1));
        (round.join().unwrap(), long.join().unwrap())
    });
    assert!(
        psi_round > 0.95 && psi_long < 0.55,
        "Ψ {psi_round}, {psi_long}"
    );
    // The near-spheres' whole bed: the bulk of spheres at D/d = 7.1 is 0.41 + 0.35·e^{−0.39·7.1}
    // = 0.43 (de Klerk, AIChE J. 49 (2003) 2022); this bed is only ~3 layers deep, and its
    // rough top layer adds up to half a layer of voids (≈ +0.2 at 3 layers): 0.43–0.65.
    assert!(
        (0.43..0.65).contains(&eps_round),
        "near-spheres: ε {eps_round}"
    );
    assert!(
        eps_long > eps_round + 0.10,
        "AR 5 ε {eps_long} should exceed AR 1.1 ε {eps_round} by 0.10"
    );
}
