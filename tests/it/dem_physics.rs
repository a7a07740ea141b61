//! DEM physics with analytic answers (issue 4 "Must show"): restitution, momentum, energy,
//! free rotation, resting force; plus determinism and "a run models only what it needs".

use aggfab::dem::law::{ContactLaw, eta_for_restitution_clamped, restitution_linear};
use aggfab::dem::sim::{BLOWUP_OVERLAP_FRACTION, Integrator, Sim, SimParams};
use aggfab::dem::{BodyTemplate, Quat, Vec3, Wall};
use aggfab::geometry::{Capsule, Resolution, Shape, ShapeKind};

fn sphere(dp_mm: f64) -> BodyTemplate {
    let s = Shape::build(ShapeKind::Sphere, 1.0, dp_mm).unwrap();
    BodyTemplate::from_shape(&s, 1000.0, Resolution::Standard).unwrap()
}

fn rod(length_mm: f64, dp_mm: f64) -> BodyTemplate {
    let h = 0.5 * (length_mm - dp_mm);
    let c = Capsule::new(
        aggfab::geometry::Vec3::new(-h, 0.0, 0.0),
        aggfab::geometry::Vec3::new(h, 0.0, 0.0),
        0.5 * dp_mm,
    );
    BodyTemplate::from_capsules("rod", &[c], 1000.0, Resolution::Standard).unwrap()
}

fn tetrapod() -> BodyTemplate {
    let s = Shape::build(ShapeKind::Tetrapod, 4.5, 4.0).unwrap();
    BodyTemplate::from_shape(&s, 1000.0, Resolution::Standard).unwrap()
}

fn floor() -> Wall {
    Wall::Plane {
        point_m: Vec3::zeros(),
        normal: Vec3::z(),
        velocity_m_per_s: Vec3::zeros(),
    }
}

fn params(law: ContactLaw, dt: f64, g: f64, integrator: Integrator) -> SimParams {
    SimParams {
        law,
        dt_s: dt,
        gravity_m_per_s2: Vec3::new(0.0, 0.0, -g),
        integrator,
        skin_m: 1e-3,
        blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
        merge_contacts: true,
        dashpot_velocity: Default::default(),
    }
}

/// Drops a sphere on the floor and returns the measured restitution of its first bounce, from
/// the speeds at the moment the sphere touches (z = r) before and after, using the exact
/// free-flight relation v² = v_i² + 2 g (z_i − r).
fn bounce(eta_n: f64, integrator: Integrator) -> f64 {
    let t = sphere(11.19);
    let r = t.capsules[0].radius_m;
    let law = ContactLaw {
        eta_n,
        ..ContactLaw::SPEC_POUR
    };
    let tcol = law.tcol_s(t.mass_kg);
    let g = 9.81;
    let mut sim = Sim::new(
        params(law, tcol / 200.0, g, integrator),
        vec![t],
        vec![floor()],
    )
    .unwrap();
    sim.add_body(
        0,
        1.0,
        Vec3::new(0.0, 0.0, r + 0.3),
        Quat::IDENTITY,
        Vec3::zeros(),
        Vec3::zeros(),
    )
    .unwrap();
    let speed_at_contact = |z: f64, vz: f64| (vz * vz + 2.0 * g * (z - r)).sqrt();
    let mut v_in = None;
    let mut prev = (sim.position(0).z, sim.velocity(0).z);
    loop {
        sim.step().unwrap();
        let (z, vz) = (sim.position(0).z, sim.velocity(0).z);
        if v_in.is_none() && z < r {
            v_in = Some(speed_at_contact(prev.0, prev.1));
        }
        if v_in.is_some() && z > r && vz > 0.0 {
            return speed_at_contact(z, vz) / v_in.unwrap();
        }
        prev = (z, vz);
        assert!(sim.time_s() < 2.0, "no bounce");
    }
}

