//! One physical contact, one spring (issue 12 §1): capsule contacts of one touch are merged.
//! Expected values: static balance (a body at rest on one contact carries m·g, SPEC §4's law
//! with the floor as an infinitely heavy body) and the single-capsule law `Fn = kn/2·δ`.

use aggfab::dem::law::ContactLaw;
use aggfab::dem::sim::{BLOWUP_OVERLAP_FRACTION, Integrator, Sim, SimParams};
use aggfab::dem::{BodyTemplate, Quat, Vec3, Wall};
use aggfab::geometry::{Resolution, Shape, ShapeKind};

fn template(kind: ShapeKind, ar: f64, dp_mm: f64) -> BodyTemplate {
    let s = Shape::build(kind, ar, dp_mm).unwrap();
    BodyTemplate::from_shape(&s, 1000.0, Resolution::Standard).unwrap()
}

fn params(law: ContactLaw, dt: f64, g: f64) -> SimParams {
    SimParams {
        law,
        dt_s: dt,
        gravity_m_per_s2: Vec3::new(0.0, 0.0, -g),
        integrator: Integrator::Verlet,
        skin_m: 1e-3,
        blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
        merge_contacts: true,
        dashpot_velocity: Default::default(),
    }
}

/// Adds a body of template `template` at `x`, unturned and at rest.
fn at_rest(sim: &mut Sim, template: usize, x: Vec3) {
    sim.add_body(
        template,
        1.0,
        x,
        Quat::IDENTITY,
        Vec3::zeros(),
        Vec3::zeros(),
    )
    .unwrap();
}

/// The rotation taking unit `from` onto unit `to`.
fn turn(from: Vec3, to: Vec3) -> Quat {
    let axis = from.cross(&to);
    let s = axis.norm();
    if s < 1e-15 {
        return Quat::IDENTITY;
    }
    Quat::from_axis_angle(&(axis / s), s.atan2(from.dot(&to)))
}

/// The cap centres of a template shared by `n` or more capsules (joints), body frame.
fn joints(t: &BodyTemplate, n: usize) -> Vec<Vec3> {
    let ends: Vec<Vec3> = t.capsules.iter().flat_map(|c| [c.a_m, c.b_m]).collect();
    let mut out: Vec<Vec3> = Vec::new();
    for e in &ends {
        let shared = ends.iter().filter(|f| (*f - e).norm() < 1e-9).count();
        if shared >= n && !out.iter().any(|o| (o - e).norm() < 1e-9) {
            out.push(*e);
        }
    }
    out
}

/// The printed tetrahedron (six 3 mm capsules, 20 mm edge) let down onto the floor on one
/// vertex, its centre of mass straight above it, after 0.3 s (η 0.9: at rest); with contact
/// merging on or off. Returns the simulation, the template and m·g.
fn on_a_vertex(merge: bool) -> (Sim, BodyTemplate, f64) {
    let t = template(ShapeKind::Tetrahedron, 20.0 / 3.0 + 1.0, 3.0);
    let v = joints(&t, 3)[0];
    let q = turn(v.normalize(), -Vec3::z());
    let r = t.capsules[0].radius_m;
    let law = ContactLaw {
        eta_n: 0.9,
        ..ContactLaw::SPEC_POUR
    };
    let dt = law.tcol_s(t.mass_kg) / 40.0;
    let mg = t.mass_kg * 9.81;
    let floor = Wall::Plane {
        point_m: Vec3::zeros(),
        normal: Vec3::z(),
        velocity_m_per_s: Vec3::zeros(),
    };
    let p = SimParams {
        merge_contacts: merge,
        ..params(law, dt, 9.81)
    };
    let mut sim = Sim::new(p, vec![t.clone()], vec![floor]).unwrap();
    // The vertex a hair above the floor, the centre of mass straight above it.
    let x = Vec3::new(0.0, 0.0, v.norm() + r + 1e-5);
    sim.add_body(0, 1.0, x, q, Vec3::zeros(), Vec3::zeros())
        .unwrap();
    while sim.time_s() < 0.3 {
        sim.step().unwrap();
    }
    (sim, t, mg)
}

