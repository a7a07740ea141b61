//! Sleeping of resting bodies (dem::sim::sleep): a body at rest sleeps and holds its load, a
//! load change wakes it, and sleeping keeps the step bit-identical for any thread count,
//! independent of neighbour-list rebuilds, and across a checkpoint resume.

use aggfab::dem::law::ContactLaw;
use aggfab::dem::scene::{Fidelity, SceneConfig, SceneKind};
use aggfab::dem::sim::{BLOWUP_OVERLAP_FRACTION, Integrator, Sim, SimParams, SleepParams};
use aggfab::dem::{BodyTemplate, Quat, Vec3, Wall};
use aggfab::geometry::{Resolution, Shape, ShapeKind};

fn template(kind: ShapeKind, ar: f64, dp_mm: f64) -> BodyTemplate {
    let s = Shape::build(kind, ar, dp_mm).unwrap();
    BodyTemplate::from_shape(&s, 1000.0, Resolution::Standard).unwrap()
}

fn floor(vz: f64) -> Wall {
    Wall::Plane {
        point_m: Vec3::zeros(),
        normal: Vec3::z(),
        velocity_m_per_s: Vec3::new(0.0, 0.0, vz),
    }
}

/// The profile's defaults (profiles/scenes/pour.toml `[sleep]`).
const SLEEP: SleepParams = SleepParams {
    speed_m_per_s: 1e-3,
    force_ratio: 0.05,
    quiet_s: 0.02,
    wake_factor: 4.0,
};

fn params(dt: f64, skin: f64) -> SimParams {
    SimParams {
        law: ContactLaw::SPEC_POUR,
        dt_s: dt,
        gravity_m_per_s2: Vec3::new(0.0, 0.0, -9.81),
        integrator: Integrator::Verlet,
        skin_m: skin,
        blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
        merge_contacts: true,
        dashpot_velocity: Default::default(),
    }
}

fn bits(v: &Vec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

#[test]
fn a_resting_sphere_sleeps_holds_its_weight_and_wakes_when_another_lands_on_it() {
    let t = template(ShapeKind::Sphere, 1.0, 11.19);
    let r = t.bounding_radius_m;
    let mg = t.mass_kg * 9.81;
    let dt = ContactLaw::SPEC_POUR.tcol_s(0.5 * t.mass_kg) / 20.0;
    let mut sim = Sim::new(params(dt, 1e-3), vec![t], vec![floor(0.0)]).unwrap();
    sim.set_sleep(Some(SLEEP));
    sim.add_body(
        0,
        1.0,
        Vec3::new(0.0, 0.0, r + 1e-3),
        Quat::IDENTITY,
        Vec3::zeros(),
        Vec3::zeros(),
    )
    .unwrap();
    while !sim.is_asleep(0) {
        sim.step().unwrap();
        assert!(
            sim.time_s() < 1.5,
            "the sphere did not fall asleep in 1.5 s"
        );
    }
    // Asleep: it does not move, and the floor carries its weight (the frozen wall contact is
    // the one it had at rest: its net force was below force_ratio · m·g).
    let x = bits(&sim.position(0));
    for _ in 0..2000 {
        sim.step().unwrap();
    }
    assert_eq!(bits(&sim.position(0)), x, "a sleeping body moved");
    assert!(sim.is_asleep(0));
    let f = -sim.last.wall_force_n[0].z;
    assert!(
        (f / mg - 1.0).abs() < SLEEP.force_ratio,
        "floor force {f} N vs m·g {mg} N"
    );
    assert_eq!(sim.last.wall_contacts, 1);
    // A second sphere dropped onto it from 5 mm: the landing is a load change.
    sim.add_body(
        0,
        1.0,
        Vec3::new(0.0, 0.0, 3.0 * r + 5e-3),
        Quat::IDENTITY,
        Vec3::zeros(),
        Vec3::zeros(),
    )
    .unwrap();
    let mut woke = false;
    let t_land = sim.time_s();
    while !(sim.is_asleep(0) && sim.is_asleep(1)) {
        sim.step().unwrap();
        woke |= !sim.is_asleep(0);
        assert!(
            sim.time_s() - t_land < 2.0,
            "the two spheres did not fall asleep in 2 s"
        );
    }
    assert!(woke, "the landing did not wake the sleeping sphere");
    let f = -sim.last.wall_force_n[0].z;
    assert!(
        (f / (2.0 * mg) - 1.0).abs() < SLEEP.force_ratio,
        "floor force {f} N vs 2 m·g {} N",
        2.0 * mg
    );
    assert_eq!(
        sim.last.pair_contacts, 1,
        "the frozen pair contact is counted"
    );
    // A moved wall wakes every body.
    sim.set_wall(0, floor(-1e-3));
    assert_eq!(sim.n_asleep(), 0);
}

/// 64 tetrapods and spheres dropped onto the floor of a cylinder, sleeping on.
fn pile(skin: f64) -> Sim {
    let tet = template(ShapeKind::Tetrapod, 4.5, 4.0);
    let sph = template(ShapeKind::Sphere, 1.0, 6.0);
    let walls = vec![
        floor(0.0),
        Wall::Cylinder {
            center_x_m: 0.0,
            center_y_m: 0.0,
            radius_m: 0.1,
        },
    ];
    let mut sim = Sim::new(params(2e-5, skin), vec![tet, sph], walls).unwrap();
    sim.set_sleep(Some(SLEEP));
    for k in 0..64 {
        let (i, j, l) = (k % 4, (k / 4) % 4, k / 16);
        let x = Vec3::new(
            -0.0525 + 0.035 * i as f64,
            -0.0525 + 0.035 * j as f64,
            0.018 + 0.035 * l as f64,
        );
        sim.add_body(
            k % 2,
            1.0,
            x,
            Quat::uniform((k as f64 * 0.618) % 1.0, 0.3, 0.9),
            Vec3::new(0.05, -0.03, 0.0),
            Vec3::zeros(),
        )
        .unwrap();
    }
    sim
}

/// Runs `steps` steps of `sim` on `threads` threads; returns the most bodies asleep at once.
fn run(sim: &mut Sim, threads: usize, steps: usize) -> usize {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut most = 0;
        for _ in 0..steps {
            sim.step().unwrap();
            // The body pass's count (the scene's asleep body-steps) is the bodies' flags.
            assert_eq!(sim.asleep_after_step(), sim.n_asleep());
            most = most.max(sim.n_asleep());
        }
        most
    })
}

