//! Where a pour's time goes with sleeping on or off: the SPEC sphere pour, sampled every
//! 0.5 s of simulated time (bodies, asleep, wall seconds and body-steps per second in the
//! interval). `cargo run --release --example sleep_probe -- N FIDELITY MODE THREADS
//! [SPEED_M_PER_S FORCE_RATIO]` (MODE off | on). docs/dem.md, "Where a pour's time goes".

use aggfab::dem::body::BodyTemplate;
use aggfab::dem::scene::{BodySpec, Fidelity, RunOptions, SceneConfig, SceneKind, SceneRun};
use aggfab::geometry::{Resolution, Shape, ShapeKind};
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(1300);
    let fidelity = match a.get(2).map(String::as_str) {
        Some("fast") => Fidelity::Fast,
        Some("standard") => Fidelity::Standard,
        _ => Fidelity::Paper,
    };
    let mode = a.get(3).cloned().unwrap_or_else(|| "on".into());
    let threads: usize = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .unwrap();
    let sph = BodyTemplate::from_shape(
        &Shape::build(ShapeKind::Sphere, 1.0, 11.19).unwrap(),
        1000.0,
        Resolution::Standard,
    )
    .unwrap();
    // Optional thresholds: SPEED_M_PER_S FORCE_RATIO (the profile's defaults otherwise).
    let mut text = format!("[sleep]\nmode = \"{mode}\"\n");
    if let (Some(v), Some(f)) = (a.get(5), a.get(6)) {
        text.push_str(&format!("speed_m_per_s = {v}\nforce_ratio = {f}\n"));
    }
    let cfg = SceneConfig::parse(&text, "probe", Some(SceneKind::Pour)).unwrap();
    let mut run = SceneRun::new(&cfg, &BodySpec::single(sph, n), 1, fidelity).unwrap();
    let t0 = Instant::now();
    let (mut t_last, mut s_last, mut bs) = (0.0f64, 0u64, 0u64);
    let (mut asleep, mut all) = (0u64, 0u64);
    let mut next = 0.5;
    println!("t_s bodies asleep wall_s body_steps_per_s listed_pairs");
    while !run.run(&mut RunOptions::default(), Some(100)).unwrap() {
        let nb = run.sim.n_bodies() as u64;
        bs += 100 * nb;
        asleep += run.sim.n_asleep() as u64;
        all += nb;
        if run.sim.time_s() >= next {
            let w = t0.elapsed().as_secs_f64();
            println!(
                "{:.1} {} {} {:.1} {:.3e} {}",
                run.sim.time_s(),
                nb,
                run.sim.n_asleep(),
                w,
                bs as f64 / (w - t_last),
                run.sim.listed_pairs()
            );
            t_last = w;
            bs = 0;
            next += 0.5;
        }
        s_last = run.sim.steps();
    }
    println!(
        "steps {s_last} wall {:.1} s asleep fraction {:.3}",
        t0.elapsed().as_secs_f64(),
        asleep as f64 / all.max(1) as f64
    );
}
