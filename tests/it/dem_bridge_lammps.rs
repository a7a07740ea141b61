//! The LAMMPS route of the bridge (docs/lammps.md): the deck's text and atom counts, the
//! glued-sphere approximation's shape error, the importer on a committed LAMMPS run, and —
//! where `lmp` and `mpirun` are installed — the whole round trip under `mpirun -np 2`
//! against aggfab's own run of the same scene.

use aggfab::dem::{Fidelity, SceneKind};
use aggfab::dem_bridge::analysis::analyse;
use aggfab::dem_bridge::lammps::{
    self, Departure, GluedTemplate, MassFit, SpheresPerCapsule, deck_of, departure, import,
    write_deck,
};
use aggfab::dem_bridge::sintered::AnisotropicScale;
use aggfab::dem_bridge::strength::StrengthModel;
use aggfab::dem_bridge::validate::{BodySource, ValidateRequest, pack, prepare};
use aggfab::dem_bridge::verdict::{StrengthOptions, study_strength};
use aggfab::geometry::{self, Capsule, Resolution, ShapeKind, ShapeRequest};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/lammps")
        .join(name)
}

/// The study tetrapod (AR 4.5, 733 mm³, SPEC §1).
fn tetrapod() -> geometry::Shape {
    let req = ShapeRequest {
        ar: Some(4.5),
        volume_mm3: Some(733.0),
        ..Default::default()
    };
    geometry::resolve(ShapeKind::Tetrapod, &req, None, Resolution::Standard).unwrap()
}

/// The study tetrahedron (3 mm rods on a 20 mm edge, profiles/scenes/study-tetrahedron.toml).
fn tetrahedron() -> geometry::Shape {
    let req = ShapeRequest {
        ar: None,
        dp_mm: Some(3.0),
        volume_mm3: None,
        sphericity: None,
        edge_mm: Some(20.0),
    };
    geometry::resolve(ShapeKind::Tetrahedron, &req, None, Resolution::Standard).unwrap()
}

fn request(shape: geometry::Shape, count: usize, profile: &str, seed: u64) -> ValidateRequest {
    ValidateRequest {
        profile: Some(fixture(profile)),
        count: Some(count),
        seed,
        ..ValidateRequest::study(
            BodySource::Shape {
                shape,
                scale: AnisotropicScale::identity(),
            },
            SceneKind::Pour,
        )
    }
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aggfab-lammps-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn deck_has_rigid_bodies_a_granular_pair_style_and_one_atom_per_sphere() {
    let req = request(tetrapod(), 30, "pour-small.toml", 3);
    let p = prepare(&req).unwrap();
    // k = 4: four arms of four spheres share the centre sphere → 4·4 − 3 = 13 per tetrapod.
    let deck = deck_of(&p, Fidelity::Fast, SpheresPerCapsule::Fixed(4), 3).unwrap();
    assert_eq!(deck.glued[0].spheres.len(), 13);
    assert_eq!(deck.bodies.len(), 30);
    assert_eq!(deck.atoms, 30 * 13);
    let dir = temp_dir("deck");
    let files = write_deck(&dir, &deck, &[]).unwrap();
    // 30 bodies in 3 × 3 batches: the data file and 3 later batches, the script, the manifest.
    assert_eq!(files.len(), 1 + 3 + 2, "{files:?}");
    let script = std::fs::read_to_string(dir.join("in.aggfab")).unwrap();
    for needle in [
        "units           si",
        "atom_style      hybrid sphere bond",
        "fix             rig clumps rigid/small molecule",
        "pair_style      gran/hooke/history ",
        "neigh_modify    delay 0 every 1 check yes exclude molecule/intra all",
        "wall/gran granular hooke",
        "zcylinder 4e-2",
        "read_data       batches/batch_0001.data add append group fresh",
        "boundary        f f m",
        "compute         lift fresh group/group prior",
        "write_dump      all custom final_atoms.dump id mol type radius x y z",
    ] {
        assert!(script.contains(needle), "no '{needle}' in\n{script}");
    }
    // The SPEC §4 law, mapped: Kn = kn/2 with kn scaled by the material's density ratio.
    let kn = p.cfg.contact.kn_n_per_m;
    assert!((deck.contact.kn_n_per_m - 0.5 * kn).abs() < 1e-9 * kn);
    let data = std::fs::read_to_string(dir.join("data.aggfab")).unwrap();
    assert!(
        data.contains(&format!("\n{} atoms\n", 9 * 13)),
        "{data:.300}"
    );
    let rows = data
        .split("Atoms # hybrid\n\n")
        .nth(1)
        .unwrap()
        .split("\n\nVelocities")
        .next()
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 9 * 13);
    // A batch that touches earlier bodies is raised by a bounding diameter per try.
    let lift = format!(
        "displace_atoms fresh move 0 0 {:e} units box",
        2.0 * deck.templates[0].bounding_radius_m
    );
    assert_eq!(script.matches(&lift).count(), 3, "no '{lift}' per batch");
    let batch = std::fs::read_to_string(dir.join("batches/batch_0003.data")).unwrap();
    assert!(batch.contains(&format!("\n{} atoms\n", 3 * 13)));
    // Each body's sphere masses add up to the capsule union's mass.
    let g = &deck.glued[0];
    let m: f64 = g.spheres.iter().map(|s| s.mass_kg).sum();
    assert!((m - p.template.mass_kg).abs() < 1e-12 * m);
    let _ = std::fs::remove_dir_all(&dir);
}

