//! Scenes (SPEC §4) at small sizes: pour, compression, checkpoint round trip, profiles,
//! porosity geometry. The full-size pour (~2,500 spheres) is in `benches/dem_validate.rs`.

use aggfab::dem::packing::{BodyRecord, WorldCapsule, porosity_between};
use aggfab::dem::scene::{
    BodySpec, Fidelity, RunOptions, SceneConfig, SceneKind, SceneRun, in_pool, run_scene,
};
use aggfab::dem::{BodyTemplate, Quat, Vec3, checkpoint};
use aggfab::geometry::{Resolution, Shape, ShapeKind};

fn template(kind: ShapeKind, ar: f64, dp: f64) -> BodyTemplate {
    let s = Shape::build(kind, ar, dp).unwrap();
    BodyTemplate::from_shape(&s, 1000.0, Resolution::Standard).unwrap()
}

#[test]
fn embedded_profiles_carry_the_spec_values() {
    let p = SceneConfig::spec(SceneKind::Pour);
    let law = p.law();
    assert_eq!(
        (
            law.kn_n_per_m,
            law.kt_n_per_m,
            law.eta_n,
            law.eta_t,
            law.mu,
            law.mu_wall
        ),
        (1e4, 5e3, 0.35, 0.3, 0.35, 0.1)
    );
    assert_eq!(p.time.dt_s, Some(1e-5));
    assert_eq!(
        p.container.diameter,
        aggfab::dem::scene::ContainerDiameter::Mm(100.0)
    );
    let pour = p.pour().unwrap();
    assert_eq!(
        (
            pour.insertion_height_mm,
            pour.batch_grid,
            pour.batch_interval_s,
            pour.horizontal_speed_max_m_per_s
        ),
        (600.0, 3, 0.11, 0.5)
    );
    let c = SceneConfig::spec(SceneKind::Compress);
    let law = c.law();
    assert_eq!(
        (
            law.kn_n_per_m,
            law.kt_n_per_m,
            law.eta_n,
            law.eta_t,
            law.mu,
            law.mu_wall
        ),
        (1e5, 5e4, 0.2, 0.2, 0.5, 0.0)
    );
    assert_eq!(c.time.dt_s, Some(2e-6));
    assert_eq!(c.particles.polydispersity, 0.2);
    let cc = c.compress().unwrap();
    assert_eq!(
        (
            cc.lattice_gap_dp,
            cc.piston_speed_m_per_s,
            cc.target_force_n,
            cc.overlap_limit_dp
        ),
        (1.5, 0.25, 500.0, 0.05)
    );
    // Partial user profiles merge over the defaults; `restitution` replaces eta_n.
    let u = SceneConfig::parse(
        "[scene]\nkind = \"pour\"\n[contact]\nrestitution = 0.3\n",
        "u.toml",
        None,
    )
    .unwrap();
    assert!((u.law().restitution_effective() - 0.3).abs() < 1e-9);
    assert_eq!(u.law().kn_n_per_m, 1e4);
    // dt = tcol/20 when dt_s is "auto" (SPEC's rule), and the fidelity presets.
    let auto =
        SceneConfig::parse("[time]\ndt_s = \"auto\"\n", "a.toml", Some(SceneKind::Pour)).unwrap();
    assert_eq!(auto.time.dt_s, None);
    assert_eq!(p_spec().with_preset(Fidelity::Standard).time.dt_s, None);
    assert_eq!(p_spec().with_preset(Fidelity::Paper), p_spec());
}

fn p_spec() -> SceneConfig {
    SceneConfig::spec(SceneKind::Pour)
}

