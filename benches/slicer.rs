//! Slicer benchmark: stage times on the study's parts, the fidelity knob (outline resolution)
//! against accuracy, and the parallel speed-up, all as ratios measured in this one run.
//!
//!     cargo bench --bench slicer [-- BIG.stl]
//!
//! Peers (CuraEngine, PrusaSlicer) are compared by benches/peers/slicer/run.sh.

use aggfab::geometry::stl::{StlFormat, write_stl};
use aggfab::geometry::{self, Mesh, Resolution, ShapeKind, ShapeRequest};
use aggfab::slicer::{self, SliceSettings};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn cuboid() -> Mesh {
    Mesh::cuboid([0.0; 3], [3.54, 3.54, 15.0])
}

struct Times {
    load: f64,
    slice: f64,
    plan: f64,
    stats: f64,
    gcode: f64,
    volume: f64,
}

fn run_once(stl: &std::path::Path, s: &SliceSettings) -> Times {
    let t0 = Instant::now();
    let mut solid = slicer::load_stl(stl).unwrap();
    slicer::place_on_bed(&mut solid, s).unwrap();
    let t1 = Instant::now();
    let layers = slicer::slice_solid(&solid, s).unwrap();
    let t2 = Instant::now();
    let tp = slicer::plan_toolpaths(&layers, s);
    let t3 = Instant::now();
    let f = slicer::stats::speed_factors(&tp, s);
    let st = slicer::compute_stats(
        &tp,
        s,
        &f,
        solid.report.volume_mm3,
        layers.sliced_volume_mm3(),
    );
    let t4 = Instant::now();
    let mut g = Vec::new();
    slicer::write_gcode(&mut g, &tp, s, &st, "bench").unwrap();
    let t5 = Instant::now();
    Times {
        load: (t1 - t0).as_secs_f64(),
        slice: (t2 - t1).as_secs_f64(),
        plan: (t3 - t2).as_secs_f64(),
        stats: (t4 - t3).as_secs_f64(),
        gcode: (t5 - t4).as_secs_f64(),
        volume: st.extruded_volume_mm3,
    }
}

fn bench(name: &str, stl: &std::path::Path, s: &SliceSettings, reps: usize) -> f64 {
    let runs: Vec<Times> = (0..reps).map(|_| run_once(stl, s)).collect();
    let m = |f: fn(&Times) -> f64| median(runs.iter().map(f).collect()) * 1e3;
    let total = m(|t| t.load + t.slice + t.plan + t.stats + t.gcode);
    println!(
        "| {name} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {total:.1} | {:.1} |",
        m(|t| t.load),
        m(|t| t.slice),
        m(|t| t.plan),
        m(|t| t.stats),
        m(|t| t.gcode),
        runs[0].volume
    );
    total
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let req = ShapeRequest {
        dp_mm: Some(3.0),
        edge_mm: Some(20.0),
        ..Default::default()
    };
    let (_, _, tetra) =
        geometry::make_shape(ShapeKind::Tetrahedron, &req, None, Resolution::Standard).unwrap();
    let mut meshes = vec![
        ("tetrahedron (study)", tetra),
        ("cuboid 15x3.54x3.54", cuboid()),
    ];
    let mut paths = Vec::new();
    for (name, m) in &meshes {
        let p = dir.path().join(format!("{}.stl", paths.len()));
        let mut b = Vec::new();
        write_stl(&mut b, m, StlFormat::Binary).unwrap();
        std::fs::write(&p, b).unwrap();
        paths.push((name.to_string(), p, m.triangles.len()));
    }
    meshes.clear();
    for a in &args {
        paths.push((a.clone(), std::path::PathBuf::from(a), 0));
    }
    let s = SliceSettings::study_default();
    println!("Stage medians, ms (study profile, 50 % infill; load = read + validate + place)\n");
    println!("| mesh | load | slice | plan | stats | gcode | total | extruded mm³ |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, p, n) in &paths {
        let reps = if *n > 0 && *n < 200_000 { 7 } else { 3 };
        bench(&format!("{name} ({n} tri)"), p, &s, reps);
    }

    println!("\nFidelity knob: outline resolution_mm on the study tetrahedron (time ratio and");
    println!("extruded-volume change against resolution_mm = 0, i.e. the raw sliced outlines)\n");
    println!("| resolution_mm | total ms | time ratio | extruded mm³ | volume change |");
    println!("|---|---|---|---|---|");
    let tetra = &paths[0].1;
    let mut base = None;
    for r in [0.0, 0.0025, 0.0125, 0.05, 0.1] {
        let mut sr = s.clone();
        sr.resolution_mm = r;
        let runs: Vec<Times> = (0..5).map(|_| run_once(tetra, &sr)).collect();
        let t = median(
            runs.iter()
                .map(|t| t.load + t.slice + t.plan + t.stats + t.gcode)
                .collect(),
        );
        let v = runs[0].volume;
        let (t0, v0) = *base.get_or_insert((t, v));
        println!(
            "| {r} | {:.1} | {:.2} | {v:.2} | {:+.3} % |",
            t * 1e3,
            t / t0,
            100.0 * (v - v0) / v0
        );
    }

    println!("\nParallel speed-up (rayon; layers are independent): 1 thread vs the default pool\n");
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let t1 = median(
        (0..5)
            .map(|_| {
                one.install(|| {
                    let t = run_once(tetra, &s);
                    t.load + t.slice + t.plan + t.stats + t.gcode
                })
            })
            .collect(),
    );
    let tn = median(
        (0..5)
            .map(|_| {
                let t = run_once(tetra, &s);
                t.load + t.slice + t.plan + t.stats + t.gcode
            })
            .collect(),
    );
    println!(
        "tetrahedron: 1 thread {:.1} ms, {} threads {:.1} ms: speed-up {:.2}x",
        t1 * 1e3,
        rayon::current_num_threads(),
        tn * 1e3,
        t1 / tn
    );
}