/// k spheres along a capsule lying on the floor are k springs in parallel: the deck's step
/// keeps aggfab's stability limit (tcol/5 for Verlet) for that contact, tcol·sqrt(2/k)/5.
#[test]
fn deck_time_step_stays_stable_for_line_contacts_of_many_spheres() {
    let req = request(tetrapod(), 30, "pour-small.toml", 3);
    let p = prepare(&req).unwrap();
    let spec = aggfab::dem::scene::BodySpec::single(p.template.clone(), p.count);
    let ts = aggfab::dem::scene::time_step(&p.cfg, &spec).unwrap();
    let few = deck_of(&p, Fidelity::Fast, SpheresPerCapsule::Fixed(4), 3).unwrap();
    assert_eq!(few.plan.dt_s, ts.dt_s, "k = 4 keeps aggfab's step");
    let many = deck_of(&p, Fidelity::Fast, SpheresPerCapsule::Fixed(16), 3).unwrap();
    let limit = ts.tcol_s * (2.0f64 / 16.0).sqrt() / 5.0;
    assert!(
        (many.plan.dt_s - limit).abs() < 1e-12 * limit,
        "{} vs {limit}",
        many.plan.dt_s
    );
    assert!(
        many.warnings
            .iter()
            .any(|w| w.contains("springs in parallel"))
    );
    // The same phases in time: the first later batch enters at aggfab's batch interval.
    let t1 = many.plan.batches[1].time_s;
    assert!((t1 - few.plan.batches[1].time_s).abs() <= many.plan.dt_s + few.plan.dt_s);
}

#[test]
fn spheres_per_capsule_rejects_bad_counts_with_a_fix() {
    for bad in ["1", "0", "-3", "many", "1001"] {
        let e = bad.parse::<SpheresPerCapsule>().unwrap_err().to_string();
        assert!(e.contains("--lammps-spheres") && e.contains("auto"), "{e}");
        // The same counts under `--glued-spheres` name that option.
        let e = SpheresPerCapsule::parse_option(bad, "--glued-spheres")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--glued-spheres") && e.contains("auto"), "{e}");
    }
    assert_eq!(
        "auto".parse::<SpheresPerCapsule>().unwrap(),
        SpheresPerCapsule::Auto
    );
    assert_eq!(
        "7".parse::<SpheresPerCapsule>().unwrap(),
        SpheresPerCapsule::Fixed(7)
    );
}

/// Volume of `k` spheres of radius `r` at spacing `s < 2r` on a line: k balls less the k − 1
/// lenses where neighbours overlap (lens of two radius-r balls at distance s:
/// π (4r + s)(2r − s)² / 12).
fn sphere_chain_volume(k: usize, r: f64, s: f64) -> f64 {
    k as f64 * 4.0 / 3.0 * PI * r.powi(3)
        - (k - 1) as f64 * PI * (4.0 * r + s) * (2.0 * r - s).powi(2) / 12.0
}