#[test]
fn dropped_sphere_bounces_with_the_restitution_of_the_law() {
    // SPEC §4: ηn 0.35. The law as written floors Fn at 0, whose exact restitution is 0.404
    // (law::restitution_clamped); SPEC's formula exp(−πη/√(1−η²)) = 0.309 holds for a dashpot
    // that may pull. Both integrators within 2 % of the exact value of the implemented law.
    let law = ContactLaw::SPEC_POUR;
    for integ in [Integrator::Verlet, Integrator::Ab3] {
        let e = bounce(0.35, integ);
        let want = law.restitution_effective();
        assert!((e / want - 1.0).abs() < 0.02, "{integ:?}: e {e} vs {want}");
    }
    // Light damping: SPEC's formula and the floored law agree; the bounce matches both to 2 %.
    let e = bounce(0.05, Integrator::Verlet);
    assert!((e / restitution_linear(0.05) - 1.0).abs() < 0.02, "e {e}");
    // A profile's `restitution = 0.3` solves ηn for the floored law: the bounce is 0.3.
    let eta = eta_for_restitution_clamped(0.3);
    let e = bounce(eta, Integrator::Verlet);
    assert!((e / 0.3 - 1.0).abs() < 0.02, "e {e} with eta {eta}");
}

fn momentum(sim: &Sim) -> (Vec3, Vec3) {
    let mut p = Vec3::zeros();
    let mut l = Vec3::zeros();
    for i in 0..sim.n_bodies() {
        let mv = sim.velocity(i) * sim.mass(i);
        p += mv;
        l += sim.position(i).cross(&mv) + sim.angular_momentum(i);
    }
    (p, l)
}

#[test]
fn capsule_collisions_conserve_momentum() {
    // No gravity, no walls, friction on: head-on (along the axes), side-on (crossed) and
    // parallel collisions. Linear momentum is conserved to round-off (pair forces are equal and
    // opposite by construction). Angular momentum about the origin, relative to m·|v|·L: Verlet
    // to 1e-9 (measured ~1e-12: kick–rotate–kick keeps it up to round-off); AB3 to 1e-2 (a
    // multistep method extrapolates the force history across the impact; measured ~6e-4).
    let t = rod(20.0, 4.0);
    let law = ContactLaw::SPEC_POUR;
    let dt = law.tcol_s(0.5 * t.mass_kg) / 20.0;
    let tilt = Quat::from_axis_angle(&Vec3::new(0.3, 0.5, 0.8).normalize(), 0.2);
    let cases: [(&str, Vec3, Quat, Quat); 3] = [
        ("head-on", Vec3::new(0.0205, 0.0, 0.0), Quat::IDENTITY, tilt),
        (
            "side-on",
            Vec3::new(0.0, 0.0045, 0.003),
            Quat::IDENTITY,
            Quat::from_axis_angle(&Vec3::z(), 1.2),
        ),
        (
            "parallel",
            Vec3::new(0.004, 0.0045, 0.0),
            Quat::IDENTITY,
            Quat::from_axis_angle(&Vec3::z(), 0.01),
        ),
    ];
    for (name, offset, q1, q2) in cases {
        for integ in [Integrator::Verlet, Integrator::Ab3] {
            let mut sim = Sim::new(params(law, dt, 0.0, integ), vec![t.clone()], vec![]).unwrap();
            let v = offset.normalize() * 0.5;
            sim.add_body(0, 1.0, Vec3::zeros(), q1, v, Vec3::new(0.0, 0.0, 3.0))
                .unwrap();
            sim.add_body(0, 1.0, offset, q2, -v, Vec3::new(1.0, 0.0, 0.0))
                .unwrap();
            let (p0, l0) = momentum(&sim);
            let mut touched = false;
            for _ in 0..20_000 {
                sim.step().unwrap();
                touched |= sim.last.pair_contacts > 0;
            }
            assert!(touched, "{name}: no contact");
            assert_eq!(sim.last.pair_contacts, 0, "{name}: still touching");
            let (p1, l1) = momentum(&sim);
            let scale = t.mass_kg * 0.5;
            assert!(
                (p1 - p0).norm() < 1e-14 * scale,
                "{name} {integ:?}: Δp {:e}",
                (p1 - p0).norm()
            );
            // Scale: the orbital angular momentum of the approach, m·|v|·L.
            let lscale = scale * 0.02;
            let rel = (l1 - l0).norm() / lscale;
            let tol = if integ == Integrator::Verlet {
                1e-9
            } else {
                1e-2
            };
            assert!(rel < tol, "{name} {integ:?}: ΔL/(m v L) {rel:e}");
        }
    }
}

