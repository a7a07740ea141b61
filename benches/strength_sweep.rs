//! The strength verdict's measurements (issue 12, "Must show"; docs/strength.md).
//!
//! Modes (env `STRENGTH_MODE`, comma-separated):
//! - `sphericity`: stars (dp 5 mm, L/dp `STRENGTH_STAR_AR`, default 1.1 … 11) and tetrapods
//!   (733 mm³, AR `STRENGTH_TETRAPOD_AR`, default 1.1 … 6), compress scene at the `fast`
//!   preset with `STRENGTH_COUNT` bodies (default 60), judged at `STRENGTH_LOAD_KPA` (default
//!   700) with the `fast` model, air-debound and powder-bed-debound (the same packing): broken
//!   share, loads at 0.1 % and 1 %, the worst particle's peak against its averaged stress, and
//!   the time of the strength pass against the DEM's.
//! - `models`: tetrapod (AR 4.5, 733 mm³), tetrahedron (the study's: dp 3, edge 20 mm), star
//!   (L/dp 3, dp 5) and dolos (its default AR, 733 mm³), compress scene, `fast` preset,
//!   `STRENGTH_COUNT` bodies: the `STRENGTH_TOP_N` (default 5) worst particles by the frame
//!   model re-analysed by FE (the `paper` model): frame against FE peak and failure probability,
//!   time per particle.
//!
//! Records: one JSON line per run in `STRENGTH_OUT/<mode>.jsonl` (default
//! docs/figures/strength), with the machine's load at start and end; Markdown tables on stdout.
//!
//! `STRENGTH_MODE=sphericity,models nice -n 10 cargo bench --bench strength_sweep`

use aggfab::dem::{Fidelity, SceneKind};
use aggfab::dem_bridge::analysis::analyse;
use aggfab::dem_bridge::sintered::AnisotropicScale;
use aggfab::dem_bridge::strength::StrengthModel;
use aggfab::dem_bridge::validate::{BodySource, LoadModel, Packed, ValidateRequest, pack};
use aggfab::dem_bridge::verdict::{StrengthOptions, judge, study_strength};
use aggfab::geometry::{Resolution, ShapeKind, ShapeRequest, resolve};
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;

fn env_list(key: &str, default: &str) -> Vec<f64> {
    std::env::var(key)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| s.trim().parse().expect("a number"))
        .collect()
}

fn env_num(key: &str, default: f64) -> f64 {
    std::env::var(key)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .split_whitespace()
        .take(3)
        .collect::<Vec<_>>()
        .join(" ")
}

fn packed(kind: ShapeKind, req: ShapeRequest, count: usize) -> Packed {
    let shape = resolve(kind, &req, None, Resolution::Standard).expect("shape");
    let scale = AnisotropicScale::from_shrinkage_pct(0.0, 0.0, shape.pd).expect("identity");
    let r = ValidateRequest {
        body: BodySource::Shape { shape, scale },
        scene: SceneKind::Compress,
        profile: None,
        count: Some(count),
        fidelity: Fidelity::Fast,
        threads: Some(1),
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
    pack(&r, None).expect("pack")
}

fn req(ar: Option<f64>, dp: Option<f64>, volume: Option<f64>, edge: Option<f64>) -> ShapeRequest {
    ShapeRequest {
        ar,
        dp_mm: dp,
        volume_mm3: volume,
        sphericity: None,
        edge_mm: edge,
    }
}

fn append(out: &PathBuf, mode: &str, v: &serde_json::Value) {
    std::fs::create_dir_all(out).expect("out dir");
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out.join(format!("{mode}.jsonl")))
        .expect("records");
    writeln!(f, "{v}").expect("write");
}