#[test]
fn departure_of_one_capsule_matches_the_closed_form() {
    // A 20 mm capsule of radius 2 mm; k ≥ 6 puts the spheres closer than 2r, where the lens
    // formula holds (no three spheres overlap at k ≤ 11: s ≥ 2 mm = r).
    let cap = Capsule::new([0.0, 0.0, 0.0].into(), [20.0, 0.0, 0.0].into(), 2.0);
    let v_cap = PI * 4.0 * 20.0 + 4.0 / 3.0 * PI * 8.0;
    for k in [6, 8, 11] {
        let d = departure(&[cap], k, Resolution::Standard).unwrap();
        let exact = sphere_chain_volume(k, 2.0, 20.0 / (k - 1) as f64);
        assert!(
            (d.glued_volume_mm3 - exact).abs() < 5e-3 * exact,
            "k {k}: quadrature {} vs closed form {exact}",
            d.glued_volume_mm3
        );
        assert!((d.capsule_volume_mm3 - v_cap).abs() < 5e-3 * v_cap);
    }
}

fn table(name: &str, shape: &geometry::Shape, ks: &[usize]) -> Vec<Departure> {
    println!("{name}: k, spheres, volume ratio, Ψ capsule, Ψ glued, ΔΨ, groove/dp");
    ks.iter()
        .map(|&k| {
            let d = departure(&shape.capsules, k, Resolution::Standard).unwrap();
            println!(
                "  {:>3} {:>4} {:.4} {:.4} {:.4} {:+.4} {:.4}",
                k,
                d.spheres,
                d.volume_ratio,
                d.capsule_sphericity,
                d.glued_sphericity,
                d.sphericity_change,
                d.groove_depth_dp
            );
            d
        })
        .collect()
}

#[test]
fn glued_bodies_approach_the_capsule_shape_as_k_grows() {
    let ks = [2, 3, 4, 6, 8, 10, 12, 16, 24, 32];
    for (name, shape) in [("tetrapod", tetrapod()), ("tetrahedron", tetrahedron())] {
        let t = table(name, &shape, &ks);
        for w in t.windows(2) {
            assert!(
                w[1].volume_ratio > w[0].volume_ratio,
                "{name}: volume ratio must grow with k"
            );
            // Grooves: 0.5 dp (the spheres do not touch) until they overlap, then shallower.
            assert!(
                w[1].groove_depth_dp < w[0].groove_depth_dp
                    || (w[0].groove_depth_dp == 0.5 && w[1].groove_depth_dp == 0.5)
            );
        }
        // Spheres lie inside the capsules: never more volume than the body.
        assert!(t.iter().all(|d| d.volume_ratio <= 1.0 + 1e-3));
        // The departure tables of docs/lammps.md (measured at k = 32: tetrapod 0.996 and
        // −0.001, tetrahedron 0.985 and −0.004).
        let last = t.last().unwrap();
        assert!(last.volume_ratio > 0.98, "{name}: {}", last.volume_ratio);
        assert!(
            last.sphericity_change.abs() < 0.01,
            "{name}: {}",
            last.sphericity_change
        );
        // Ψ departure falls once the spheres of a capsule overlap (before, the body is a loose
        // string of beads whose Ψ means little and wanders).
        let touching: Vec<f64> = t
            .iter()
            .filter(|d| d.groove_depth_dp < 0.5)
            .map(|d| d.sphericity_change.abs())
            .collect();
        assert!(touching.len() >= 3, "{name}");
        for w in touching.windows(2) {
            assert!(w[1] < w[0], "{name}: |ΔΨ| {touching:?}");
        }
    }
}

#[test]
fn glued_masses_carry_the_union_mass_centre_and_inertia() {
    let req = request(tetrapod(), 9, "pour-small.toml", 1);
    let p = prepare(&req).unwrap();
    for k in [2, 3, 5, 10, 20] {
        let g = GluedTemplate::build(0, &p.template, k).unwrap();
        println!(
            "k {k}: {:?}, inertia error {:.2e} (uniform density {:.3}), min mass ratio {:.3}",
            g.fit, g.inertia_rel_error, g.inertia_rel_error_uniform, g.min_mass_ratio
        );
        let m: f64 = g.spheres.iter().map(|s| s.mass_kg).sum();
        assert!((m - p.template.mass_kg).abs() < 1e-12 * m);
        assert!(
            g.com_offset_m < 1e-6 * p.template.length_m,
            "k {k}: {}",
            g.com_offset_m
        );
        assert!(g.spheres.iter().all(|s| s.mass_kg > 0.0));
        if g.fit == MassFit::MassComInertia {
            assert!(g.inertia_rel_error < 1e-6, "k {k}: {}", g.inertia_rel_error);
        }
    }
}