#[test]
fn tetrahedron_on_a_vertex_is_one_contact_carrying_its_weight() {
    // The printed part (six 3 mm capsules, 20 mm edge) balanced on one vertex, where three
    // capsules share a cap: one floor contact carrying m·g (it was three of m·g/3 each).
    let (sim, t, mg) = on_a_vertex(true);
    let r = t.capsules[0].radius_m;
    let walls: Vec<_> = sim
        .contacts()
        .into_iter()
        .filter(|c| c.wall.is_some())
        .collect();
    assert_eq!(walls.len(), 1, "one physical contact: {walls:?}");
    assert_eq!(sim.last.wall_contacts, 1);
    let fz = walls[0].fn_n * walls[0].normal.z;
    assert!(
        (fz / mg - 1.0).abs() < 1e-6,
        "contact {fz} N against m·g {mg} N"
    );
    let floor_n = -sim.last.wall_force_n[0].z;
    assert!(
        (floor_n / mg - 1.0).abs() < 1e-6,
        "floor {floor_n} N against {mg} N"
    );
    // Still balanced on its vertex (the merge did not tilt it).
    let tip = sim
        .body_capsules(0)
        .iter()
        .flat_map(|c| [c.a, c.b])
        .fold(f64::MAX, |m, p| m.min(p.z));
    assert!((sim.position(0).x.hypot(sim.position(0).y)) < 1e-9 && tip < r);
}

/// The contacts of two bodies of template `t`, body 1 at `x1` with orientation `q1`, body 0
/// at the origin with `q0` (no gravity, nothing moves).
fn pair_records(t: &BodyTemplate, q0: Quat, x1: Vec3, q1: Quat) -> Vec<aggfab::dem::ContactRecord> {
    pair_records_merged(t, q0, x1, q1, true)
}

/// [`pair_records`] with contact merging on or off (`SimParams::merge_contacts`).
fn pair_records_merged(
    t: &BodyTemplate,
    q0: Quat,
    x1: Vec3,
    q1: Quat,
    merge: bool,
) -> Vec<aggfab::dem::ContactRecord> {
    let law = ContactLaw::SPEC_COMPRESS;
    let p = SimParams {
        merge_contacts: merge,
        ..params(law, 1e-7, 0.0)
    };
    let mut sim = Sim::new(p, vec![t.clone()], vec![]).unwrap();
    sim.add_body(0, 1.0, Vec3::zeros(), q0, Vec3::zeros(), Vec3::zeros())
        .unwrap();
    sim.add_body(0, 1.0, x1, q1, Vec3::zeros(), Vec3::zeros())
        .unwrap();
    sim.step().unwrap();
    sim.contacts()
}

/// Two printed tetrahedra vertex to vertex, their cap spheres overlapping by δ = 0.02 dp: body 0
/// at the origin with its vertex along +x, body 1 at `x1` with its vertex along −x. Returns
/// the template, `q0`, `x1`, `q1` and δ.
fn vertex_to_vertex() -> (BodyTemplate, Quat, Vec3, Quat, f64) {
    let t = template(ShapeKind::Tetrahedron, 20.0 / 3.0 + 1.0, 3.0);
    let v = joints(&t, 3)[0];
    let r = t.capsules[0].radius_m;
    let delta = 0.02 * 2.0 * r;
    let q0 = turn(v.normalize(), Vec3::x());
    let q1 = turn(v.normalize(), -Vec3::x());
    let x1 = Vec3::new(2.0 * v.norm() + 2.0 * r - delta, 0.0, 0.0);
    (t, q0, x1, q1, delta)
}

#[test]
fn two_bodies_touching_at_shared_caps_push_like_two_single_capsules() {
    // Two tetrahedra vertex to vertex: 3 × 3 capsule pairs see the same two cap spheres. The
    // merged contact is one spring: Fn = kn/2 · δ, as for two lone spheres of the cap radius.
    let (t, q0, x1, q1, delta) = vertex_to_vertex();
    let r = t.capsules[0].radius_m;
    let recs = pair_records(&t, q0, x1, q1);
    assert_eq!(recs.len(), 1, "{recs:?}");
    // (One step of 0.1 µs has moved the bodies by ~1e-6 δ: compare against the overlap the
    // record reports, and that against δ loosely.)
    let kn_half = 0.5 * ContactLaw::SPEC_COMPRESS.kn_n_per_m;
    let one_spring = |c: &aggfab::dem::ContactRecord| kn_half * c.overlap_m;
    assert!(
        (recs[0].fn_n / one_spring(&recs[0]) - 1.0).abs() < 1e-12,
        "merged {} N against one spring's {} N (nine springs would be 9×)",
        recs[0].fn_n,
        one_spring(&recs[0])
    );
    assert!((recs[0].overlap_m / delta - 1.0).abs() < 1e-4);
    // The same two caps as lone spheres: the same law, one spring.
    let s = template(ShapeKind::Sphere, 1.0, 3.0);
    let rs = pair_records(
        &s,
        Quat::IDENTITY,
        Vec3::new(2.0 * r - delta, 0.0, 0.0),
        Quat::IDENTITY,
    );
    assert_eq!(rs.len(), 1);
    assert!((rs[0].fn_n / one_spring(&rs[0]) - 1.0).abs() < 1e-12);
    assert!((rs[0].fn_n / recs[0].fn_n - 1.0).abs() < 1e-4);
}