/// Total energy: kinetic + potential + elastic, at one time level.
fn energy(sim: &Sim) -> f64 {
    sim.last.kinetic_j + sim.last.potential_j + sim.last.elastic_j
}

#[test]
fn frictionless_elastic_runs_conserve_energy() {
    // ηn = 0, μ = 0: the only forces are springs and gravity. 10⁵ steps at dt = tcol/20 of a
    // cylinder with spheres and rods bouncing: |ΔE|/E < 1 % for Verlet. AB3 is dissipative on
    // oscillations (its error constant damps them): it must only lose energy, and the bound is
    // reported by the benchmark.
    let law = ContactLaw {
        eta_n: 0.0,
        eta_t: 0.0,
        mu: 0.0,
        mu_wall: 0.0,
        ..ContactLaw::SPEC_POUR
    };
    let s = sphere(8.0);
    let r = rod(16.0, 5.0);
    let dt = law.tcol_s(0.5 * s.mass_kg) / 20.0;
    let walls = vec![
        floor(),
        Wall::Cylinder {
            center_x_m: 0.0,
            center_y_m: 0.0,
            radius_m: 0.03,
        },
    ];
    for integ in [Integrator::Verlet, Integrator::Ab3] {
        let mut sim = Sim::new(
            params(law, dt, 9.81, integ),
            vec![s.clone(), r.clone()],
            walls.clone(),
        )
        .unwrap();
        assert_eq!(sim.history_slots(), 0);
        for k in 0..12 {
            let a = k as f64 * 0.9;
            let x = Vec3::new(0.012 * a.cos(), 0.012 * a.sin(), 0.01 + 0.012 * k as f64);
            let q = Quat::uniform((0.07 * k as f64) % 1.0, 0.37, 0.77);
            let v = Vec3::new(0.3 * a.sin(), -0.2 * a.cos(), 0.1);
            sim.add_body(k % 2, 1.0, x, q, v, Vec3::new(2.0, -1.0, 0.5))
                .unwrap();
        }
        sim.step().unwrap();
        let e0 = energy(&sim);
        let mut worst: f64 = 0.0;
        let mut contacts = 0u64;
        for _ in 0..100_000 {
            sim.step().unwrap();
            let e = energy(&sim);
            assert!(e.is_finite());
            worst = worst.max((e - e0).abs() / e0);
            contacts += (sim.last.pair_contacts + sim.last.wall_contacts) as u64;
        }
        assert!(contacts > 10_000, "too few contact-steps: {contacts}");
        let drift = (energy(&sim) - e0) / e0;
        match integ {
            Integrator::Verlet => assert!(worst < 0.01, "Verlet: max |ΔE|/E {worst}"),
            Integrator::Ab3 => assert!(drift < 1e-3, "AB3 must not gain energy: {drift}"),
        }
    }
}

#[test]
fn spinning_rod_keeps_unit_quaternion_and_angular_momentum() {
    // A free rod (symmetric top) spun about a tilted axis precesses; with no torque its world
    // angular momentum is constant and |q| = 1. 10⁴ steps.
    let t = rod(30.0, 3.0);
    let law = ContactLaw::SPEC_POUR;
    for integ in [Integrator::Verlet, Integrator::Ab3] {
        let mut sim = Sim::new(params(law, 1e-5, 0.0, integ), vec![t.clone()], vec![]).unwrap();
        sim.add_body(
            0,
            1.0,
            Vec3::zeros(),
            Quat::IDENTITY,
            Vec3::zeros(),
            Vec3::new(40.0, 25.0, -10.0),
        )
        .unwrap();
        sim.step().unwrap();
        let l0 = sim.angular_momentum(0);
        let ke0 = sim.last.kinetic_j;
        for _ in 0..10_000 {
            sim.step().unwrap();
            let q = sim.orientation(0);
            assert!(
                (q.norm() - 1.0).abs() < 1e-14,
                "{integ:?}: |q| = {}",
                q.norm()
            );
        }
        let dl = (sim.angular_momentum(0) - l0).norm() / l0.norm();
        assert!(dl < 1e-13, "{integ:?}: ΔL/L {dl:e}");
        let dke = (sim.last.kinetic_j - ke0).abs() / ke0;
        assert!(dke < 1e-4, "{integ:?}: rotational energy drift {dke:e}");
    }
}

