//! The flow stage's measurements (issue 14, "Must show"; docs/flow.md).
//!
//! Modes (arguments after `--`, several allowed; default `dx`):
//! - `dx`: k and wall time against the cell size on a central box of a poured sphere packing
//!   and of a poured tetrapod packing (AR 4.5, 733 mm³), with a Richardson estimate of the
//!   converged k from the three finest cells. The packings are poured with the DEM's `fast`
//!   preset on first use and kept in `target/flow-bench/` (the same pours by `aggfab pack`
//!   took 32 s and 176 s at load 10–12), or read from `FLOW_SPHERES` / `FLOW_TETRAPODS`
//!   (JSON written by `aggfab pack -o`). Cells per capsule
//!   diameter: `FLOW_DX_CELLS` (default 6,9,13.5 for the spheres, 4,6,9 for the tetrapods: a
//!   constant ratio 1.5, which Richardson needs).
//! - `zick-homsy`: Zick & Homsy's simple cubic arrays (SPEC §4b) at c = `FLOW_ZH_C` (default
//!   0.125,0.216,0.343) on `FLOW_ZH_CELLS` cells a side (default 16,24,32,48): k against the
//!   reference, and the voxelised solid fraction (the staircase sphere's volume error, which
//!   the k error follows). `FLOW_ZH_OFFSETS=N` averages each case over N sub-cell positions of
//!   the sphere (Halton points; default 1, the centred sphere).
//! - `tau`: k and iterations against the relaxation time, TRT at Λ = 3/16 against BGK, on the
//!   c = 0.216 array at 16 cells (flux tolerance 1e-8). (Iterations against τ⁺ on packings:
//!   `aggfab flow … --tau T`, docs/flow.md.)
//!
//! `cargo bench --bench flow` (64 s of wall time at load 11 with the packings given;
//! docs/flow.md), `cargo bench --bench flow -- zick-homsy tau`. Prints Markdown tables with the
//! load average at the start and end of each table (the machine is shared: wall times are
//! noisy).

use aggfab::dem::{Fidelity, SceneKind};
use aggfab::dem_bridge::sintered::AnisotropicScale;
use aggfab::dem_bridge::strength::StrengthModel;
use aggfab::dem_bridge::validate::{BodySource, LoadModel, ValidateRequest, pack};
use aggfab::dem_bridge::verdict::{StrengthOptions, study_strength};
use aggfab::flow::Bed;
use aggfab::flow::compute::{FlowRequest, SolverRequest};
use aggfab::flow::lbm::{Collision, Precision};
use aggfab::flow::section::SectionRequest;
use aggfab::flow::zick_homsy::{
    halton_offsets, radius_over_side, run_array, run_array_offset, unit_cell_offset,
};
use aggfab::geometry::{Resolution, ShapeKind, ShapeRequest, resolve};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .split_whitespace()
        .take(3)
        .collect::<Vec<_>>()
        .join(" ")
}

fn env_list(key: &str, default: &str) -> Vec<f64> {
    std::env::var(key)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| s.trim().parse().expect("a comma-separated list of numbers"))
        .collect()
}

/// Richardson's estimate from three values on cells shrinking by a constant `ratio`: the
/// observed order `p = ln((k₁−k₂)/(k₂−k₃))/ln r` and `k∞ = k₃ + (k₃−k₂)/(rᵖ−1)`. None when the
/// changes do not shrink with one sign, or shrink at an order outside 0.5–4 (a halfway
/// bounce-back staircase is first order at best resolved, second order on aligned walls: an
/// order outside that range says the three values are not yet asymptotic, and the
/// extrapolation would be noise).
fn richardson(k: [f64; 3], ratio: f64) -> Option<(f64, f64)> {
    let (d1, d2) = (k[1] - k[0], k[2] - k[1]);
    if d1 * d2 <= 0.0 || d2.abs() >= d1.abs() {
        return None;
    }
    let p = (d1 / d2).ln() / ratio.ln();
    if !(0.5..=4.0).contains(&p) {
        return None;
    }
    Some((p, k[2] + d2 / (ratio.powf(p) - 1.0)))
}