#[test]
fn near_spheres_of_short_capsules_touch_once_and_arms_in_a_crotch_twice() {
    // Two AR 1.1 tetrapods (four short capsules each, up to 16 capsule pairs at one touch):
    // one contact. A sphere resting in the crotch between two arms of an AR 4.5 tetrapod
    // touches both arms, normals ~70° apart: two contacts.
    let near = template(ShapeKind::Tetrapod, 1.1, 9.0);
    let q1 = Quat::uniform(0.3, 0.6, 0.9);
    // Closer from the bounding spheres' touch until the surfaces overlap, then 0.1 mm more.
    let mut d = 2.0 * near.bounding_radius_m;
    while pair_records(&near, Quat::IDENTITY, Vec3::new(d, 0.0, 0.0), q1).is_empty() {
        d -= 1e-5;
    }
    let recs = pair_records(&near, Quat::IDENTITY, Vec3::new(d - 1e-4, 0.0, 0.0), q1);
    assert_eq!(recs.len(), 1, "{recs:?}");

    let tp = template(ShapeKind::Tetrapod, 4.5, 4.0);
    let arms: Vec<Vec3> = tp
        .capsules
        .iter()
        .map(|c| {
            let (a, b) = (c.a_m, c.b_m);
            if a.norm() > b.norm() { a } else { b }
        })
        .collect();
    let centre = tp.capsules[0].a_m.norm().min(tp.capsules[0].b_m.norm());
    assert!(centre < 1e-9, "arms meet at the centre of mass");
    let (u0, u1) = (arms[0].normalize(), arms[1].normalize());
    let bis = (u0 + u1).normalize();
    // A sphere of radius R between the two arms, tangent to both axes at distance r + R − δ.
    let r = tp.capsules[0].radius_m;
    let big = 3.0 * r;
    let half = 0.5 * u0.dot(&u1).acos();
    let dist = (r + big - 1e-5) / half.sin();
    let mut sim = Sim::new(
        params(ContactLaw::SPEC_COMPRESS, 1e-7, 0.0),
        vec![
            tp.clone(),
            template(ShapeKind::Sphere, 1.0, 2.0 * big * 1e3),
        ],
        vec![],
    )
    .unwrap();
    at_rest(&mut sim, 0, Vec3::zeros());
    sim.add_body(
        1,
        1.0,
        bis * dist,
        Quat::IDENTITY,
        Vec3::zeros(),
        Vec3::zeros(),
    )
    .unwrap();
    sim.step().unwrap();
    let c = sim.contacts();
    assert_eq!(c.len(), 2, "{c:?}");
    let angle = c[0].normal.dot(&c[1].normal).acos().to_degrees();
    assert!((angle - 70.53).abs() < 1.0, "normals {angle}° apart");
}

#[test]
fn with_merging_off_every_capsule_contact_is_a_spring_of_its_own() {
    // `[contact] merge = false`, for comparing with glued-sphere engines (docs/lammps.md): the
    // vertex-to-vertex touch above is then its 3 × 3 capsule pairs, each a spring kn/2·δ of its
    // own (nine times the merged contact's force in all), and the tetrahedron balanced on a
    // vertex stands on its three capsules' caps, m·g/3 each by symmetry.
    let (t, q0, x1, q1, _) = vertex_to_vertex();
    let merged = pair_records_merged(&t, q0, x1, q1, true);
    let apart = pair_records_merged(&t, q0, x1, q1, false);
    assert_eq!(merged.len(), 1, "{merged:?}");
    assert_eq!(apart.len(), 9, "{apart:?}");
    let kn_half = 0.5 * ContactLaw::SPEC_COMPRESS.kn_n_per_m;
    for c in &apart {
        assert!(
            (c.fn_n / (kn_half * c.overlap_m) - 1.0).abs() < 1e-12,
            "{c:?}"
        );
    }
    // (The nine springs push the bodies apart 9× as fast during the one 0.1 µs step: ~1e-5.)
    let sum: f64 = apart.iter().map(|c| c.fn_n).sum();
    assert!(
        (sum / (9.0 * merged[0].fn_n) - 1.0).abs() < 1e-4,
        "nine springs {sum} N against 9 × the merged {} N",
        merged[0].fn_n
    );

    let (sim, _, mg) = on_a_vertex(false);
    let walls: Vec<_> = sim
        .contacts()
        .into_iter()
        .filter(|c| c.wall.is_some())
        .collect();
    assert_eq!(walls.len(), 3, "three capsule contacts: {walls:?}");
    for c in &walls {
        let fz = c.fn_n * c.normal.z;
        assert!((fz / (mg / 3.0) - 1.0).abs() < 1e-6, "{fz} N against m·g/3");
    }
}