#[test]
fn bodies_at_rest_on_the_floor_carry_their_weight() {
    // A sphere, a lying rod and a tetrapod settle on the floor: the floor force equals m·g
    // (static balance), to 1e-6; so does the sum of the contact records' normal forces.
    let law = ContactLaw::SPEC_POUR;
    for (name, t) in [
        ("sphere", sphere(11.19)),
        ("rod", rod(20.0, 4.0)),
        ("tetrapod", tetrapod()),
    ] {
        let dt = law.tcol_s(0.5 * t.mass_kg) / 20.0;
        let mg = t.mass_kg * 9.81;
        let mut sim = Sim::new(
            params(law, dt, 9.81, Integrator::Verlet),
            vec![t.clone()],
            vec![floor()],
        )
        .unwrap();
        sim.add_body(
            0,
            1.0,
            Vec3::new(0.0, 0.0, t.bounding_radius_m + 1e-3),
            Quat::uniform(0.2, 0.4, 0.6),
            Vec3::zeros(),
            Vec3::zeros(),
        )
        .unwrap();
        while sim.time_s() < 1.5 {
            sim.step().unwrap();
        }
        let f = -sim.last.wall_force_n[0].z;
        assert!(
            (f / mg - 1.0).abs() < 1e-6,
            "{name}: floor force {f} vs m·g {mg}"
        );
        let fz: f64 = sim
            .contacts()
            .iter()
            .map(|c| c.fn_n * c.normal.z + c.ft_n.z)
            .sum();
        assert!(
            (fz / mg - 1.0).abs() < 1e-6,
            "{name}: contact records {fz} vs {mg}"
        );
    }
}

/// Site `k` of a square lattice of `side` × `side` columns centred on the axis, `spacing_m`
/// apart, layers from `z0_m` every `dz_m`.
fn lattice_site(k: usize, side: usize, spacing_m: f64, z0_m: f64, dz_m: f64) -> Vec3 {
    let (i, j, l) = (k % side, (k / side) % side, k / (side * side));
    let half = 0.5 * (side - 1) as f64 * spacing_m;
    Vec3::new(
        -half + spacing_m * i as f64,
        -half + spacing_m * j as f64,
        z0_m + dz_m * l as f64,
    )
}

fn little_pile(threads: usize, skin: f64, law: ContactLaw, steps: usize) -> Sim {
    little_pile_with(threads, skin, law, steps, true)
}

fn little_pile_with(
    threads: usize,
    skin: f64,
    law: ContactLaw,
    steps: usize,
    partial_refresh: bool,
) -> Sim {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let t = tetrapod();
        let s = sphere(6.0);
        let dt = 2e-5;
        let walls = vec![
            floor(),
            Wall::Cylinder {
                center_x_m: 0.0,
                center_y_m: 0.0,
                radius_m: 0.13,
            },
        ];
        let mut p = params(law, dt, 9.81, Integrator::Verlet);
        p.skin_m = skin;
        let mut sim = Sim::new(p, vec![t, s], walls).unwrap();
        sim.set_partial_refresh(partial_refresh);
        add_lattice(&mut sim, 300, 2, (0.035, 0.018, 0.035), Vec3::zeros());
        for _ in 0..steps {
            sim.step().unwrap();
        }
        sim
    })
}

