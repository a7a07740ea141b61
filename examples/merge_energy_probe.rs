//! Developer probe: energy of one undamped, frictionless collision of two bodies (SPEC §4's
//! springs only), with contact merging on and off. A conservative contact gives back the
//! kinetic energy it took; the probe prints KE after / KE before over random orientations.
//!
//! cargo run --release --example merge_energy_probe -- KIND AR TRIALS [SPIN_RAD_S] [DT_DIV]
use aggfab::dem::law::ContactLaw;
use aggfab::dem::sim::{BLOWUP_OVERLAP_FRACTION, Integrator, Sim, SimParams};
use aggfab::dem::{BodyTemplate, Quat, Vec3};
use aggfab::geometry::{Resolution, Shape, ShapeKind};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let kind = match a[1].as_str() {
        "tetrapod" => ShapeKind::Tetrapod,
        "sphere" => ShapeKind::Sphere,
        "star" => ShapeKind::Star,
        _ => panic!("kind"),
    };
    let ar: f64 = a[2].parse().unwrap();
    let trials: usize = a[3].parse().unwrap();
    let spin: f64 = a.get(4).map_or(0.0, |s| s.parse().unwrap());
    let div: f64 = a.get(5).map_or(20.0, |s| s.parse().unwrap());
    let s = Shape::build(kind, ar, 5.0).unwrap();
    let t = BodyTemplate::from_shape(&s, 3900.0, Resolution::Standard).unwrap();
    let mut seed = 12345u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for merge in [true, false] {
        let mut ratios = Vec::new();
        for _ in 0..trials {
            let law = ContactLaw {
                kn_n_per_m: 4e6,
                kt_n_per_m: 2e6,
                eta_n: 0.0,
                eta_t: 0.0,
                mu: 0.0,
                mu_wall: 0.0,
            };
            let dt = law.tcol_s(t.mass_kg) / div;
            let p = SimParams {
                law,
                dt_s: dt,
                gravity_m_per_s2: Vec3::zeros(),
                integrator: Integrator::Verlet,
                skin_m: 1e-3,
                blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
                merge_contacts: merge,
                dashpot_velocity: Default::default(),
            };
            let mut sim = Sim::new(p, vec![t.clone()], vec![]).unwrap();
            let mut q = || {
                let ax = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                Quat::from_axis_angle(&ax, 6.283 * rnd())
            };
            let (q0, q1) = (q(), q());
            let mut w = || Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * (2.0 * spin);
            let (w0, w1) = (w(), w());
            let r = t.bounding_radius_m;
            let off = Vec3::new(0.0, (rnd() - 0.5) * r, (rnd() - 0.5) * r);
            let v = 0.05;
            sim.add_body(0, 1.0, Vec3::zeros(), q0, Vec3::new(v, 0.0, 0.0), w0)
                .unwrap();
            sim.add_body(
                0,
                1.0,
                Vec3::new(2.0 * r + 1e-4, 0.0, 0.0) + off,
                q1,
                Vec3::new(-v, 0.0, 0.0),
                w1,
            )
            .unwrap();
            sim.step().unwrap();
            let e0 = sim.kinetic_energy_j();
            let mut touched = false;
            let mut steps = 0;
            loop {
                sim.step().unwrap();
                steps += 1;
                let c = sim.last.pair_contacts;
                if c > 0 {
                    touched = true;
                }
                if (touched && c == 0) || steps > 200_000 {
                    break;
                }
            }
            if touched {
                ratios.push(sim.kinetic_energy_j() / e0);
            }
        }
        ratios.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let n = ratios.len();
        let mean = ratios.iter().sum::<f64>() / n.max(1) as f64;
        println!(
            "merge {merge}: {n} collisions, KE after/before mean {mean:.5} min {:.5} median {:.5} max {:.5}",
            ratios.first().unwrap_or(&0.0),
            ratios.get(n / 2).unwrap_or(&0.0),
            ratios.last().unwrap_or(&0.0)
        );
    }
}
