//! Every preset runs every study scene (issue 16 §4): the most slender study shape (the star
//! of L/dp 11) and the stiffest (the near-spherical tetrapod AR 1.1: four short capsules, the
//! lightest body per contact) through a compression at `fast`, `standard` and `paper`, on
//! small beds.

use aggfab::dem::BodyTemplate;
use aggfab::dem::scene::{
    BodySpec, Fidelity, Phase, RunOptions, SceneConfig, SceneKind, SceneRun, in_pool, run_scene,
};
use aggfab::geometry::{Resolution, Shape, ShapeKind};

fn template(kind: ShapeKind, ar: f64, dp_mm: f64, density: f64) -> BodyTemplate {
    let s = Shape::build(kind, ar, dp_mm).unwrap();
    BodyTemplate::from_shape(&s, density, Resolution::Standard).unwrap()
}

/// Runs a compression to the end of its settle (the piston's overlaps are the guard's, tested
/// in dem_scenes.rs). Returns (largest overlap / dp, layers released after t = 0, warnings).
fn settle(cfg: &SceneConfig, spec: &BodySpec, f: Fidelity) -> (f64, usize, Vec<String>) {
    let cfg = cfg.with_preset(f);
    in_pool(Some(1), move |_| {
        let mut run = SceneRun::new(&cfg, spec, 1, f).unwrap();
        let mut opts = RunOptions::default();
        while matches!(run.state.phase, Phase::Insert | Phase::Settle) {
            if run.run(&mut opts, Some(5000)).unwrap() {
                break;
            }
        }
        (
            run.sim.max_overlap_dp_run(),
            run.state.release.staged_layers(),
            run.state.warnings.clone(),
        )
    })
    .unwrap()
}

/// A cylinder of 200 mm holds one star of L/dp 11 (reach 33 mm at the largest size) per
/// lattice layer: 12 stars stack SPEC's lattice 0.9 m high. Alumina's density (3950 kg/m³) at
/// SPEC's kn = 1e5 N/m makes the star the softest case of the study per unit mass. The impact
/// allowance is 0.1 dp here (drop 11 mm), a third of the default, so that most layers are
/// staged.
fn narrow(release_impact_overlap_dp: f64) -> SceneConfig {
    let text = format!(
        "[scene]\nkind = \"compress\"\n[particles]\ndensity_kg_per_m3 = 3950.0\n\
         [container]\ndiameter_mm = 200.0\n[compress]\nsettle_time_factor = 0.5\n\
         release_impact_overlap_dp = {release_impact_overlap_dp}\n"
    );
    SceneConfig::parse(&text, "narrow", Some(SceneKind::Compress)).unwrap()
}

#[test]
fn the_slender_star_settles_at_every_preset_without_a_hard_impact() {
    // Before the staged release, `validate --shape star --ar 11 --dp 5 --scene compress` at
    // standard stacked its 2,550 stars 20 m high and blew up at t = 1.27 s (a tip hit at
    // 12.5 m/s, overlap 0.30 dp). With the release, the lattice comes down layer by layer at
    // most the lattice gap above the landed bed.
    let cfg = narrow(0.1);
    let spec = BodySpec::single(template(ShapeKind::Star, 11.0, 5.0, 3950.0), 12);
    for f in [Fidelity::Fast, Fidelity::Standard, Fidelity::Paper] {
        let (overlap, staged, warnings) = settle(&cfg, &spec, f);
        if f == Fidelity::Fast {
            // Screening keeps SPEC's whole lattice (dem::scene::preset); it must still not
            // blow up on this bed (measured 0.237 dp with 24 stars).
            assert_eq!(staged, 0, "fast releases the lattice whole");
            assert!(overlap < 0.3, "fast: largest overlap {overlap:.3} dp");
            continue;
        }
        // Measured: 0.065 (standard), 0.073 (paper) with 24 stars; the SPEC random speeds
        // (±0.25 m/s per component) alone overlap this heavy star ~0.05 dp at SPEC's kn, so
        // 0.05 is out of reach; 0.15 is half the blow-up limit.
        assert!(overlap < 0.15, "{f:?}: largest overlap {overlap:.3} dp");
        assert!(staged >= 8, "{f:?}: only {staged} layers staged");
        assert!(
            warnings.iter().any(|w| w.contains("released in stages")),
            "{f:?}: the staged release is reported: {warnings:?}"
        );
        if f == Fidelity::Standard {
            // The cause, shown: the same lattice released whole (a drop limit above its
            // height) hits the bed far harder (measured 0.221 dp with 24 stars).
            let (whole, staged_whole, _) = settle(&narrow(10.0), &spec, f);
            assert_eq!(staged_whole, 0);
            assert!(
                whole > 1.5 * overlap,
                "whole lattice {whole:.3} dp against staged {overlap:.3} dp"
            );
        }
    }
}