/// `n` bodies on a lattice of 5 × 5 per layer (`(spacing, z0, dz)`, m), templates taken in
/// turn from the first `kinds`, turned each its own way, drifting at 0.1 m/s in x and −0.05
/// in y, spinning at `w`, rad/s.
fn add_lattice(sim: &mut Sim, n: usize, kinds: usize, (spacing, z0, dz): (f64, f64, f64), w: Vec3) {
    for k in 0..n {
        let x = lattice_site(k, 5, spacing, z0, dz);
        sim.add_body(
            k % kinds,
            1.0,
            x,
            Quat::uniform((k as f64 * 0.618) % 1.0, 0.3, 0.9),
            Vec3::new(0.1, -0.05, 0.0),
            w,
        )
        .unwrap();
    }
}

fn same_bits(a: &Sim, b: &Sim) -> bool {
    (0..a.n_bodies()).all(|i| {
        let (pa, pb) = (a.position(i), b.position(i));
        let (qa, qb) = (a.orientation(i), b.orientation(i));
        pa.iter()
            .zip(pb.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
            && [qa.w, qa.x, qa.y, qa.z]
                .iter()
                .zip([qb.w, qb.x, qb.y, qb.z].iter())
                .all(|(x, y)| x.to_bits() == y.to_bits())
    })
}

#[test]
fn results_do_not_depend_on_threads_or_neighbour_list_rebuilds() {
    // 300 tetrapods and spheres falling into a pile, 20000 steps: bit-identical on 1 and 2
    // threads, and with a skin of 1 mm or 3 mm (the list is rebuilt at different steps).
    let law = ContactLaw::SPEC_POUR;
    let a = little_pile(1, 1e-3, law, 20000);
    let b = little_pile(2, 1e-3, law, 20000);
    let c = little_pile(2, 3e-3, law, 20000);
    assert!(
        a.last.pair_contacts > 50,
        "the pile must be touching: {}",
        a.last.pair_contacts
    );
    assert_ne!(a.neighbor_builds(), c.neighbor_builds());
    assert!(same_bits(&a, &b), "1 vs 2 threads differ");
    assert!(same_bits(&a, &c), "skin 1 vs 3 mm differ");
}

#[test]
fn partial_list_refreshes_give_the_whole_rebuilds_bits() {
    // The same pile with every rebuild whole, and with refreshes of only the capsules that
    // moved (NeighborList::refresh): bit for bit, on 2 threads and with a wide skin too; the
    // refreshes must have happened for this to test anything.
    let law = ContactLaw::SPEC_POUR;
    for (threads, skin) in [(1, 1e-3), (2, 3e-3)] {
        let whole = little_pile_with(threads, skin, law, 20000, false);
        let part = little_pile_with(threads, skin, law, 20000, true);
        assert!(
            whole.last.pair_contacts > 50,
            "the pile must be touching: {}",
            whole.last.pair_contacts
        );
        assert_eq!(whole.neighbor_refreshes(), 0);
        assert!(
            part.neighbor_refreshes() * 4 > part.neighbor_builds(),
            "skin {skin}: only {} of {} builds were refreshes",
            part.neighbor_refreshes(),
            part.neighbor_builds()
        );
        assert!(
            same_bits(&whole, &part),
            "skin {skin}: refreshes change the bits"
        );
    }
}

/// A pile of near-spheres (AR 1.1 tetrapods: short capsules, rejected by their centres), long
/// tetrapods (AR 4.5: rejected by their axes) and spheres (by their centres) falling through
/// 3 mm of skin, so that pairs are listed long before they touch, with the pair skip on or off;
/// `sleep`: sleeping on from the first step to the second of the pair (the SPEC pour's
/// thresholds), and the most bodies asleep at once.
fn gap_pile(threads: usize, skip: bool, steps: usize) -> (Sim, u64) {
    let (sim, _, listed) = gap_pile_sleeping(threads, skip, steps, None);
    (sim, listed)
}

/// The pile, its most bodies asleep at once, and its listed pairs summed over the steps (the
/// list a step's pair pass used is the one the step leaves).
fn gap_pile_sleeping(
    threads: usize,
    skip: bool,
    steps: usize,
    sleep: Option<(usize, usize)>,
) -> (Sim, usize, u64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let near = {
            let s = Shape::build(ShapeKind::Tetrapod, 1.1, 8.0).unwrap();
            BodyTemplate::from_shape(&s, 1000.0, Resolution::Standard).unwrap()
        };
        let walls = vec![
            floor(),
            Wall::Cylinder {
                center_x_m: 0.0,
                center_y_m: 0.0,
                radius_m: 0.1,
            },
        ];
        let mut p = params(ContactLaw::SPEC_POUR, 2e-5, 9.81, Integrator::Verlet);
        p.skin_m = 3e-3;
        let mut sim = Sim::new(p, vec![near, tetrapod(), sphere(6.0)], walls).unwrap();
        sim.set_gap_skip(skip);
        add_lattice(
            &mut sim,
            180,
            3,
            (0.03, 0.015, 0.03),
            Vec3::new(0.0, 3.0, -2.0),
        );
        let mut most_asleep = 0;
        let mut listed = 0u64;
        for step in 0..steps {
            if let Some((on, off)) = sleep {
                if step == on {
                    sim.set_sleep(Some(aggfab::dem::sim::SleepParams {
                        speed_m_per_s: 1e-3,
                        force_ratio: 0.05,
                        quiet_s: 0.02,
                        wake_factor: 4.0,
                    }));
                } else if step == off {
                    sim.set_sleep(None);
                }
            }
            sim.step().unwrap();
            listed += sim.listed_pairs() as u64;
            most_asleep = most_asleep.max(sim.n_asleep());
        }
        (sim, most_asleep, listed)
    })
}