fn zick_homsy() {
    let cells: Vec<usize> = env_list("FLOW_ZH_CELLS", "16,24,32,48")
        .iter()
        .map(|c| *c as usize)
        .collect();
    // Sphere positions per case: 1 is the centred sphere alone; more average k over sub-cell
    // offsets of the sphere (Halton points), which separates the staircase's volume error
    // (it moves with the offset) from the solver's (it does not).
    let offsets = std::env::var("FLOW_ZH_OFFSETS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .unwrap_or(1)
        .max(1);
    println!(
        "\n### Zick & Homsy arrays (TRT Λ = 3/16, τ⁺ 3, body force, flux tolerance 1e-6, {offsets} sphere position(s) per case)"
    );
    println!("load at start: {}\n", loadavg());
    println!(
        "| c | cells a side | sphere radius, cells | positions | voxel solid fraction / c − 1 (mean; min … max) | k/L² (mean) | Zick & Homsy | error of the mean | error min … max | iterations (sum) | wall s |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    // τ⁺ 3: with Λ fixed k does not depend on τ⁺ (the `tau` mode), and a periodic cell with no
    // pressure to even out settles in ~L²/ν, fastest at a large viscosity.
    for c in env_list("FLOW_ZH_C", "0.125,0.216,0.343") {
        for &n in &cells {
            let t0 = Instant::now();
            let (mut solids, mut ks, mut errs, mut its) = (vec![], vec![], vec![], 0);
            let mut reference = 0.0;
            for o in halton_offsets(offsets) {
                let g = unit_cell_offset(c, n, o);
                let solid = g.fluid.iter().filter(|f| !**f).count() as f64 / g.fluid.len() as f64;
                let r = run_array_offset(c, n, o, Collision::trt(3.0), Precision::F64, 1e-6)
                    .expect("array");
                solids.push(solid / c - 1.0);
                ks.push(r.k_over_side2);
                errs.push(r.relative_error);
                its += r.iterations;
                reference = r.reference;
            }
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            let lo = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let k_mean = mean(&ks);
            println!(
                "| {c} | {n} | {:.2} | {offsets} | {:+.4}; {:+.4} … {:+.4} | {:.5e} | {:.5e} | {:+.2} % | {:+.2} … {:+.2} % | {its} | {:.1} |",
                radius_over_side(c) * n as f64,
                mean(&solids),
                lo(&solids),
                hi(&solids),
                k_mean,
                reference,
                100.0 * (k_mean / reference - 1.0),
                100.0 * lo(&errs),
                100.0 * hi(&errs),
                t0.elapsed().as_secs_f64()
            );
        }
    }
    println!("\nload at end: {}", loadavg());
}

fn tau_study() {
    println!("\n### k against the relaxation time: c = 0.216 array, 16 cells, flux tolerance 1e-8");
    println!("load at start: {}\n", loadavg());
    println!("| collision | τ (TRT: τ⁺) | Λ | k/L² | k / k(TRT, τ⁺ 1) − 1 | iterations |");
    println!("| --- | --- | --- | --- | --- | --- |");
    let run = |c: Collision| run_array(0.216, 16, c, Precision::F64, 1e-8).expect("array");
    let reference = run(Collision::trt(1.0)).k_over_side2;
    let taus = [0.55, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0];
    for (name, make) in [
        ("TRT", Collision::trt as fn(f64) -> Collision),
        ("BGK", |t| Collision::Bgk { tau: t }),
    ] {
        for &t in &taus {
            let c = make(t);
            let r = run(c);
            println!(
                "| {name} | {t} | {:.4} | {:.6e} | {:+.2e} | {} |",
                c.magic(),
                r.k_over_side2,
                r.k_over_side2 / reference - 1.0,
                r.iterations
            );
        }
    }
    println!("\nload at end: {}", loadavg());
}

/// A poured packing of `count` bodies at the `fast` preset (cached in target/flow-bench/), or
/// the file named by `env`.
fn packing(env: &str, kind: ShapeKind, ar: Option<f64>, count: usize) -> (PathBuf, Bed) {
    let path = match std::env::var(env) {
        Ok(p) => PathBuf::from(p),
        Err(_) => {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/flow-bench");
            std::fs::create_dir_all(&dir).expect("target/flow-bench");
            let p = dir.join(format!(
                "{}-ar{}-n{count}-seed1.json",
                kind.name(),
                ar.unwrap_or(0.0)
            ));
            if !p.exists() {
                let shape = resolve(
                    kind,
                    &ShapeRequest {
                        ar,
                        dp_mm: None,
                        volume_mm3: Some(733.0),
                        sphericity: None,
                        edge_mm: None,
                    },
                    None,
                    Resolution::Standard,
                )
                .expect("shape");
                let scale = AnisotropicScale::from_shrinkage_pct(0.0, 0.0, shape.pd).expect("1");
                let r = ValidateRequest {
                    body: BodySource::Shape { shape, scale },
                    scene: SceneKind::Pour,
                    profile: None,
                    count: Some(count),
                    fidelity: Fidelity::Fast,
                    threads: None,
                    seed: 1,
                    design_load_kpa: 700.0,
                    load_model: LoadModel::Linear,
                    strength: study_strength(),
                    powder_bed: false,
                    resolution: Resolution::Standard,
                    strength_options: StrengthOptions::of(StrengthModel::Fast),
                    checkpoint: None,
                    checkpoint_every_s: 60.0,
                };
                let t0 = Instant::now();
                let packed = pack(&r, None).expect("pour");
                let json = serde_json::to_vec(&packed.packing).expect("packing JSON");
                std::fs::write(&p, json).expect("write the packing");
                println!(
                    "poured {count} {} bodies in {:.1} s -> {}",
                    kind.name(),
                    t0.elapsed().as_secs_f64(),
                    p.display()
                );
            }
            p
        }
    };
    let (_, bed) = aggfab::flow::bed::load_packing(&path).expect("packing");
    (path, bed)
}

fn dx_sweep() {
    // Spheres of 733 mm³ are 11.2 mm across, the tetrapod's arms 4 mm: boxes of a few particle
    // sizes at the bed's centre, so the finest run stays well under a minute.
    let cases = [
        (
            "spheres",
            packing("FLOW_SPHERES", ShapeKind::Sphere, None, 600),
            24.0,
            "6,9,13.5",
        ),
        (
            "tetrapods AR 4.5",
            packing("FLOW_TETRAPODS", ShapeKind::Tetrapod, Some(4.5), 300),
            16.0,
            "4,6,9",
        ),
    ];
    for (name, (path, bed), side_mm, default_cells) in cases {
        let cells = env_list("FLOW_DX_CELLS", default_cells);
        let z_mid_mm = 0.5 * (bed.floor_z_m + bed.top_z_m) * 1e3;
        let h = side_mm / 2.0;
        let dp_mm = bed.dp_min_m * 1e3;
        println!(
            "\n### {name}: {}, box {side_mm} mm at z {z_mid_mm:.1} mm, smallest capsule diameter {dp_mm:.2} mm; TRT τ⁺ 1, pressure drive, flux tolerance 1e-5",
            path.display()
        );
        println!("load at start: {}\n", loadavg());
        println!(
            "| cells per dp | dx, mm | fluid nodes | porosity (voxels) | k, m² | iterations | MLUPS | wall s |"
        );
        println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
        let mut ks = Vec::new();
        for &c in &cells {
            let req = FlowRequest {
                section: SectionRequest::Box {
                    x_mm: [-h, h],
                    y_mm: [-h, h],
                    z_mm: [z_mid_mm - h, z_mid_mm + h],
                },
                dx_mm: Some(dp_mm / c),
                solver: SolverRequest {
                    tau: Some(1.0),
                    tolerance: Some(1e-5),
                    ..Default::default()
                },
                ..Default::default()
            };
            let t0 = Instant::now();
            let o = aggfab::flow::run(&bed, &req, None, None).expect("flow");
            let r = &o.result;
            let k = r.permeability_m2.expect("k");
            ks.push(k);
            println!(
                "| {c} | {:.3} | {} | {:.4} | {:.4e} | {} | {:.1} | {:.1} |",
                r.dx_mm,
                r.fluid_nodes,
                r.porosity,
                k,
                r.iterations.unwrap_or(0),
                r.mlups.unwrap_or(0.0),
                t0.elapsed().as_secs_f64()
            );
        }
        let n = ks.len();
        if n >= 3 {
            let ratio = cells[n - 1] / cells[n - 2];
            match richardson([ks[n - 3], ks[n - 2], ks[n - 1]], ratio) {
                Some((p, k_inf)) => println!(
                    "\nRichardson (three finest, ratio {ratio}): observed order {p:.2}, k∞ {k_inf:.4e} m² (finest {:+.1} % from it)",
                    100.0 * (ks[n - 1] / k_inf - 1.0)
                ),
                None => println!(
                    "\nRichardson (three finest): the changes do not shrink at an order in 0.5–4 ({:.4e}, {:.4e}, {:.4e}): not asymptotic, no estimate",
                    ks[n - 3],
                    ks[n - 2],
                    ks[n - 1]
                ),
            }
        }
        println!("load at end: {}", loadavg());
    }
}

fn main() {
    let modes: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let modes = if modes.is_empty() {
        vec!["dx".to_string()]
    } else {
        modes
    };
    for m in &modes {
        match m.as_str() {
            "dx" => dx_sweep(),
            "zick-homsy" => zick_homsy(),
            "tau" => tau_study(),
            other => panic!("unknown mode '{other}': use dx, zick-homsy or tau"),
        }
    }
}
