//! Accuracy per cost of the two integrators (velocity Verlet vs the study's AB3), and their
//! measured stability limits. `cargo bench --bench dem_integrators`.
//!
//! 1. Restitution of a sphere–wall bounce (SPEC ηn 0.35, no gravity) against the exact value of
//!    the floored law, for 10–200 steps per tcol.
//! 2. Free rotation of an asymmetric body (a dolos) for 0.05 s: orientation error against a
//!    reference with dt/64.
//! 3. Energy of a frictionless elastic gas of spheres and rods in a cylinder after 10⁵ steps.
//! 4. Stability: the largest dt/tcol at which a rod hitting a rod tip-first does not blow up.
//! 5. Cost per body-step of each on the same bed.

use aggfab::dem::law::ContactLaw;
use aggfab::dem::sim::{BLOWUP_OVERLAP_FRACTION, Integrator, Sim, SimParams};
use aggfab::dem::{BodyTemplate, Quat, Vec3, Wall};
use aggfab::geometry::{Capsule, Resolution, Shape, ShapeKind};
use std::time::Instant;

const BOTH: [Integrator; 2] = [Integrator::Verlet, Integrator::Ab3];

fn params(law: ContactLaw, dt: f64, g: f64, i: Integrator) -> SimParams {
    SimParams {
        law,
        dt_s: dt,
        gravity_m_per_s2: Vec3::new(0.0, 0.0, -g),
        integrator: i,
        skin_m: 1e-3,
        blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
        merge_contacts: true,
        dashpot_velocity: Default::default(),
    }
}

fn sphere(dp: f64) -> BodyTemplate {
    BodyTemplate::from_shape(
        &Shape::build(ShapeKind::Sphere, 1.0, dp).unwrap(),
        1000.0,
        Resolution::Standard,
    )
    .unwrap()
}

fn rod(len: f64, dp: f64) -> BodyTemplate {
    let h = 0.5 * (len - dp);
    let c = Capsule::new(
        aggfab::geometry::Vec3::new(-h, 0.0, 0.0),
        aggfab::geometry::Vec3::new(h, 0.0, 0.0),
        0.5 * dp,
    );
    BodyTemplate::from_capsules("rod", &[c], 1000.0, Resolution::Standard).unwrap()
}

fn floor() -> Wall {
    Wall::Plane {
        point_m: Vec3::zeros(),
        normal: Vec3::z(),
        velocity_m_per_s: Vec3::zeros(),
    }
}