#[test]
fn skipping_pairs_apart_keeps_the_bits_when_sleeping_starts_and_stops() {
    // With the skip, a scene without sleeping fills only the touching pairs' slots
    // (Sim::filled); sleeping needs every slot true (its frozen pairs keep theirs), so
    // turning it on and off converts the slots. The same pile with the skip off (every slot
    // always true) is the reference, bit for bit; bodies must have slept for this to test
    // the frozen slots.
    let (off, asleep_off, _) = gap_pile_sleeping(2, false, 30000, Some((14000, 26000)));
    let (on, asleep_on, _) = gap_pile_sleeping(2, true, 30000, Some((14000, 26000)));
    assert!(asleep_off > 10, "only {asleep_off} bodies slept");
    assert_eq!(asleep_off, asleep_on);
    assert!(on.pairs_skipped() > 0);
    assert!(
        same_bits(&off, &on),
        "the slots' conversion changes the bits"
    );
}

#[test]
fn skipping_pairs_apart_by_more_than_their_bodies_travelled_keeps_the_bits() {
    // The skip (NeighborList::gap_until) leaves out only pairs that cannot touch yet, whose
    // slots and springs are the zeros their last evaluation wrote: positions and orientations
    // bit for bit with it on and off, on 1 and 2 threads. It must have skipped most
    // evaluations of this pile (its listed pairs are mostly apart: 95 % of the listed
    // pair-steps were skipped when this was written) for this to test anything; the counters
    // are the listed pairs summed step by step, and the same on any thread count.
    let steps = 15000;
    let (off, _) = gap_pile(1, false, steps);
    assert!(
        off.last.pair_contacts > 50,
        "the pile must be touching: {}",
        off.last.pair_contacts
    );
    assert_eq!(off.pairs_skipped(), 0);
    let mut skipped_1 = None;
    for threads in [1, 2] {
        let (on, evaluations) = gap_pile(threads, true, steps);
        assert_eq!(on.pair_steps_listed(), evaluations, "{threads} threads");
        assert!(
            on.pairs_skipped() * 5 > evaluations * 4,
            "{threads} threads: only {} of {evaluations} listed pair-steps skipped",
            on.pairs_skipped()
        );
        assert_eq!(
            *skipped_1.get_or_insert(on.pairs_skipped()),
            on.pairs_skipped(),
            "the skip depends on the thread count"
        );
        assert!(
            same_bits(&off, &on),
            "{threads} threads: the skip changes the bits"
        );
    }
}

