//! Validation run too slow for `cargo test`: the SPEC §4 pour of ~2,500 spheres of 733 mm³
//! (dp 11.19 mm) into the 100 mm cylinder with the SPEC parameters (3 × 3 batches every
//! 0.11 s from 600 mm, dt 1e-5 s, up to 1 s of settling). Expected: porosity 0.36–0.45
//! (random packing of frictional spheres; LIGGGHTS's bulk-inserted deck gave 0.445).
//!
//! `cargo bench --bench dem_validate` (env DEM_VALIDATE_COUNT=N to change the count,
//! DEM_VALIDATE_THREADS=T). Same run from the command line:
//! `aggfab pack --shape sphere --count 2470 --json`.

use aggfab::dem::BodyTemplate;
use aggfab::dem::scene::{BodySpec, RunOptions, SceneConfig, SceneKind, run_scene};
use aggfab::geometry::{Resolution, Shape, ShapeKind};

fn main() {
    let n: usize = std::env::var("DEM_VALIDATE_COUNT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2470);
    let threads = std::env::var("DEM_VALIDATE_THREADS")
        .ok()
        .and_then(|s| s.parse().ok());
    let cfg = SceneConfig::spec(SceneKind::Pour);
    let shape = Shape::build(ShapeKind::Sphere, 1.0, 11.19).unwrap();
    let t = BodyTemplate::from_shape(&shape, 1000.0, Resolution::Standard).unwrap();
    println!(
        "# dem_validate: SPEC pour of {n} spheres, dp 11.19 mm (load {})",
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    let p = run_scene(
        &cfg,
        &BodySpec::single(t, n),
        RunOptions {
            threads,
            ..RunOptions::default()
        },
    )
    .unwrap();
    let s = &p.stats;
    println!("{}", serde_json::to_string_pretty(s).unwrap());
    let ok = (0.36..=0.45).contains(&s.porosity_trimmed);
    println!(
        "RESULT porosity {:.4} porosity_trimmed {:.4} (SPEC range 0.36–0.45: {})",
        s.porosity,
        s.porosity_trimmed,
        if ok { "inside" } else { "OUTSIDE" }
    );
}