#[test]
fn the_stiff_near_sphere_compresses_to_the_piston_at_every_preset() {
    // The tetrapod AR 1.1 at SPEC's compression parameters in a 10 L cylinder: its short lattice
    // is released whole (SPEC's protocol unchanged), and the piston reaches its force.
    let text = "[scene]\nkind = \"compress\"\n[compress]\nsettle_time_factor = 0.5\ntarget_force_n = 10.0\nhold_max_s = 0.3\n";
    let cfg = SceneConfig::parse(text, "near-sphere", None).unwrap();
    let spec = BodySpec::single(template(ShapeKind::Tetrapod, 1.1, 5.0, 1000.0), 60);
    for f in [Fidelity::Fast, Fidelity::Standard, Fidelity::Paper] {
        let p = run_scene(
            &cfg.with_preset(f),
            &spec,
            RunOptions {
                threads: Some(2),
                fidelity: f,
                ..RunOptions::default()
            },
        )
        .unwrap_or_else(|e| panic!("{f:?}: {e}"));
        let s = &p.stats;
        let force = p.container.piston_force_n.unwrap();
        assert!(
            (force - 10.0).abs() <= 0.02 * 10.0,
            "{f:?}: piston {force} N"
        );
        // SPEC §4: overlaps below 0.05 dp; the piston's guard stops at 0.2 dp.
        assert!(
            s.max_overlap_dp_run < 0.05,
            "{f:?}: overlap {:.3}",
            s.max_overlap_dp_run
        );
        assert!(
            !s.warnings.iter().any(|w| w.contains("released in stages")),
            "{f:?}: {:?}",
            s.warnings
        );
    }
}

#[test]
fn only_fast_takes_the_half_step_velocity_in_its_dashpots() {
    // At fast's tcol/10 the predicted velocity's dashpots pass their stability limit
    // (γ·dt < 1) where many contacts damp a light star: its bed under the piston never came
    // to rest (docs/dem.md, "The dashpot's velocity"). standard and paper keep the
    // second-order prediction, and a profile can choose either.
    use aggfab::dem::sim::DashpotVelocity;
    for kind in ["pour", "compress"] {
        let text = format!("[scene]\nkind = \"{kind}\"\n");
        let cfg = SceneConfig::parse(&text, "p", None).unwrap();
        assert_eq!(cfg.time.dashpot_velocity, DashpotVelocity::Predicted);
        for (f, want) in [
            (Fidelity::Fast, DashpotVelocity::HalfStep),
            (Fidelity::Standard, DashpotVelocity::Predicted),
            (Fidelity::Paper, DashpotVelocity::Predicted),
        ] {
            assert_eq!(
                cfg.with_preset(f).time.dashpot_velocity,
                want,
                "{kind} {f:?}"
            );
        }
        let text =
            format!("[scene]\nkind = \"{kind}\"\n[time]\ndashpot_velocity = \"half_step\"\n");
        let cfg = SceneConfig::parse(&text, "p", None).unwrap();
        assert_eq!(cfg.time.dashpot_velocity, DashpotVelocity::HalfStep);
        let bad = format!("[scene]\nkind = \"{kind}\"\n[time]\ndashpot_velocity = \"full\"\n");
        let e = SceneConfig::parse(&bad, "p", None).unwrap_err().to_string();
        assert!(e.contains("dashpot_velocity") || e.contains("full"), "{e}");
    }
}

/// The staged release's bed must be the bed (2026-12-25): the lattice's random speeds bring
/// neighbours 1.5 dp apart together in flight within milliseconds, and the landing test (a
/// speed no longer that of free fall, and below half of it) read such a pair as landed where
/// it was. The study's star compression (`validate --shape star --ar 3 --dp 5 --scene compress
/// --fidelity paper --count 11000`: a 13.4 m lattice, drop height 6.5 m, 5,334 stars at t = 0)
/// then read a 6.4 m bed at t = 0.025 s and released layers 255–428 at once, from up to 13 m,
/// and the rest at 0.052 s. Its bodies at t = 0 fall apart until ~0.8 s, when the top of them
/// has fallen half the drop height (the block release): nothing may go in the first 0.06 s.
#[test]
fn the_study_star_lattice_holds_its_upper_half_while_neighbours_collide_in_flight() {
    use aggfab::dem_bridge::sintered::AnisotropicScale;
    use aggfab::dem_bridge::validate::{BodySource, ValidateRequest, prepare};
    use aggfab::geometry::{self, ShapeRequest};
    let shape = geometry::resolve(
        ShapeKind::Star,
        &ShapeRequest {
            ar: Some(3.0),
            dp_mm: Some(5.0),
            ..Default::default()
        },
        None,
        Resolution::Standard,
    )
    .unwrap();
    let req = ValidateRequest {
        count: Some(11000),
        fidelity: Fidelity::Paper,
        ..ValidateRequest::study(
            BodySource::Shape {
                shape,
                scale: AnisotropicScale::identity(),
            },
            SceneKind::Compress,
        )
    };
    let p = prepare(&req).unwrap();
    let spec = BodySpec::single(p.template.clone(), p.count);
    let (bodies, staged, t) = in_pool(Some(1), move |_| {
        let mut run = SceneRun::new(&p.cfg, &spec, 1, Fidelity::Paper).unwrap();
        let mut opts = RunOptions::default();
        while run.sim.time_s() < 0.06 {
            run.run(&mut opts, Some(2000)).unwrap();
        }
        (
            run.sim.n_bodies(),
            run.state.release.staged_layers(),
            run.sim.time_s(),
        )
    })
    .unwrap();
    assert_eq!(bodies, 5334, "the lattice below the drop height, at t = 0");
    assert_eq!(staged, 0, "{staged} layers released by t = {t:.3} s");
}