#[test]
fn porosity_cuts_bodies_exactly_or_by_samples() {
    // One sphere of radius r centred on the plane z = 0.5: half of it lies in [0.5, 1].
    let t = template(ShapeKind::Sphere, 1.0, 20.0);
    let r = 0.01;
    let b = BodyRecord {
        template: 0,
        scale: 1.0,
        position_m: Vec3::new(0.0, 0.0, 0.5),
        orientation: Quat::IDENTITY,
        velocity_m_per_s: Vec3::zeros(),
        angular_velocity_rad_per_s: Vec3::zeros(),
        mass_kg: t.mass_kg,
        volume_m3: t.volume_m3,
        capsules: vec![WorldCapsule {
            a_m: Vec3::new(0.0, 0.0, 0.5),
            b_m: Vec3::new(0.0, 0.0, 0.5),
            radius_m: r,
        }],
    };
    let rc = 0.05;
    let cyl = std::f64::consts::PI * rc * rc * 0.5;
    let eps = porosity_between(&[t.clone()], &[b.clone()], rc, 0.5, 1.0);
    assert!(((1.0 - eps) * cyl - 0.5 * t.volume_m3).abs() < 1e-12 * t.volume_m3 + 1e-18);
    // A vertical rod cut through its middle: half its volume by the sample points, to 1 %.
    let rod = BodyTemplate::from_capsules(
        "rod",
        &[aggfab::geometry::Capsule::new(
            aggfab::geometry::Vec3::new(0.0, 0.0, -10.0),
            aggfab::geometry::Vec3::new(0.0, 0.0, 10.0),
            2.0,
        )],
        1000.0,
        Resolution::Standard,
    )
    .unwrap();
    // Its body frame has the long axis first; turn it upright.
    let q = Quat::from_axis_angle(&Vec3::y(), -std::f64::consts::FRAC_PI_2);
    let axis = q.matrix() * rod.capsules[0].a_m;
    assert!(axis.z.abs() > 0.009, "upright: {axis}");
    let b = BodyRecord {
        template: 0,
        orientation: q,
        volume_m3: rod.volume_m3,
        capsules: vec![WorldCapsule {
            a_m: Vec3::new(0.0, 0.0, 0.49),
            b_m: Vec3::new(0.0, 0.0, 0.51),
            radius_m: 0.002,
        }],
        ..b
    };
    let eps = porosity_between(&[rod.clone()], &[b], rc, 0.5, 1.0);
    let half = (1.0 - eps) * cyl / rod.volume_m3;
    assert!((half - 0.5).abs() < 0.01, "fraction above the cut {half}");
}