fn sphericity(out: &PathBuf, count: usize, load: f64) {
    println!(
        "| shape | AR (L/dp) | Ψ | bodies | broken share (air) | broken share (powder bed) | 0.1 % load air / bed, kPa | 1 % load air, kPa | worst peak / averaged, MPa | DEM s | strength s |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let stars = env_list("STRENGTH_STAR_AR", "1.1,1.5,2,3,4,6,8,11");
    let tetrapods = env_list("STRENGTH_TETRAPOD_AR", "1.1,1.5,2,3,4.5,6");
    let jobs: Vec<(ShapeKind, f64, ShapeRequest)> = stars
        .iter()
        .map(|&a| (ShapeKind::Star, a, req(Some(a), Some(5.0), None, None)))
        .chain(tetrapods.iter().map(|&a| {
            (
                ShapeKind::Tetrapod,
                a,
                req(Some(a), None, Some(733.0), None),
            )
        }))
        .collect();
    for (kind, ar, r) in jobs {
        let load_start = loadavg();
        let p = packed(kind, r, count);
        let analysis = analyse(&p.packing, p.sphericity);
        let opts = StrengthOptions::of(StrengthModel::Fast);
        let (air, _) =
            judge(&p.packing, &analysis, load, &study_strength(), false, &opts).expect("judge");
        let (bed, _) =
            judge(&p.packing, &analysis, load, &study_strength(), true, &opts).expect("judge");
        let w = &air.worst_particles[0];
        let kpa = |x: Option<f64>| x.map_or("—".into(), |v| format!("{v:.0}"));
        println!(
            "| {} | {ar} | {:.3} | {} | {:.3e} | {:.3e} | {} / {} | {} | {:.1} / {:.2} | {:.1} | {:.2} |",
            kind.name(),
            p.sphericity,
            p.count,
            air.broken_fraction,
            bed.broken_fraction,
            kpa(air.load_at_0p1pct_broken_kpa),
            kpa(bed.load_at_0p1pct_broken_kpa),
            kpa(air.load_at_1pct_broken_kpa),
            w.peak_tensile_stress_mpa,
            w.averaged_stress_mpa,
            p.packing.stats.wall_s,
            air.strength_fast_wall_s
        );
        append(
            out,
            "sphericity",
            &json!({
                "shape": kind.name(), "ar": ar, "sphericity": p.sphericity, "bodies": p.count,
                "design_load_kpa": load, "air": air, "powder_bed": bed,
                "dem_wall_s": p.packing.stats.wall_s, "load_start": load_start, "load_end": loadavg(),
            }),
        );
    }
}

fn models(out: &PathBuf, count: usize, load: f64, top_n: usize) {
    println!(
        "| shape | body | contacts | peak frame / FE, MPa | FE / frame | where: frame → FE | V_eff frame / FE, mm³ | 50 % breaking load frame / FE, kPa | FE / frame | frame s | FE s | FE DOFs |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let jobs = [
        (ShapeKind::Tetrapod, req(Some(4.5), None, Some(733.0), None)),
        (
            ShapeKind::Tetrahedron,
            req(None, Some(3.0), None, Some(20.0)),
        ),
        (ShapeKind::Star, req(Some(3.0), Some(5.0), None, None)),
        (ShapeKind::Dolos, req(None, None, Some(733.0), None)),
    ];
    for (kind, r) in jobs {
        let load_start = loadavg();
        let p = packed(kind, r, count);
        let analysis = analyse(&p.packing, p.sphericity);
        let opts = StrengthOptions {
            fe_top_n: top_n,
            ..StrengthOptions::of(StrengthModel::Paper)
        };
        let (v, detail) =
            judge(&p.packing, &analysis, load, &study_strength(), false, &opts).expect("judge");
        let mut rows = Vec::new();
        for b in detail
            .strength
            .bodies
            .iter()
            .flatten()
            .filter(|b| b.paper.is_some())
        {
            let fe = b.paper.as_ref().unwrap();
            // The load at which this particle breaks with probability ½: λ^m R = ln 2.
            let m = detail.material.weibull_modulus;
            let half = |r: f64| load * (std::f64::consts::LN_2 / r).powf(1.0 / m);
            let (hf, he) = (half(b.fast.risk_of_rupture), half(fe.risk_of_rupture));
            println!(
                "| {} | {} | {} | {:.1} / {:.1} | {:.2} | {} → {} | {:.2e} / {:.2e} | {:.0} / {:.0} | {:.2} | {:.4} | {:.1} | {} |",
                kind.name(),
                b.body,
                fe.contacts,
                b.fast.peak_tensile_stress_mpa,
                fe.peak_tensile_stress_mpa,
                fe.peak_tensile_stress_mpa / b.fast.peak_tensile_stress_mpa,
                b.fast.peak_region,
                fe.peak_region,
                b.fast.effective_volume_mm3,
                fe.effective_volume_mm3,
                hf,
                he,
                he / hf,
                b.fast.wall_s,
                fe.wall_s,
                fe.fe_dofs.unwrap_or(0)
            );
            rows.push(json!({"body": b.body, "fast": b.fast, "paper": fe}));
        }
        append(
            out,
            "models",
            &json!({
                "shape": kind.name(), "sphericity": p.sphericity, "bodies": p.count, "design_load_kpa": load,
                "top_n": top_n, "rows": rows, "verdict": v, "dem_wall_s": p.packing.stats.wall_s,
                "load_start": load_start, "load_end": loadavg(),
            }),
        );
    }
}

fn main() {
    // `cargo bench` passes --bench; nothing else is read from the command line.
    let out = PathBuf::from(
        std::env::var("STRENGTH_OUT").unwrap_or_else(|_| "docs/figures/strength".into()),
    );
    let count = env_num("STRENGTH_COUNT", 60.0) as usize;
    let load = env_num("STRENGTH_LOAD_KPA", 700.0);
    let top_n = env_num("STRENGTH_TOP_N", 5.0) as usize;
    let modes = std::env::var("STRENGTH_MODE").unwrap_or_else(|_| "sphericity,models".into());
    println!("load at start: {}", loadavg());
    for m in modes.split(',') {
        match m.trim() {
            "sphericity" => sphericity(&out, count, load),
            "models" => models(&out, count, load, top_n),
            other => panic!("unknown STRENGTH_MODE {other}"),
        }
    }
    println!("load at end: {}", loadavg());
}