/// The committed fixture: `tiny/` is the deck of 9 study tetrapods (k = 4, 13 spheres each) poured 60 mm into
/// the 80 mm cylinder (`tiny.toml`), run with `mpirun -np 2 lmp` (LAMMPS 29 Sep 2021), dumps
/// and log kept (docs/lammps.md says how it was made).
#[test]
fn importer_reads_the_committed_lammps_run() {
    let dir = fixture("tiny");
    let im = import(&dir).unwrap();
    let r = &im.report;
    assert_eq!(r.bodies, 9);
    assert_eq!(r.atoms, 9 * 13);
    assert_eq!(r.ranks, 2);
    assert!(r.steps > 0 && r.simulated_s > 0.0);
    // LAMMPS keeps bodies rigid to round-off.
    assert!(r.max_fit_residual_m < 1e-9, "{}", r.max_fit_residual_m);
    assert!(r.capsule_contacts <= r.sphere_contacts);
    let pk = &im.packing;
    assert_eq!(pk.bodies.len(), 9);
    // Every body rests inside the cylinder and above the floor.
    let rc = pk.container.radius_m;
    for b in &pk.bodies {
        for c in &b.capsules {
            for x in [c.a_m, c.b_m] {
                assert!(x.z > -0.1 * c.radius_m, "{x:?}");
                assert!((x.x * x.x + x.y * x.y).sqrt() < rc, "{x:?}");
            }
        }
        assert!((b.mass_kg - im.deck.templates[0].mass_kg).abs() < 1e-12);
    }
    assert!(pk.stats.porosity > 0.0 && pk.stats.porosity < 1.0);
    // The bridge's analysis and verdict run on it as on aggfab's own packings.
    let (v, _) = lammps::validate_from_lammps(
        &dir,
        700.0,
        &study_strength(),
        false,
        &StrengthOptions::of(StrengthModel::Fast),
    )
    .unwrap();
    assert_eq!(v.count, 9);
    assert!((v.analysis.porosity - pk.stats.porosity).abs() < 1e-12);
    assert!(v.verdict.broken_fraction.is_finite());
    assert!(
        v.verdict
            .safety_factor
            .is_some_and(|s| s.is_finite() && s > 0.0)
    );
}