fn main() {
    println!(
        "# dem_integrators (load: {})",
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    let law = ContactLaw::SPEC_POUR;

    println!(
        "\n1. restitution error |e/e_exact − 1| (sphere on a wall, ηn 0.35, exact e = {:.5})",
        law.restitution_effective()
    );
    println!("{:>14} {:>12} {:>12}", "steps/tcol", "verlet", "ab3");
    let t = sphere(11.19);
    let r = t.capsules[0].radius_m;
    for div in [10.0, 20.0, 50.0, 100.0, 200.0] {
        let mut row = Vec::new();
        for integ in BOTH {
            let dt = law.tcol_s(t.mass_kg) / div;
            let mut sim =
                Sim::new(params(law, dt, 0.0, integ), vec![t.clone()], vec![floor()]).unwrap();
            sim.add_body(
                0,
                1.0,
                Vec3::new(0.0, 0.0, r + 1e-4),
                Quat::IDENTITY,
                Vec3::new(0.0, 0.0, -1.0),
                Vec3::zeros(),
            )
            .unwrap();
            let mut e = f64::NAN;
            for _ in 0..100_000 {
                sim.step().unwrap();
                if sim.position(0).z > r && sim.velocity(0).z > 0.0 {
                    e = sim.velocity(0).z;
                    break;
                }
            }
            row.push((e / law.restitution_effective() - 1.0).abs());
        }
        println!("{div:>14} {:>12.2e} {:>12.2e}", row[0], row[1]);
    }

    println!(
        "\n2. free rotation of a dolos (AR 3, dp 4 mm) for 0.05 s: orientation error (rad) vs dt/64 reference"
    );
    let d = BodyTemplate::from_shape(
        &Shape::build(ShapeKind::Dolos, 3.0, 4.0).unwrap(),
        1000.0,
        Resolution::Standard,
    )
    .unwrap();
    println!(
        "   principal moments {:?} kg·m²",
        [d.inertia_kg_m2.x, d.inertia_kg_m2.y, d.inertia_kg_m2.z]
    );
    let w0 = Vec3::new(60.0, 150.0, -90.0);
    let run_rot = |integ: Integrator, dt: f64| -> Quat {
        let mut sim = Sim::new(params(law, dt, 0.0, integ), vec![d.clone()], vec![]).unwrap();
        sim.add_body(0, 1.0, Vec3::zeros(), Quat::IDENTITY, Vec3::zeros(), w0)
            .unwrap();
        let n = (0.05 / dt).round() as usize;
        for _ in 0..n {
            sim.step().unwrap();
        }
        sim.orientation(0)
    };
    let qref = run_rot(Integrator::Verlet, 1e-5 / 64.0);
    println!("{:>10} {:>12} {:>12}", "dt_s", "verlet", "ab3");
    for dt in [1e-4, 5e-5, 2e-5, 1e-5] {
        let err = |q: Quat| {
            let dot = (q.w * qref.w + q.x * qref.x + q.y * qref.y + q.z * qref.z)
                .abs()
                .min(1.0);
            2.0 * dot.acos()
        };
        println!(
            "{dt:>10.0e} {:>12.2e} {:>12.2e}",
            err(run_rot(Integrator::Verlet, dt)),
            err(run_rot(Integrator::Ab3, dt))
        );
    }

    println!(
        "\n3. frictionless elastic gas (6 spheres + 6 rods, cylinder, gravity), 10^5 steps at tcol/20"
    );
    let elastic = ContactLaw {
        eta_n: 0.0,
        eta_t: 0.0,
        mu: 0.0,
        mu_wall: 0.0,
        ..law
    };
    let (s8, r16) = (sphere(8.0), rod(16.0, 5.0));
    for integ in BOTH {
        let dt = elastic.tcol_s(0.5 * s8.mass_kg) / 20.0;
        let walls = vec![
            floor(),
            Wall::Cylinder {
                center_x_m: 0.0,
                center_y_m: 0.0,
                radius_m: 0.03,
            },
        ];
        let mut sim = Sim::new(
            params(elastic, dt, 9.81, integ),
            vec![s8.clone(), r16.clone()],
            walls,
        )
        .unwrap();
        for k in 0..12 {
            let a = k as f64 * 0.9;
            sim.add_body(
                k % 2,
                1.0,
                Vec3::new(0.012 * a.cos(), 0.012 * a.sin(), 0.01 + 0.012 * k as f64),
                Quat::uniform((0.07 * k as f64) % 1.0, 0.37, 0.77),
                Vec3::new(0.3 * a.sin(), -0.2 * a.cos(), 0.1),
                Vec3::new(2.0, -1.0, 0.5),
            )
            .unwrap();
        }
        sim.step().unwrap();
        let e = |s: &Sim| s.last.kinetic_j + s.last.potential_j + s.last.elastic_j;
        let e0 = e(&sim);
        let mut worst: f64 = 0.0;
        let t0 = Instant::now();
        for _ in 0..100_000 {
            sim.step().unwrap();
            worst = worst.max((e(&sim) - e0).abs() / e0);
        }
        println!(
            "   {:>6}: final ΔE/E {:+.2e}, max |ΔE|/E {:.2e}, {:.2} s",
            integ.name(),
            (e(&sim) - e0) / e0,
            worst,
            t0.elapsed().as_secs_f64()
        );
    }

    println!(
        "\n4. stability: rod (20 × 4 mm) hitting a rod tip-first at 1 m/s, ηn 0.35, no friction"
    );
    let rt = rod(20.0, 4.0);
    let tc = law.tcol_s(0.5 * rt.mass_kg);
    for integ in BOTH {
        let mut stable_max = 0.0;
        for frac in [
            1.0,
            0.7,
            0.5,
            0.4,
            1.0 / 3.0,
            0.25,
            0.2,
            1.0 / 6.0,
            1.0 / 8.0,
            0.1,
            1.0 / 15.0,
            0.05,
        ] {
            let mut sim = Sim::new(
                params(
                    ContactLaw {
                        mu: 0.0,
                        mu_wall: 0.0,
                        ..law
                    },
                    frac * tc,
                    0.0,
                    integ,
                ),
                vec![rt.clone()],
                vec![],
            )
            .unwrap();
            let tilt = Quat::from_axis_angle(&Vec3::z(), std::f64::consts::FRAC_PI_2);
            sim.add_body(
                0,
                1.0,
                Vec3::zeros(),
                Quat::IDENTITY,
                Vec3::new(0.5, 0.0, 0.0),
                Vec3::zeros(),
            )
            .unwrap();
            sim.add_body(
                0,
                1.0,
                Vec3::new(0.0125, 0.008, 0.0),
                tilt,
                Vec3::new(-0.5, 0.0, 0.0),
                Vec3::zeros(),
            )
            .unwrap();
            let ok = (0..2000).all(|_| sim.step().is_ok() && sim.check_energy(0.02).is_ok());
            if ok && stable_max == 0.0 {
                stable_max = frac;
            }
        }
        println!(
            "   {:>6}: largest stable dt/tcol {:.3} (aggfab refuses dt above {:.3} tcol)",
            integ.name(),
            stable_max,
            integ.stable_tcol_fraction()
        );
    }

    println!("\n5. cost per body-step on a 400-sphere pile (1 thread)");
    for integ in BOTH {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let ns = pool.install(|| {
            let walls = vec![
                floor(),
                Wall::Cylinder {
                    center_x_m: 0.0,
                    center_y_m: 0.0,
                    radius_m: 0.04,
                },
            ];
            let s = sphere(8.0);
            let mut sim = Sim::new(params(law, 1e-5, 9.81, integ), vec![s], walls).unwrap();
            for k in 0..400 {
                let (i, j, l) = (k % 7, (k / 7) % 7, k / 49);
                let x = Vec3::new(
                    -0.027 + 0.009 * i as f64,
                    -0.027 + 0.009 * j as f64,
                    0.005 + 0.009 * l as f64,
                );
                sim.add_body(0, 1.0, x, Quat::IDENTITY, Vec3::zeros(), Vec3::zeros())
                    .unwrap();
            }
            for _ in 0..20_000 {
                sim.step().unwrap();
            }
            let t0 = Instant::now();
            for _ in 0..5000 {
                sim.step().unwrap();
            }
            t0.elapsed().as_secs_f64() / (5000.0 * 400.0) * 1e9
        });
        println!("   {:>6}: {ns:.0} ns per body-step", integ.name());
    }
}
