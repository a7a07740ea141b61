//! DEM speed: settled beds of spheres and of 4-capsule tetrapods, timed on 1 and 2 threads,
//! the scaling of the time per step with N, and the memory per body. Prints a table; run side by
//! side with LIGGGHTS by `benches/peers/dem/run_side_by_side.sh`.
//!
//! The beds match the LIGGGHTS decks of `shared/peers/dem`: 2,470 spheres of 11.19 mm in the
//! 100 mm cylinder, and 500 tetrapods with arms 18 mm long (centre to cap end) of 4 mm
//! diameter; contact springs equal to LIGGGHTS's (our pair spring is kn/2, so kn = 2·1e4),
//! e = 0.3, friction 0.35 / 0.1, dt = 1e-5 s.
//!
//! `cargo bench --bench dem_speed` (env DEM_BENCH_QUICK=1: fewer timed steps).
//!
//! `DEM_BENCH_PARTS=sleep cargo bench --bench dem_speed`: the SPEC pour of
//! `DEM_BENCH_SLEEP_N` spheres (default 300) at `DEM_BENCH_SLEEP_FIDELITY` (default fast),
//! seeds 1–3, with sleeping of resting bodies off and on: wall time, the fraction of
//! body-steps asleep (sampled every 100 steps), porosity and coordination (docs/dem.md,
//! "Sleeping").

use aggfab::dem::law::{ContactLaw, eta_for_restitution_linear};
use aggfab::dem::sim::{BLOWUP_OVERLAP_FRACTION, Integrator, Sim, SimParams};
use aggfab::dem::{BodyTemplate, Quat, Vec3, Wall};
use aggfab::geometry::{Resolution, Shape, ShapeKind};
use std::time::Instant;

fn law() -> ContactLaw {
    ContactLaw {
        kn_n_per_m: 2e4,
        kt_n_per_m: 1e4,
        eta_n: eta_for_restitution_linear(0.3),
        eta_t: eta_for_restitution_linear(0.3),
        mu: 0.35,
        mu_wall: 0.1,
    }
}

fn walls(radius: f64) -> Vec<Wall> {
    vec![
        Wall::Plane {
            point_m: Vec3::zeros(),
            normal: Vec3::z(),
            velocity_m_per_s: Vec3::zeros(),
        },
        Wall::Cylinder {
            center_x_m: 0.0,
            center_y_m: 0.0,
            radius_m: radius,
        },
    ]
}

fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// A bed of `n` bodies: a jittered lattice of spacing `a` inside the cylinder, settled.
fn settled_bed(t: BodyTemplate, n: usize, radius: f64, settle_s: f64) -> Sim {
    let a = 2.0 * t.bounding_radius_m * 1.08;
    let rb = t.bounding_radius_m;
    let p = SimParams {
        law: law(),
        dt_s: 1e-5,
        gravity_m_per_s2: Vec3::new(0.0, 0.0, -9.81),
        integrator: Integrator::Verlet,
        // LIGGGHTS's sphere deck: `neighbor 0.002 bin`.
        skin_m: 2e-3,
        blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
        merge_contacts: true,
        dashpot_velocity: Default::default(),
    };
    let mut sim = Sim::new(p, vec![t], walls(radius)).unwrap();
    // As a scene's pour and settle run (only a piston's hold reads the unbalanced force).
    sim.set_measure_balance(false);
    let m = (radius / a).ceil() as i64;
    let mut layer = Vec::new();
    for j in -m..=m {
        for i in -m..=m {
            let (x, y) = (i as f64 * a, j as f64 * a);
            if (x * x + y * y).sqrt() + rb * 1.05 < radius {
                layer.push((x, y));
            }
        }
    }
    let mut s = 12345u64;
    for k in 0..n {
        let (x, y) = layer[k % layer.len()];
        let z = 0.5 * a + (k / layer.len()) as f64 * a;
        let j = 0.03 * a;
        let pos = Vec3::new(x + j * (lcg(&mut s) - 0.5), y + j * (lcg(&mut s) - 0.5), z);
        let q = Quat::uniform(lcg(&mut s), lcg(&mut s), lcg(&mut s));
        sim.add_body(
            0,
            1.0,
            pos,
            q,
            Vec3::new(0.05 * (lcg(&mut s) - 0.5), 0.05 * (lcg(&mut s) - 0.5), 0.0),
            Vec3::zeros(),
        )
        .unwrap();
    }
    while sim.time_s() < settle_s {
        sim.step().unwrap();
    }
    sim
}

/// 500 tetrapods poured by the SPEC scene (3 × 3 batches every 0.11 s, then 0.3 s of
/// settling): a lattice does not fit bodies of 36 mm span into a 100 mm cylinder densely.
fn poured_bed(t: BodyTemplate, n: usize) -> Sim {
    use aggfab::dem::scene::{BodySpec, Fidelity, RunOptions, SceneConfig, SceneKind, SceneRun};
    let text = "[contact]\nkn_n_per_m = 2.0e4\nkt_n_per_m = 1.0e4\nrestitution = 0.3\n\
                [time]\nskin_per_dp = 0.25\n[pour]\nsettle_min_s = 0.3\nsettle_max_s = 0.3\n";
    let cfg = SceneConfig::parse(text, "bench", Some(SceneKind::Pour)).unwrap();
    let mut run = SceneRun::new(&cfg, &BodySpec::single(t, n), 3, Fidelity::Paper).unwrap();
    run.run(&mut RunOptions::default(), None).unwrap();
    run.sim
}