/// Templates: a body of two cap spheres of radius `r_mm` whose centres are `spacing_mm` apart,
/// and a sphere of the same radius.
fn two_lobes_and_a_sphere(spacing_mm: f64, r_mm: f64) -> Vec<BodyTemplate> {
    use aggfab::geometry::Capsule;
    let lobe = |x: f64| Capsule::new(Vec3::new(x, 0.0, 0.0), Vec3::new(x, 0.0, 0.0), r_mm);
    let body = BodyTemplate::from_capsules(
        "lobes",
        &[lobe(-0.5 * spacing_mm), lobe(0.5 * spacing_mm)],
        1000.0,
        Resolution::Standard,
    )
    .unwrap();
    vec![body, template(ShapeKind::Sphere, 1.0, 2.0 * r_mm)]
}

/// A two-lobe body (template 0) at rest at the origin, beside a sphere (template 1) yet to be
/// placed: the simulation, the lobe centres in the world (the template may have turned them
/// into its principal frame), the unit vector along the lobes and one across them.
fn two_lobes_at_rest(templates: Vec<BodyTemplate>) -> (Sim, [Vec3; 2], Vec3, Vec3) {
    let mut sim = Sim::new(
        params(ContactLaw::SPEC_COMPRESS, 1e-7, 0.0),
        templates,
        vec![],
    )
    .unwrap();
    at_rest(&mut sim, 0, Vec3::zeros());
    let caps = sim.body_capsules(0);
    let lobes = [caps[0].a, caps[1].a];
    let along = (lobes[1] - lobes[0]).normalize();
    let up = if along.z.abs() < 0.9 {
        along.cross(&Vec3::z()).cross(&along).normalize()
    } else {
        along.cross(&Vec3::x()).normalize()
    };
    (sim, lobes, along, up)
}

/// A sphere on a "peanut" (two overlapping cap spheres of one body, radius `r`, centres
/// 1.2 r apart): the sphere (same radius) at `x_over_r` × r along the peanut from its waist,
/// its centre 1.99 r from both lobe centres at the waist. Returns the contact records, the
/// lobe centres and the sphere's centre, m.
fn peanut_contacts(x_over_r: f64) -> (Vec<aggfab::dem::ContactRecord>, [Vec3; 2], Vec3) {
    static TEMPLATES: std::sync::OnceLock<Vec<BodyTemplate>> = std::sync::OnceLock::new();
    let r_mm = 3.0;
    let templates = TEMPLATES.get_or_init(|| two_lobes_and_a_sphere(1.2 * r_mm, r_mm));
    let (mut sim, lobes, along, up) = two_lobes_at_rest(templates.clone());
    let r = r_mm * 1e-3;
    let mid = (lobes[0] + lobes[1]) * 0.5;
    let h = ((1.99 * r).powi(2) - (0.6 * r).powi(2)).sqrt();
    let at = mid + along * (x_over_r * r) + up * h;
    at_rest(&mut sim, 1, at);
    sim.step().unwrap();
    (sim.contacts(), lobes, at)
}