fn same_bits(a: &Sim, b: &Sim) -> bool {
    (0..a.n_bodies()).all(|i| {
        let (qa, qb) = (a.orientation(i), b.orientation(i));
        bits(&a.position(i)) == bits(&b.position(i))
            && bits(&a.velocity(i)) == bits(&b.velocity(i))
            && [qa.w, qa.x, qa.y, qa.z].map(f64::to_bits)
                == [qb.w, qb.x, qb.y, qb.z].map(f64::to_bits)
            && a.is_asleep(i) == b.is_asleep(i)
    })
}

#[test]
fn sleeping_keeps_results_independent_of_threads_rebuilds_and_resume() {
    // 1.2 s: the pile lands, rests and mostly sleeps, with bodies waking as neighbours settle.
    let steps = 60_000;
    let mut a = pile(1e-3);
    let most = run(&mut a, 1, steps);
    let mut b = pile(1e-3);
    run(&mut b, 2, steps);
    let mut c = pile(3e-3);
    run(&mut c, 2, steps);
    // Resume: half the run, through the checkpoint form, then the rest.
    let mut d = pile(1e-3);
    run(&mut d, 1, steps / 2);
    let mut d = Sim::from_state(d.state()).unwrap();
    run(&mut d, 2, steps - steps / 2);
    assert!(
        most >= 32 && a.n_asleep() >= 32,
        "the pile must sleep: at most {most} asleep, {} at the end",
        a.n_asleep()
    );
    assert_ne!(a.neighbor_builds(), c.neighbor_builds());
    assert!(same_bits(&a, &b), "1 vs 2 threads differ");
    assert!(same_bits(&a, &c), "skin 1 vs 3 mm differ");
    assert!(same_bits(&a, &d), "a resumed run differs");
}

#[test]
fn sleeping_is_off_by_default_and_auto_is_on_below_paper() {
    // The built-in profiles do not sleep (docs/dem.md: no gain in the SPEC pour); `auto`
    // sleeps at fast and standard only, `on` at every fidelity.
    for kind in [SceneKind::Pour, SceneKind::Compress] {
        let cfg = SceneConfig::spec(kind);
        for f in [Fidelity::Paper, Fidelity::Standard, Fidelity::Fast] {
            assert!(cfg.sleep.params(f).is_none(), "{kind:?} {f:?} sleeps");
        }
    }
    let parse = |t: &str| SceneConfig::parse(t, "test", Some(SceneKind::Pour));
    let auto = parse("[sleep]\nmode = \"auto\"\n").unwrap();
    assert!(auto.sleep.params(Fidelity::Paper).is_none());
    assert_eq!(auto.sleep.params(Fidelity::Fast), Some(SLEEP));
    assert_eq!(auto.sleep.params(Fidelity::Standard), Some(SLEEP));
    let on = parse("[sleep]\nmode = \"on\"\n").unwrap();
    assert_eq!(on.sleep.params(Fidelity::Paper), Some(SLEEP));
    assert!(
        parse("[sleep]\nforce_ratio = 0.0\n").is_err(),
        "force_ratio 0 must be refused"
    );
    assert!(parse("[sleep]\nmode = \"sometimes\"\n").is_err());
}
