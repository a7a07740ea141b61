//! Developer probe: resumes a DEM checkpoint and prints, step by step, what two bodies do
//! (their velocities, spins and every capsule pair within reach, with the merged contacts the
//! engine kept). Used to find why a scene blows up.
//!
//! cargo run --release --example dem_probe -- run.ckpt BODY_A BODY_B STEPS [EVERY]
use aggfab::dem::scene::RunOptions;
use aggfab::dem::scene::SceneRun;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let ck = aggfab::dem::checkpoint::read(std::path::Path::new(&a[1])).unwrap();
    let (bi, bj): (usize, usize) = (a[2].parse().unwrap(), a[3].parse().unwrap());
    let steps: u64 = a[4].parse().unwrap();
    let every: u64 = a.get(5).map(|s| s.parse().unwrap()).unwrap_or(1);
    let mut run = SceneRun::from_checkpoint(ck).unwrap();
    let mut opts = RunOptions::default();
    if run.cfg.compress().is_some() {
        let fill = aggfab::dem::scene::lattice_fill(
            &run.cfg,
            &run.spec,
            run.state.seed,
            run.state.container_radius_m,
        )
        .unwrap();
        let plan = aggfab::dem::scene::release::plan(&run.cfg, &run.spec, &fill);
        println!(
            "lattice: {} sites/layer, spacing {:.4} m, top {:.3} m, reach {:.4} m; safe drop {:.4} m; plan {plan:?}",
            fill.layer_len,
            fill.spacing_m,
            fill.top_m,
            fill.reach_m,
            aggfab::dem::scene::release::safe_drop_height_m(&run.cfg, &run.spec)
        );
        let t = &run.spec.templates[0];
        println!(
            "template: m {:.3e} kg I {:?} r {:.4} dp {:.4} L {:.4} radius {:.4}",
            t.mass_kg,
            t.inertia_kg_m2.as_slice(),
            t.bounding_radius_m,
            t.dp_min_m,
            t.length_m,
            run.state.container_radius_m
        );
        println!(
            "law {:?} poly {} compress {:?}",
            run.cfg.law(),
            run.cfg.particles.polydispersity,
            run.cfg.compress()
        );
    }
    println!(
        "t0 {:.6} phase {:?} dt {:.3e} bodies {} layers released {} (staged {}) max overlap/dp so far {:.3}",
        run.sim.time_s(),
        run.state.phase,
        run.sim.params.dt_s,
        run.sim.n_bodies(),
        run.state.release.layers(),
        run.state.release.staged_layers(),
        run.sim.max_overlap_dp_run()
    );
    for s in 0..steps {
        if s % every == 0 {
            let sim = &run.sim;
            for b in [bi, bj] {
                let w = sim.angular_velocity(b);
                println!(
                    "  t {:.6} body {b} x {:.4?} v {:.4?} |v| {:.3} |w| {:.1} m {:.3e}",
                    sim.time_s(),
                    sim.position(b).as_slice(),
                    sim.velocity(b).as_slice(),
                    sim.velocity(b).norm(),
                    w.norm(),
                    sim.mass(b)
                );
            }
            let ci = sim.body_capsules(bi);
            let cj = sim.body_capsules(bj);
            for (p, c1) in ci.iter().enumerate() {
                for (q, c2) in cj.iter().enumerate() {
                    let reach = c1.radius + c2.radius;
                    let f = sim.position(bj) - sim.position(bi);
                    if let Some(g) =
                        aggfab::dem::segment::segment_contact(&c1.a, &c1.b, &c2.a, &c2.b, reach, &f)
                    {
                        println!(
                            "    caps {p}-{q} overlap/dp {:.3} normal {:.3?}",
                            (reach - g.distance) / (2.0 * c1.radius.min(c2.radius)),
                            g.normal.as_slice()
                        );
                    }
                }
            }
            for c in sim.contacts() {
                if (c.body_i as usize == bi && c.body_j == Some(bj as u32))
                    || (c.body_i as usize == bj && c.body_j == Some(bi as u32))
                {
                    println!(
                        "    merged: fn {:.2} N overlap {:.3e} m normal {:.3?} ft {:.2}",
                        c.fn_n,
                        c.overlap_m,
                        c.normal.as_slice(),
                        c.ft_n.norm()
                    );
                }
            }
            println!(
                "  max overlap/dp {:.3}, KE {:.3e}",
                sim.last.max_overlap_dp, sim.last.kinetic_j
            );
        }
        match run.run(&mut opts, Some(1)) {
            Ok(_) => {}
            Err(e) => {
                println!("ERROR at step {s}: {e}");
                break;
            }
        }
    }
}