#[test]
fn small_pour_settles_into_a_random_packing() {
    // 200 spheres of 733 mm³ (dp 11.19 mm) in a 60 mm cylinder: SPEC contact law, dt = tcol/20
    // (standard fidelity, for test time). A random packing of frictional spheres has
    // ε ≈ 0.36–0.45 (SPEC §4); next to the wall of a narrow cylinder (D/dp ≈ 5.4) the core is
    // looser, so the whole bed is checked against 0.38–0.55.
    let text = "[scene]\nkind = \"pour\"\n[container]\ndiameter_mm = 60.0\n[pour]\ninsertion_height_mm = 400.0\nsettle_max_s = 0.6\n";
    let cfg = SceneConfig::parse(text, "test", None)
        .unwrap()
        .with_preset(Fidelity::Standard);
    let t = template(ShapeKind::Sphere, 1.0, 11.19);
    let p = run_scene(
        &cfg,
        &BodySpec::single(t, 200),
        RunOptions {
            threads: Some(2),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let s = &p.stats;
    assert_eq!(s.bodies, 200);
    // Expected whole-bed porosity: the bulk of spheres in a cylinder of D/d = 5.4 is
    // ε = 0.41 + 0.35·exp(−0.39·D/d) = 0.453 (de Klerk, AIChE J. 49 (2003) 2022), and measuring
    // from the floor to the top of the highest sphere adds the voids of the rough top layer,
    // about half a sphere layer over the ~8 layers of this bed: 0.48 ± 0.03 (measured 0.484).
    assert!((s.porosity - 0.48).abs() < 0.03, "porosity {}", s.porosity);
    assert!(
        s.max_overlap_dp < 0.05,
        "settled overlaps {}",
        s.max_overlap_dp
    );
    assert!(s.coordination > 3.0, "coordination {}", s.coordination);
    // Static balance: the walls' elastic contact forces (the records) carry the bed's weight;
    // the rest criterion (KE < 1e-8 J per body) leaves a few per cent of dynamics (measured
    // 0.988). The floor's share: Janssen's σ_floor/ρgH = (1 − e^{−x})/x, x = 4 μ_w K H / D, with
    // μ_w 0.1, K ≤ 0.6 and H ≈ 90 mm gives ≥ 0.84; the step's own floor force includes the
    // dashpots of the still-settling bed, hence up to 1.05 (measured 1.037).
    let weight: f64 = p.bodies.iter().map(|b| b.mass_kg).sum::<f64>() * 9.81;
    let walls_z: f64 = p
        .contacts
        .iter()
        .filter(|c| c.wall.is_some())
        .map(|c| c.fn_n * c.normal.z + c.ft_n.z)
        .sum();
    assert!(
        (walls_z / weight - 1.0).abs() < 0.03,
        "walls carry {walls_z} N of {weight} N"
    );
    let floor = p.container.floor_force_n / weight;
    assert!(
        (0.84..1.05).contains(&floor),
        "floor carries {floor} of the weight"
    );
    assert!(s.features.unwrap().pair_tangential_history && !s.features.unwrap().orientation);
}

#[test]
fn compression_reaches_the_piston_force_with_small_overlaps() {
    // 120 polydisperse spheres of dp 5 mm (SPEC compression parameters) in a 10 L cylinder,
    // settle shortened, target 20 N: the piston holds 20 N (within the servo's 2 %) until the
    // bed is at rest, overlaps stay < 0.05 dp, and at rest the floor carries the piston force
    // plus the bed's weight (the wall is frictionless in this scene: μ_wall = 0, so nothing
    // else can carry load; force balance to 0.5 %).
    let text = "[scene]\nkind = \"compress\"\n[compress]\nsettle_time_factor = 1.0\ntarget_force_n = 20.0\n";
    let cfg = SceneConfig::parse(text, "test", None).unwrap();
    let t = template(ShapeKind::Sphere, 1.0, 5.0);
    let p = run_scene(
        &cfg,
        &BodySpec::single(t, 120),
        RunOptions {
            threads: Some(2),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let s = &p.stats;
    let f = p.container.piston_force_n.unwrap();
    assert!((f - 20.0).abs() <= 0.02 * 20.0, "{:?}", p.container);
    assert!(s.settled, "{}", s.stop_reason);
    let weight: f64 = p.bodies.iter().map(|b| b.mass_kg).sum::<f64>() * 9.81;
    let floor = p.container.floor_force_n;
    assert!(
        (floor - (f + weight)).abs() <= 5e-3 * (f + weight),
        "floor {floor} N against piston {f} N + weight {weight} N"
    );
    assert!(
        s.max_overlap_dp_run < 0.05,
        "overlap {}",
        s.max_overlap_dp_run
    );
    let scales: Vec<f64> = p.bodies.iter().map(|b| b.scale).collect();
    assert!(
        scales.iter().all(|s| (0.8..=1.2).contains(s))
            && scales.iter().any(|s| (s - 1.0).abs() > 0.1)
    );
    assert!(
        p.contacts.iter().any(|c| c.wall == Some(2)),
        "contacts with the piston are recorded"
    );
    // The per-phase figures cover the run exactly once, in order: their steps and simulated
    // time add up to the run's (to rounding), their wall time to no more than its.
    let names: Vec<&str> = s.phases.iter().map(|ph| ph.phase.as_str()).collect();
    assert_eq!(
        names,
        ["insertion", "settle", "piston approach", "piston hold"]
    );
    assert_eq!(
        s.phases.iter().map(|ph| ph.counts.steps).sum::<u64>(),
        s.steps
    );
    let t: f64 = s.phases.iter().map(|ph| ph.counts.simulated_s).sum();
    assert!((t - s.simulated_s).abs() < 1e-9, "{t} vs {}", s.simulated_s);
    let wall: f64 = s.phases.iter().map(|ph| ph.counts.wall_s).sum();
    assert!(
        wall <= s.wall_s + 1e-9 && wall > 0.5 * s.wall_s,
        "{wall} vs {}",
        s.wall_s
    );
    // The lattice is placed whole, in no step; every other phase steps.
    assert!(
        s.phases[0].counts.steps == 0
            && s.phases[1..]
                .iter()
                .all(|ph| ph.counts.steps > 0 && ph.counts.dt_s > 0.0),
        "{:?}",
        s.phases
    );
}

#[test]
fn a_piston_that_would_crush_a_sparse_bed_stops_and_refuses() {
    // Three spheres of dp 5 mm under a 2 kN target at the SPEC kn (1e5 N/m): at the guard's
    // 0.2 dp (1 mm) a sphere carries about kn·1 mm = 100 N at a wall, so the piston cannot
    // reach 2 kN without overlaps far past the blow-up limit. It must stop advancing at the
    // guard and, stalled past hold_max_s, refuse with the reason and the fix, never run on
    // into a blow-up or report a packing.
    let text = "[scene]\nkind = \"compress\"\n[compress]\nsettle_time_factor = 1.0\ntarget_force_n = 2000.0\nhold_max_s = 0.2\n";
    let cfg = SceneConfig::parse(text, "test", None).unwrap();
    let t = template(ShapeKind::Sphere, 1.0, 5.0);
    let err = run_scene(&cfg, &BodySpec::single(t, 3), RunOptions::default())
        .expect_err("a 2 kN piston on three spheres must refuse")
        .to_string();
    assert!(err.contains("piston stalled"), "{err}");
    assert!(err.contains("raise --count"), "{err}");
    assert!(
        !err.contains("overlaps a wall"),
        "the guard, not the blow-up check: {err}"
    );
}

/// The checkpoint's layout is pinned by a committed file: postcard does not describe its fields,
/// so a serialized type changed without bumping `checkpoint::MAGIC` reads old files as
/// "damaged" (it happened once: `[contact] merge` joined the profile inside v3). After a bump,
/// rewrite the fixture: `AGGFAB_WRITE_FIXTURES=1 cargo test --release --test it checkpoint_layout`.
#[test]
fn checkpoint_layout_is_pinned_by_a_fixture() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/dem/pour-3.ckpt");
    if std::env::var_os("AGGFAB_WRITE_FIXTURES").is_some() {
        // Three tetrapods 40 ms into a small pour: bodies, springs and the scene's schedule.
        let cfg = SceneConfig::parse(
            "[pour]\ninsertion_height_mm = 60.0\nsettle_max_s = 0.2\nsettle_min_s = 0.2\n",
            "t",
            Some(SceneKind::Pour),
        )
        .unwrap();
        let spec = BodySpec::single(template(ShapeKind::Tetrapod, 4.5, 4.0), 3);
        let mut run = SceneRun::new(&cfg, &spec, 1, Fidelity::Fast).unwrap();
        assert!(!run.run(&mut RunOptions::default(), Some(2000)).unwrap());
        checkpoint::write(&path, &run.checkpoint(), &[]).unwrap();
    }
    let bytes = std::fs::read(&path).unwrap();
    assert!(
        bytes.starts_with(checkpoint::MAGIC),
        "the fixture is of another checkpoint version: rewrite it (see this test's notes)"
    );
    let ck = checkpoint::read(&path).unwrap_or_else(|e| {
        panic!("a serialized type changed without a version bump: bump checkpoint::MAGIC, list the old one, rewrite the fixture ({e})")
    });
    // Decoding and encoding again give the file back byte for byte: the whole layout is this
    // version's, not only a prefix of it.
    let dir = tempfile::tempdir().unwrap();
    let again = dir.path().join("again.ckpt");
    checkpoint::write(&again, &ck, &[]).unwrap();
    assert!(
        std::fs::read(&again).unwrap() == bytes,
        "the fixture decodes but does not encode back to itself: bump checkpoint::MAGIC"
    );
    // And it resumes to the end of its pour.
    let done = aggfab::dem::scene::resume_scene(&path, RunOptions::default()).unwrap();
    assert_eq!(done.bodies.len(), 3);
}

#[test]
fn checkpoint_round_trip_continues_bit_identically() {
    // A small tetrapod pour (AB3, to cover its history too): run 3000 steps, checkpoint to a
    // file, read it back, finish; compare with an uninterrupted run on another thread count.
    // AR 4.5 and AR 1.1: the short capsules' half lengths (the pair pass's bounding test) are
    // not in the checkpoint and must come back from the templates.
    let mut cfg = SceneConfig::parse(
        "[pour]\ninsertion_height_mm = 200.0\nsettle_max_s = 0.3\nsettle_min_s = 0.3\n",
        "t",
        Some(SceneKind::Pour),
    )
    .unwrap();
    cfg.time.integrator = aggfab::dem::Integrator::Ab3;
    for ar in [4.5, 1.1] {
        let spec = BodySpec::single(template(ShapeKind::Tetrapod, ar, 4.0), 27);
        let whole = run_scene(
            &cfg,
            &spec,
            RunOptions {
                threads: Some(1),
                ..RunOptions::default()
            },
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.ckpt");
        in_pool(Some(2), |_| {
            let mut run = SceneRun::new(&cfg, &spec, 1, Fidelity::Paper).unwrap();
            let done = run.run(&mut RunOptions::default(), Some(3000)).unwrap();
            assert!(!done, "AR {ar}");
            checkpoint::write(&path, &run.checkpoint(), &[]).unwrap();
        })
        .unwrap();
        let resumed = aggfab::dem::scene::resume_scene(
            &path,
            RunOptions {
                threads: Some(2),
                ..RunOptions::default()
            },
        )
        .unwrap();
        assert_eq!(whole.stats.steps, resumed.stats.steps, "AR {ar}");
        // The phase split survives the checkpoint (its wall times and list builds may differ:
        // a resumed run builds its list afresh).
        let split = |p: &aggfab::dem::Packing| -> Vec<(String, u64, u64)> {
            p.stats
                .phases
                .iter()
                .map(|ph| (ph.phase.clone(), ph.counts.steps, ph.counts.body_steps))
                .collect()
        };
        assert_eq!(split(&whole), split(&resumed), "AR {ar}");
        assert_eq!(whole.stats.phases.len(), 2, "AR {ar}: insertion and settle");
        assert_eq!(whole.bodies, resumed.bodies, "AR {ar}");
        assert_eq!(whole.contacts, resumed.contacts, "AR {ar}");
    }
}