#[test]
fn the_four_lane_sphere_kernel_gives_the_scalar_kernels_bits() {
    // 250 spheres of three sizes (so three masses) poured into a pile with the SPEC pour's
    // friction, 15000 steps, with the four-lane pair kernel and with the scalar one: positions,
    // velocities and the elastic energy bit for bit (dem::sim::pairs_x4: the same operations
    // per lane).
    let (a, b, lanes_used) = lane_pile(15000, None);
    if !lanes_used {
        eprintln!("no AVX here: both runs took the scalar kernel");
    }
    assert!(
        a.last.pair_contacts > 200,
        "the pile must be touching: {}",
        a.last.pair_contacts
    );
    assert_same_motion(&a, &b);
}

#[test]
fn the_four_lane_kernel_gives_the_scalar_bits_with_sleepers_too() {
    // The same pile with sleeping on, long enough for part of it to sleep: the kernel takes
    // the groups of four where nobody sleeps, the scalar path the rest (frozen pairs kept).
    // The built-in profiles' thresholds (profiles/scenes/pour.toml).
    let sleep = aggfab::dem::sim::SleepParams {
        speed_m_per_s: 1e-3,
        force_ratio: 0.05,
        quiet_s: 0.02,
        wake_factor: 4.0,
    };
    let (a, b, _) = lane_pile(40000, Some(sleep));
    let asleep = a.n_asleep();
    assert!(
        asleep > 20,
        "only {asleep} of 250 asleep: the frozen path is not exercised"
    );
    assert!(
        asleep < 240,
        "{asleep} of 250 asleep: the kernel is not exercised"
    );
    assert_eq!(asleep, b.n_asleep());
    assert_same_motion(&a, &b);
}