#[test]
fn importer_rejects_a_truncated_dump_with_a_fix() {
    let src = fixture("tiny");
    let dir = temp_dir("trunc");
    for f in std::fs::read_dir(&src).unwrap() {
        let f = f.unwrap();
        if f.file_type().unwrap().is_file() {
            std::fs::copy(f.path(), dir.join(f.file_name())).unwrap();
        }
    }
    let atoms = std::fs::read_to_string(dir.join("final_atoms.dump")).unwrap();
    let cut: String = atoms.lines().take(20).collect::<Vec<_>>().join("\n");
    std::fs::write(dir.join("final_atoms.dump"), cut).unwrap();
    let e = import(&dir).unwrap_err().to_string();
    assert!(e.contains("truncated") && e.contains("mpirun"), "{e}");
    std::fs::remove_file(dir.join("final_scene.txt")).unwrap();
    let e = import(&dir).unwrap_err().to_string();
    assert!(
        e.contains("final_scene.txt") && e.contains("missing"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn on_path(exe: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(exe).is_file()))
}

/// `mpirun -np 2 lmp` on the deck in `dir`; panics with LAMMPS's output if it fails.
fn run_lammps_np2(dir: &Path) -> f64 {
    let t0 = std::time::Instant::now();
    let out = std::process::Command::new("mpirun")
        .args([
            "-np",
            "2",
            "lmp",
            "-in",
            "in.aggfab",
            "-log",
            "log.lammps",
            "-screen",
            "none",
        ])
        // OpenMPI refuses root without these (containers, CI runners).
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMP_NUM_THREADS", "1")
        .current_dir(dir)
        .output()
        .unwrap();
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap_or_default();
    assert!(
        out.status.success(),
        "lmp failed: {}\n{}\nlog tail:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
        &log[log.len().saturating_sub(2000)..]
    );
    t0.elapsed().as_secs_f64()
}

/// Issue 16 §3, the "atoms missing" stop: 36 study tetrapods at k = 16, seed 2, in the 80 mm
/// cylinder (`pour-k16-regression.toml`). The deck read each pour batch where the plan found
/// room around the earlier bodies, but the plan cannot see them: bodies thrown at up to 0.5 m/s
/// bounce off the cylinder, and tetrapods jam across an 80 mm tube high up. Batch 4 was read
/// on top of such a body (0.85 dp overlap, 800 N between the batch and the bed), the
/// spheres reached 280 m/s within two steps, left the box and `mpirun -np 2 lmp` stopped at
/// step 7274 ("Rigid body atoms 1670 1650 missing"; the deck before the plan's bounce
/// prediction stopped at the same step with "1052 1056"). The deck now raises a batch that
/// touches earlier bodies until it is clear; the run goes through, and read back every body is
/// inside the cylinder, above the floor and no higher than a pour can throw it.
#[test]
fn a_pour_deck_that_stopped_with_atoms_missing_runs_under_mpi() {
    if !on_path("lmp") || !on_path("mpirun") {
        println!("skipped: lmp or mpirun is not on PATH (LAMMPS is not installed)");
        return;
    }
    let req = request(tetrapod(), 36, "pour-k16-regression.toml", 2);
    let dir = temp_dir("atoms-missing");
    let p = prepare(&req).unwrap();
    let deck = deck_of(&p, Fidelity::Fast, SpheresPerCapsule::Fixed(16), req.seed).unwrap();
    assert_eq!(deck.atoms, 36 * 61);
    write_deck(&dir, &deck, &[]).unwrap();
    let lmp_s = run_lammps_np2(&dir);
    let im = import(&dir).unwrap();
    println!(
        "36 tetrapods, k = 16: {lmp_s:.1} s under mpirun -np 2, {} steps, {:.3} s simulated",
        im.report.steps, im.report.simulated_s
    );
    assert_eq!(im.report.ranks, 2);
    assert_eq!(im.report.bodies, 36);
    // Past the step where the old deck stopped (7274) and through the settle (0.33 s of
    // pour + 0.05 s, less a step).
    assert!(
        im.report.steps > 7274 && im.report.simulated_s > 0.379,
        "{:?}",
        im.report
    );
    // No collision between falling bodies lifts one above where it entered by more than its
    // horizontal speed can (0.5 m/s: v²/2g = 13 mm); 20 mm above the highest insertion
    // (plus the body's reach) is out of the pour's reach.
    let z_insert = deck
        .plan
        .bodies
        .iter()
        .map(|b| b.position_m.z)
        .fold(0.0, f64::max)
        + deck.templates[0].bounding_radius_m
        + 0.02;
    assert_bodies_inside(&im.packing, z_insert);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every capsule end of `packing` above the floor (a tenth of a radius of overlap allowed),
/// below `z_max_m` and inside the cylinder.
fn assert_bodies_inside(packing: &aggfab::dem::Packing, z_max_m: f64) {
    let rc = packing.container.radius_m;
    for (i, b) in packing.bodies.iter().enumerate() {
        for c in &b.capsules {
            for x in [c.a_m, c.b_m] {
                assert!(x.z > -0.1 * c.radius_m, "body {i} below the floor: {x:?}");
                assert!(x.z < z_max_m, "body {i} thrown up: {x:?}");
                assert!(
                    (x.x * x.x + x.y * x.y).sqrt() < rc,
                    "body {i} outside the cylinder: {x:?}"
                );
            }
        }
    }
}

/// The must-show of issue 5: the deck runs under `mpirun -np 2 lmp` and, read back, gives the
/// porosity of aggfab's own run of the same scene within 0.03.
#[test]
fn lammps_under_mpi_reproduces_aggfabs_porosity() {
    if !on_path("lmp") || !on_path("mpirun") {
        println!("skipped: lmp or mpirun is not on PATH (LAMMPS is not installed)");
        return;
    }
    let req = request(tetrapod(), 60, "pour-small.toml", 1);
    let t0 = std::time::Instant::now();
    let own = pack(&req, None).unwrap();
    let own_s = t0.elapsed().as_secs_f64();
    let own_phi = analyse(&own.packing, own.sphericity).porosity;

    let dir = temp_dir("mpi");
    let p = prepare(&req).unwrap();
    let deck = deck_of(&p, Fidelity::Fast, SpheresPerCapsule::Auto, req.seed).unwrap();
    write_deck(&dir, &deck, &[]).unwrap();
    let lmp_s = run_lammps_np2(&dir);
    let (v, r) = lammps::validate_from_lammps(
        &dir,
        700.0,
        &study_strength(),
        false,
        &StrengthOptions::of(StrengthModel::Fast),
    )
    .unwrap();
    println!(
        "60 tetrapods, pour: aggfab porosity {own_phi:.4} ({own_s:.1} s, {} contacts), LAMMPS {:.4} \
         ({lmp_s:.1} s wall under mpirun -np 2, {} ranks, {} atoms, {} steps, {} contacts)",
        own.packing.contacts.len(),
        v.analysis.porosity,
        r.ranks,
        r.atoms,
        r.steps,
        v.packing.contacts.len()
    );
    assert_eq!(r.ranks, 2);
    assert!(r.settled, "the LAMMPS pour did not settle");
    assert!(
        (v.analysis.porosity - own_phi).abs() <= 0.03,
        "porosity: aggfab {own_phi:.4}, LAMMPS {:.4}",
        v.analysis.porosity
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_standard_compression_deck_is_written_with_the_linear_load_model() {
    // At `standard` validate presses a bed with a design-load piston, which a LAMMPS deck does
    // not replay: without --load-model the deck falls back to linear scaling (and says so in
    // its help) instead of refusing; --load-model piston given explicitly is still refused.
    let dir = temp_dir("standard-deck");
    let deck = dir.join("deck");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_aggfab"))
            .args([
                "validate", "--shape", "star", "--ar", "3", "--dp", "5", "--scene", "compress",
            ])
            .args(["--count", "30", "--fidelity", "standard", "--lammps-deck"])
            .arg(&deck)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(deck.join("in.aggfab").is_file());
    let _ = std::fs::remove_dir_all(&deck);
    let o = run(&["--load-model", "piston"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("[load]") && err.contains("fix:"), "{err}");
}

#[test]
fn a_glued_sphere_run_is_aggfabs_engine_on_the_decks_bodies_judged_as_capsules() {
    // `validate --glued-spheres 10` on 30 study tetrapods (pour-small.toml, fast): the DEM runs
    // the deck's bodies (37 point capsules each, k = 10) with every sphere contact its own
    // spring, at the deck's step (at k = 10 shorter than the scene's, so a run at the scene's
    // own step would fail the check), and the packing comes back as the capsule bodies.
    let dir = temp_dir("glued");
    let profile = dir.join("unmerged.toml");
    let base = std::fs::read_to_string(fixture("pour-small.toml")).unwrap();
    std::fs::write(&profile, format!("{base}\n[contact]\nmerge = false\n")).unwrap();
    let mut req = request(tetrapod(), 30, "pour-small.toml", 2);
    req.profile = Some(profile);
    let p = prepare(&req).unwrap();
    let deck = deck_of(&p, Fidelity::Fast, SpheresPerCapsule::Fixed(10), 2).unwrap();
    let (v, k) = lammps::validate_glued(&req, SpheresPerCapsule::Fixed(10), None).unwrap();
    assert_eq!(k, 10);
    let pk = &v.packing;
    // The deck's step (the same rule, not a copy of its number), below the scene's own.
    assert_eq!(pk.stats.dt_s, deck.plan.dt_s);
    let own = aggfab::dem::scene::time_step(
        &p.cfg,
        &aggfab::dem::scene::BodySpec::single(p.template.clone(), 1),
    )
    .unwrap();
    assert!(
        pk.stats.dt_s < own.dt_s,
        "{} vs {}",
        pk.stats.dt_s,
        own.dt_s
    );
    assert!(!pk.scene.contact.merge);
    // Redrawn as capsules: the template is the union, 4 capsules per body, its volume.
    assert_eq!(pk.templates.len(), 1);
    assert_eq!(pk.templates[0].capsules.len(), 4);
    assert!(pk.bodies.iter().all(|b| b.capsules.len() == 4));
    assert!((pk.bodies[0].volume_m3 / p.template.volume_m3 - 1.0).abs() < 1e-12);
    // The glued spheres sit in the union's body frame: every cap centre carries a sphere, so
    // the redrawn bodies reach exactly as high as the spheres did.
    let glued = lammps::glued::glued_body_template(&p.template, 10).unwrap();
    for b in &pk.bodies {
        let rm = b.orientation.matrix();
        let top_spheres = glued
            .capsules
            .iter()
            .map(|c| (b.position_m + rm * c.a_m).z + c.radius_m)
            .fold(f64::MIN, f64::max);
        let top_caps = b
            .capsules
            .iter()
            .map(|c| c.a_m.z.max(c.b_m.z) + c.radius_m)
            .fold(f64::MIN, f64::max);
        assert!(
            (top_spheres - top_caps).abs() < 1e-12,
            "{top_spheres} vs {top_caps}"
        );
    }
    // A settled bed of tetrapods: as loose as the capsule beds of this scene (0.78-0.84 at
    // 60-120 bodies, docs/lammps.md), and said loudly to be a diagnostic.
    assert!(pk.stats.settled, "{}", pk.stats.stop_reason);
    assert!(
        (0.6..0.95).contains(&v.analysis.porosity),
        "{}",
        v.analysis.porosity
    );
    assert!(
        pk.stats
            .warnings
            .iter()
            .any(|w| w.starts_with("[contact] merge = false")),
        "{:?}",
        pk.stats.warnings
    );
    assert!(
        pk.stats
            .warnings
            .iter()
            .any(|w| w.contains("glued spheres") && w.contains("merge = false")),
        "{:?}",
        pk.stats.warnings
    );
}

#[test]
fn a_pour_of_one_batch_defines_the_lift_count_it_prints() {
    // A pour whose bodies all come in the first batch (9 or fewer) has no batch loop; its
    // script printed `${lifts_total}` without defining it, and LAMMPS stopped with "Substitution
    // for illegal variable lifts_total" (found with a 1-body deck, 2026-12-18).
    let req = request(tetrapod(), 1, "pour-small.toml", 1);
    let p = prepare(&req).unwrap();
    let deck = deck_of(&p, Fidelity::Fast, SpheresPerCapsule::Fixed(4), 1).unwrap();
    let dir = temp_dir("one-batch");
    write_deck(&dir, &deck, &[]).unwrap();
    let script = std::fs::read_to_string(dir.join("in.aggfab")).unwrap();
    let def = script
        .find("variable        lifts_total equal 0")
        .expect("lifts_total is defined");
    let used = script
        .find("${lifts_total}")
        .expect("lifts_total is printed");
    assert!(def < used, "defined at {def}, used at {used}");
    assert!(!script.contains("batches/batch_"), "one batch only");
}

/// The slender study star (L/dp 11, dp 5 mm).
fn slender_star() -> geometry::Shape {
    let req = ShapeRequest {
        ar: Some(11.0),
        dp_mm: Some(5.0),
        ..Default::default()
    };
    geometry::resolve(ShapeKind::Star, &req, None, Resolution::Standard).unwrap()
}

/// The staged-release bed (`staged-narrow.toml`, 12 slender stars) at `standard`, and the
/// times aggfab's own run releases its lattice layers at (s, in order).
fn staged_scene() -> (
    ValidateRequest,
    aggfab::dem_bridge::validate::PreparedScene,
    Vec<f64>,
) {
    use aggfab::dem::scene::{BodySpec, Phase, RunOptions, SceneRun, in_pool};
    let req = ValidateRequest {
        scene: SceneKind::Compress,
        fidelity: Fidelity::Standard,
        ..request(slender_star(), 12, "staged-narrow.toml", 1)
    };
    let p = prepare(&req).unwrap();
    let (cfg, spec) = (p.cfg.clone(), BodySpec::single(p.template.clone(), p.count));
    let release_s = in_pool(Some(1), move |_| {
        let mut run = SceneRun::new(&cfg, &spec, 1, Fidelity::Standard).unwrap();
        let mut opts = RunOptions::default();
        while matches!(run.state.phase, Phase::Insert) {
            run.run(&mut opts, Some(2000)).unwrap();
        }
        run.state.release.release_s.clone()
    })
    .unwrap();
    (req, p, release_s)
}

/// Issue 16 §3: a compression lattice too tall to drop whole (the 11,000-star study bed, or
/// here 12 slender stars in a 200 mm cylinder) was refused by `--lammps-deck`, since aggfab
/// releases it layer by layer as the bed lands (dem::scene::release) and a deck fixed every
/// insertion in advance. The deck now holds back the layers aggfab holds back at t = 0 (the
/// data file has aggfab's bodies at t = 0, lowered where aggfab lowers them: the planner's unit
/// test), one data file per held layer, and a script that releases each by aggfab's rule.
#[test]
fn a_staged_compression_deck_holds_back_the_layers_aggfab_holds_back() {
    let (req, p, release_s) = staged_scene();
    let deck = deck_of(&p, Fidelity::Standard, SpheresPerCapsule::Auto, req.seed).unwrap();
    let lammps::plan::Protocol::Compress {
        release: Some(r), ..
    } = &deck.plan.protocol
    else {
        panic!("not a staged compression: {:?}", deck.plan.protocol)
    };
    let at_start = release_s.iter().filter(|&&t| t == 0.0).count();
    assert!(at_start >= 1 && at_start < 12, "{release_s:?}");
    assert_eq!(deck.plan.batches.len(), 1);
    assert_eq!(deck.plan.batches[0].count, at_start, "one star per layer");
    assert_eq!(r.layers.len(), release_s.len() - at_start);
    assert_eq!(release_s.len(), 12, "aggfab released every layer");
    let dir = temp_dir("staged-deck");
    write_deck(&dir, &deck, &[]).unwrap();
    let script = std::fs::read_to_string(dir.join("in.aggfab")).unwrap();
    for k in 1..=r.layers.len() {
        let f = format!("batches/batch_{k:04}.data");
        assert!(dir.join(&f).is_file(), "{f}");
        assert_eq!(
            script
                .matches(&format!("read_data       {f} add append shift"))
                .count(),
            1,
            "{f}"
        );
    }
    // The box starts at the bodies present, not at the 0.9 m lattice.
    assert!(deck.box_m[2][1] < 0.5 * r.lattice_top_m, "{:?}", deck.box_m);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The staged deck under `mpirun -np 2`: every held layer is released (the script prints each
/// release), in order, at times close to aggfab's own run of the scene, and the bed comes back
/// whole, in the cylinder and settled. The engines differ (glued spheres against capsules), so
/// the release times are compared with a tolerance: each layer waits for the one below to
/// land, and a landing is the contact law's, which both run.
#[test]
fn a_staged_compression_deck_releases_its_layers_under_mpi_as_aggfab_does() {
    if !on_path("lmp") || !on_path("mpirun") {
        println!("skipped: lmp or mpirun is not on PATH (LAMMPS is not installed)");
        return;
    }
    let (req, p, release_s) = staged_scene();
    let deck = deck_of(&p, Fidelity::Standard, SpheresPerCapsule::Auto, req.seed).unwrap();
    let dir = temp_dir("staged-mpi");
    write_deck(&dir, &deck, &[]).unwrap();
    let lmp_s = run_lammps_np2(&dir);
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    let lammps_s: Vec<f64> = log
        .lines()
        .filter(|l| l.starts_with("aggfab-release layer"))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            w[6].parse().unwrap()
        })
        .collect();
    let held: Vec<f64> = release_s.iter().copied().filter(|&t| t > 0.0).collect();
    println!("staged release, 12 stars: aggfab {held:?}, LAMMPS {lammps_s:?} ({lmp_s:.1} s)");
    assert_eq!(lammps_s.len(), held.len(), "every held layer released once");
    assert!(lammps_s.windows(2).all(|w| w[0] <= w[1]), "{lammps_s:?}");
    // Measured (2026-12-25): the first the same to 1e-14 (a star's free fall onto the floor,
    // read on the same 20-step check grid), the others within 2.8 % (0.4569 s against
    // 0.4697 s for the fifth: landings on the bed, glued spheres against capsules).
    let check_s = 20.0 * deck.plan.dt_s;
    assert!((lammps_s[0] - held[0]).abs() <= check_s, "{lammps_s:?}");
    for (k, (a, l)) in held.iter().zip(&lammps_s).enumerate() {
        assert!(
            (l - a).abs() <= 0.1 * a,
            "layer {k} of the held ones: aggfab {a:.4} s, LAMMPS {l:.4} s"
        );
    }
    let im = import(&dir).unwrap();
    assert_eq!(im.report.bodies, 12);
    assert!(im.report.settled, "{:?}", im.report);
    assert_bodies_inside(&im.packing, lattice_top_m(&deck));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The top of a staged deck's lattice, m: no body of a compression goes higher.
fn lattice_top_m(deck: &lammps::Deck) -> f64 {
    match &deck.plan.protocol {
        lammps::plan::Protocol::Compress {
            release: Some(r), ..
        } => r.lattice_top_m,
        p => panic!("not a staged compression: {p:?}"),
    }
}