/// Body-steps per second of `steps` steps from `bed` on `threads` threads (best of `reps`).
fn rate(bed: &Sim, threads: usize, steps: usize, reps: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut best: f64 = 0.0;
    for _ in 0..reps {
        let mut sim = bed.clone();
        let r = pool.install(|| {
            sim.step().unwrap(); // warm: neighbour list, caches
            let t0 = Instant::now();
            for _ in 0..steps {
                sim.step().unwrap();
            }
            (steps * sim.n_bodies()) as f64 / t0.elapsed().as_secs_f64()
        });
        best = best.max(r);
    }
    best
}

fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// The SPEC sphere pour with sleeping `mode` ("off" / "on"): (wall s, steps, asleep
/// fraction of body-steps, porosity, porosity_trimmed, coordination, stop reason).
fn sleep_pour(
    t: &BodyTemplate,
    n: usize,
    seed: u64,
    fidelity: aggfab::dem::scene::Fidelity,
    mode: &str,
) -> (f64, u64, f64, f64, f64, f64, String) {
    use aggfab::dem::scene::{BodySpec, RunOptions, SceneConfig, SceneKind, SceneRun};
    let text = format!("[sleep]\nmode = \"{mode}\"\n");
    let cfg = SceneConfig::parse(&text, "bench", Some(SceneKind::Pour)).unwrap();
    let mut run = SceneRun::new(&cfg, &BodySpec::single(t.clone(), n), seed, fidelity).unwrap();
    let t0 = Instant::now();
    let (mut asleep, mut all) = (0u64, 0u64);
    while !run.run(&mut RunOptions::default(), Some(100)).unwrap() {
        asleep += run.sim.n_asleep() as u64;
        all += run.sim.n_bodies() as u64;
    }
    let wall = t0.elapsed().as_secs_f64();
    let p = run.packing(rayon::current_num_threads());
    (
        wall,
        run.sim.steps(),
        asleep as f64 / all.max(1) as f64,
        p.stats.porosity,
        p.stats.porosity_trimmed,
        p.stats.coordination,
        p.stats.stop_reason.clone(),
    )
}