/// Positions, velocities and elastic energy of two runs, bit for bit.
fn assert_same_motion(a: &Sim, b: &Sim) {
    assert!(same_bits(a, b), "four-lane and scalar kernels differ");
    for i in 0..a.n_bodies() {
        let (va, vb) = (a.velocity(i), b.velocity(i));
        assert!(
            va.iter()
                .zip(vb.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "body {i}: velocity {va:?} vs {vb:?}"
        );
    }
    assert_eq!(a.last.elastic_j.to_bits(), b.last.elastic_j.to_bits());
}

/// 250 spheres of three sizes poured into a pile for `steps`, with the four-lane kernel and
/// with the scalar one; whether the lanes ran (AVX).
fn lane_pile(steps: usize, sleep: Option<aggfab::dem::sim::SleepParams>) -> (Sim, Sim, bool) {
    let run = |lanes: bool| {
        let s = [sphere(5.0), sphere(6.0), sphere(7.0)];
        let walls = vec![
            floor(),
            Wall::Cylinder {
                center_x_m: 0.0,
                center_y_m: 0.0,
                radius_m: 0.05,
            },
        ];
        let p = params(ContactLaw::SPEC_POUR, 2e-5, 9.81, Integrator::Verlet);
        let mut sim = Sim::new(p, s.to_vec(), walls).unwrap();
        let used = sim.set_lane_kernel(lanes);
        sim.set_sleep(sleep);
        for k in 0..250 {
            let x = lattice_site(k, 7, 0.0095, 0.006, 0.011);
            sim.add_body(
                k % 3,
                1.0,
                x,
                Quat::IDENTITY,
                Vec3::new(0.2 * ((k % 5) as f64 - 2.0), 0.1, -0.3),
                Vec3::zeros(),
            )
            .unwrap();
        }
        for _ in 0..steps {
            sim.step().unwrap();
        }
        (sim, used)
    };
    let (a, used) = run(true);
    let (b, _) = run(false);
    (a, b, used)
}

#[test]
fn a_run_models_only_what_its_scene_requires() {
    let s = sphere(5.0);
    let t = tetrapod();
    let frictionless = ContactLaw {
        mu: 0.0,
        mu_wall: 0.0,
        ..ContactLaw::SPEC_POUR
    };
    let sim = Sim::new(
        params(frictionless, 1e-5, 9.81, Integrator::Verlet),
        vec![s.clone()],
        vec![floor()],
    )
    .unwrap();
    let f = sim.features;
    assert!(
        !f.rotation && !f.orientation && !f.pair_tangential_history && !f.wall_tangential_history
    );
    // Frictional spheres need spin (tangential forces make torque) but no orientation.
    let sim = Sim::new(
        params(ContactLaw::SPEC_POUR, 1e-5, 9.81, Integrator::Verlet),
        vec![s.clone()],
        vec![floor()],
    )
    .unwrap();
    assert!(
        sim.features.rotation && !sim.features.orientation && sim.features.pair_tangential_history
    );
    // Clusters need orientations; wall μ = 0 (compression scene) has no wall springs.
    let sim = Sim::new(
        params(ContactLaw::SPEC_COMPRESS, 2e-6, 9.81, Integrator::Verlet),
        vec![t],
        vec![floor()],
    )
    .unwrap();
    assert!(
        sim.features.orientation
            && sim.features.pair_tangential_history
            && !sim.features.wall_tangential_history
    );
    // A frictionless pile: no history is stored and no body spins.
    let pile = little_pile(1, 1e-3, frictionless, 2000);
    assert_eq!(pile.history_slots(), 0);
    for i in (0..pile.n_bodies()).filter(|i| i % 2 == 1) {
        assert_eq!(
            pile.orientation(i),
            Quat::IDENTITY,
            "sphere {i} has no orientation"
        );
    }
    let pile = little_pile(1, 1e-3, ContactLaw::SPEC_POUR, 2000);
    assert!(pile.history_slots() > 0);
}

#[test]
fn blow_ups_are_reported_with_cause_and_fix() {
    // A far too large time step: two spheres meet head-on and the run stops with a numerical
    // error (overlap or energy rise), never NaN output.
    let t = sphere(10.0);
    let law = ContactLaw {
        eta_n: 0.0,
        ..ContactLaw::SPEC_POUR
    };
    let dt = law.tcol_s(0.5 * t.mass_kg) * 3.0;
    let mut sim = Sim::new(
        params(law, dt, 0.0, Integrator::Verlet),
        vec![t.clone()],
        vec![],
    )
    .unwrap();
    sim.add_body(
        0,
        1.0,
        Vec3::zeros(),
        Quat::IDENTITY,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::zeros(),
    )
    .unwrap();
    sim.add_body(
        0,
        1.0,
        Vec3::new(0.011, 0.0, 0.0),
        Quat::IDENTITY,
        Vec3::new(-2.0, 0.0, 0.0),
        Vec3::zeros(),
    )
    .unwrap();
    let err = (0..1000)
        .find_map(|_| sim.step().and_then(|_| sim.check_energy(0.02)).err())
        .expect("the run must blow up");
    let msg = err.to_string();
    assert_eq!(err.exit_code(), 2);
    assert!(
        msg.contains("fix:") && (msg.contains("overlap") || msg.contains("energy")),
        "{msg}"
    );
    // NaN is refused on input, and named when it appears in the state.
    let mut sim = Sim::new(params(law, 1e-6, 0.0, Integrator::Verlet), vec![t], vec![]).unwrap();
    let v_nan = Vec3::new(f64::NAN, 0.0, 0.0);
    assert!(
        sim.add_body(0, 1.0, Vec3::zeros(), Quat::IDENTITY, v_nan, Vec3::zeros())
            .is_err()
    );
    sim.add_body(
        0,
        1.0,
        Vec3::zeros(),
        Quat::IDENTITY,
        Vec3::zeros(),
        Vec3::zeros(),
    )
    .unwrap();
    let mut state = sim.state();
    state.kin[0].v = v_nan;
    state.bodies[0].v_half = v_nan;
    let mut sim = Sim::from_state(state).unwrap();
    let msg = sim.step().unwrap_err().to_string();
    assert!(msg.contains("NaN"), "{msg}");
}