#[test]
fn a_sphere_in_the_crease_of_two_caps_feels_a_force_that_turns_smoothly() {
    // Two overlapping caps of one body leave a crease at their waist; a sphere in it touches
    // both (normals 35° apart, points 0.6 r apart: one physical contact). Deepest-wins alone
    // turned the force by 35° between two positions 1e-4 r apart across the tie, and a body
    // pressed into such a crease rattled step to step without end (a loaded bed of AR 1.1
    // tetrapods never came to rest, docs/dem.md). Members in the blend band share the
    // normal. Expected: continuity (the largest turn between neighbouring positions far
    // under the 35° jump), the bisector at the tie, and the deepest member's own normal
    // (lobe centre to sphere centre) outside the band.
    let normal_at = |x: f64| {
        let (c, lobes, at) = peanut_contacts(x);
        assert_eq!(c.len(), 1, "one physical contact at x = {x} r: {c:?}");
        (c[0].normal, lobes, at)
    };
    // ±0.01 r in steps of 1e-4 r: the band is |x| < ~0.004 r here.
    let normals: Vec<Vec3> = (-100..=100).map(|i| normal_at(i as f64 * 1e-4).0).collect();
    let worst = normals
        .windows(2)
        .map(|w| w[0].dot(&w[1]).clamp(-1.0, 1.0).acos().to_degrees())
        .fold(0.0, f64::max);
    assert!(
        worst < 3.0,
        "the normal turned by {worst}° between neighbours"
    );
    let spread = normals[0]
        .dot(&normals[200])
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    assert!(
        spread > 30.0,
        "the sweep crosses the blend band ({spread}°)"
    );
    // At the tie: the bisector of the two lobes' normals.
    let (tie, lobes, at) = normal_at(0.0);
    let bisector = ((at - lobes[0]).normalize() + (at - lobes[1]).normalize()).normalize();
    assert!(
        tie.dot(&bisector) > 1.0 - 1e-9,
        "{tie:?} against {bisector:?}"
    );
    // 0.2 r along, the nearer lobe alone is within reach: its exact normal.
    let (far, lobes, at) = normal_at(0.2);
    let near = if (at - lobes[0]).norm() < (at - lobes[1]).norm() {
        lobes[0]
    } else {
        lobes[1]
    };
    let own = (at - near).normalize();
    assert!(far.dot(&own) > 1.0 - 1e-12, "{far:?} against {own:?}");
}

/// The total force of a sphere (radius r) resting in the waist of a two-lobe body whose lobe
/// centres are `spacing_over_r` × r apart, both lobes 1.99 r from the sphere's centre (a tie),
/// and the number of physical contacts the records give. N, count.
fn waist_force(spacing_over_r: f64) -> (Vec3, usize) {
    let r_mm = 3.0;
    let templates = two_lobes_and_a_sphere(spacing_over_r * r_mm, r_mm);
    let (mut sim, lobes, _, up) = two_lobes_at_rest(templates);
    let r = r_mm * 1e-3;
    let half = 0.5 * (lobes[1] - lobes[0]).norm();
    let at = (lobes[0] + lobes[1]) * 0.5 + up * ((1.99 * r).powi(2) - half * half).sqrt();
    at_rest(&mut sim, 1, at);
    sim.step().unwrap();
    let c = sim.contacts();
    let f = c.iter().map(|c| c.normal * c.fn_n + c.ft_n).sum();
    (f, c.len())
}

#[test]
fn a_contact_crossing_the_merge_angle_hands_its_force_over_without_a_jump() {
    // The two lobe contacts' normals are 2·asin(spacing / 3.98 r) apart: 38° at a spacing of
    // 1.3 r (one touch), 57° at 1.9 r (two), crossing MERGE_ANGLE_DEG = 45° at 1.52 r. The
    // rule of sessions ≤ 13 counted the second lobe's force from nothing to all of it at
    // 45.000°: the force nearly doubled between two neighbouring spacings (a 250-star bed
    // chattered on such a contact forever, docs/dem.md). Now the weights cross the band
    // smoothly. Expected: between spacings 1e-3 r apart the force changes by < 1 % (the old
    // jump was ~85 %); the ends are one contact and two (their forces ~1.8× apart, from the
    // normals' cosines); the count is 1 below 45° and 2 above.
    let sweep: Vec<(f64, Vec3, usize)> = (0..=600)
        .map(|i| {
            let s = 1.3 + 1e-3 * i as f64;
            let (f, n) = waist_force(s);
            (s, f, n)
        })
        .collect();
    let worst = sweep
        .windows(2)
        .map(|w| (w[1].1 - w[0].1).norm() / w[0].1.norm())
        .fold(0.0, f64::max);
    assert!(
        worst < 0.01,
        "the force jumped by {:.1} % between neighbours",
        100.0 * worst
    );
    let (first, last) = (sweep[0].1.norm(), sweep[600].1.norm());
    assert!(
        last / first > 1.6 && last / first < 2.0,
        "one touch {first} N, two {last} N"
    );
    for (s, _, n) in &sweep {
        let angle = 2.0 * (s / 3.98).asin().to_degrees();
        if (angle - 45.0).abs() > 0.1 {
            assert_eq!(
                *n,
                if angle < 45.0 { 1 } else { 2 },
                "spacing {s} r, {angle}°"
            );
        }
    }
}