fn main() {
    let quick = std::env::var("DEM_BENCH_QUICK").is_ok();
    let parts =
        std::env::var("DEM_BENCH_PARTS").unwrap_or_else(|_| "spheres,tetrapods,scaling".into());
    let steps = if quick { 2000 } else { 5000 };
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("# dem_speed  (load average at start: {})", load.trim());

    let sph = BodyTemplate::from_shape(
        &Shape::build(ShapeKind::Sphere, 1.0, 11.19).unwrap(),
        1000.0,
        Resolution::Standard,
    )
    .unwrap();
    // --- spheres: the LIGGGHTS sphere deck's bed ---
    if parts.contains("spheres") {
        let t0 = Instant::now();
        let bed = settled_bed(sph.clone(), 2470, 0.05, 0.6);
        let contacts = bed.last.pair_contacts as f64 / bed.n_bodies() as f64 * 2.0;
        println!(
            "sphere bed: {} spheres settled in {:.1} s wall; coordination {:.2}, KE/body {:.2e} J, listed pairs/body {:.2}",
            bed.n_bodies(),
            t0.elapsed().as_secs_f64(),
            contacts,
            bed.last.kinetic_j / bed.n_bodies() as f64,
            bed.listed_pairs() as f64 / bed.n_bodies() as f64
        );
        let s1 = rate(&bed, 1, steps, 3);
        let s2 = rate(&bed, 2, steps, 3);
        println!("RESULT spheres_1thread_steps_per_s {s1:.4e}");
        println!("RESULT spheres_2threads_steps_per_s {s2:.4e}");
        println!("RESULT spheres_speedup_2threads {:.3}", s2 / s1);
        println!(
            "RESULT spheres_memory_bytes_per_body {:.0}",
            bed.memory_bytes() as f64 / bed.n_bodies() as f64
        );
    }

    // --- tetrapods of 4 capsules: arms 18 mm from the centre to the cap end, dp 4 mm (AR 5), ---
    // --- skin 1 mm as LIGGGHTS's tetrapod deck ---
    if parts.contains("tetrapods") {
        let tet = BodyTemplate::from_shape(
            &Shape::build(ShapeKind::Tetrapod, 5.0, 4.0).unwrap(),
            1000.0,
            Resolution::Standard,
        )
        .unwrap();
        let t0 = Instant::now();
        let tbed = poured_bed(tet, 500);
        println!(
            "tetrapod bed: {} bodies ({} capsules) settled in {:.1} s wall; body contacts/body {:.2}, KE/body {:.2e} J, listed capsule pairs/body {:.2}",
            tbed.n_bodies(),
            tbed.n_capsules(),
            t0.elapsed().as_secs_f64(),
            tbed.last.pair_contacts as f64 / tbed.n_bodies() as f64 * 2.0,
            tbed.last.kinetic_j / tbed.n_bodies() as f64,
            tbed.listed_pairs() as f64 / tbed.n_bodies() as f64
        );
        let tsteps = if quick { 1000 } else { 3000 };
        let t1 = rate(&tbed, 1, tsteps, 3);
        let t2 = rate(&tbed, 2, tsteps, 3);
        println!("RESULT tetrapods_1thread_body_steps_per_s {t1:.4e}");
        println!("RESULT tetrapods_2threads_body_steps_per_s {t2:.4e}");
        println!(
            "RESULT tetrapods_memory_bytes_per_body {:.0}",
            tbed.memory_bytes() as f64 / tbed.n_bodies() as f64
        );
    }
    if parts.contains("sleep") {
        let n: usize = std::env::var("DEM_BENCH_SLEEP_N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(300);
        let fidelity = match std::env::var("DEM_BENCH_SLEEP_FIDELITY").as_deref() {
            Ok("paper") => aggfab::dem::scene::Fidelity::Paper,
            Ok("standard") => aggfab::dem::scene::Fidelity::Standard,
            _ => aggfab::dem::scene::Fidelity::Fast,
        };
        println!(
            "sleeping: SPEC pour of {n} spheres at {}, {} threads",
            fidelity.name(),
            rayon::current_num_threads()
        );
        println!(
            "{:>4} {:>5} {:>8} {:>9} {:>7} {:>9} {:>9} {:>6}  stop",
            "seed", "sleep", "steps", "wall_s", "asleep", "porosity", "trimmed", "coord"
        );
        let mut ratios = Vec::new();
        for seed in 1..=3u64 {
            let mut wall = [0.0; 2];
            for (k, mode) in ["off", "on"].iter().enumerate() {
                let r = sleep_pour(&sph, n, seed, fidelity, mode);
                wall[k] = r.0;
                println!(
                    "{seed:>4} {mode:>5} {:>8} {:>9.1} {:>7.3} {:>9.4} {:>9.4} {:>6.3}  {}",
                    r.1, r.0, r.2, r.3, r.4, r.5, r.6
                );
            }
            ratios.push(wall[0] / wall[1]);
        }
        let ratios: Vec<String> = ratios.iter().map(|r| format!("{r:.2}")).collect();
        println!(
            "RESULT sleep_speedup_off_over_on {} (seeds 1-3)",
            ratios.join(" ")
        );
    }
    if !parts.contains("scaling") {
        return;
    }

    // --- scaling: N = 500 … 4000 spheres, cylinder area ∝ N (same bed height), 1 thread ---
    println!("scaling (spheres, 1 thread, cylinder area ∝ N):");
    println!(
        "{:>6} {:>10} {:>14} {:>16} {:>12}",
        "N", "radius_mm", "us_per_step", "ns_per_body_step", "bytes/body"
    );
    let mut pts = Vec::new();
    for n in [500usize, 1000, 2000, 4000] {
        let radius = 0.05 * (n as f64 / 2000.0).sqrt();
        let rss0 = rss_kib();
        let bed = settled_bed(sph.clone(), n, radius, 0.4);
        let rss1 = rss_kib();
        let r = rate(&bed, 1, if quick { 1000 } else { 2000 }, 2);
        let us = n as f64 / r * 1e6;
        pts.push((n as f64, us));
        println!(
            "{n:>6} {:>10.1} {us:>14.1} {:>16.1} {:>12.0}   (RSS grew {} KiB while building)",
            radius * 1e3,
            1e9 / r,
            bed.memory_bytes() as f64 / n as f64,
            rss1.saturating_sub(rss0)
        );
    }
    // Least-squares line t = a + b N and the log-log exponent.
    let k = pts.len() as f64;
    let (sx, sy) = (
        pts.iter().map(|p| p.0).sum::<f64>(),
        pts.iter().map(|p| p.1).sum::<f64>(),
    );
    let sxx = pts.iter().map(|p| p.0 * p.0).sum::<f64>();
    let sxy = pts.iter().map(|p| p.0 * p.1).sum::<f64>();
    let b = (k * sxy - sx * sy) / (k * sxx - sx * sx);
    let a = (sy - b * sx) / k;
    let (lx, ly): (Vec<f64>, Vec<f64>) = pts.iter().map(|p| (p.0.ln(), p.1.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / k, ly.iter().sum::<f64>() / k);
    let expo = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / lx.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    println!("RESULT scaling_slope_us_per_body_step {:.4}", b);
    println!("RESULT scaling_intercept_us {a:.1}");
    println!("RESULT scaling_loglog_exponent {expo:.3}");
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("# load average at end: {}", load.trim());
}
