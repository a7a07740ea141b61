//! The study's curves through the whole bridge (`dem_bridge::validate`), and the fidelity trade
//! of its presets (issue 5, "Must show" 2 and 3; docs/dem_bridge.md).
//!
//! Sweeps (env `CURVES_SWEEP`, comma-separated):
//! - `tetrapod`: tetrapods of 733 mm³, pour scene, AR list `CURVES_AR` (default 1.1 … 6):
//!   porosity (whole and core) against AR and sphericity Ψ.
//! - `star`: stars (jacks) of dp `CURVES_STAR_DP` mm (default 5, SPEC §4's compression dp),
//!   compress scene, L/dp list `CURVES_AR` (default 1.1 … 11): k of P(f) with its 95 % CI, the
//!   P(f) type and the stress tail (max and 99.9 % of i = I1/<I1>) against Ψ.
//! - `fidelity`: the cases of `CURVES_CASES` (default `pour-tetrapod-4.5,compress-sphere`;
//!   also `compress-star-3`) at every preset of `CURVES_PRESETS` (default fast,standard,paper):
//!   wall time and the deviation of porosity and k from `paper`.
//! - `report`: no runs; tables and figures from the records already in `CURVES_OUT`.
//!
//! Other knobs: `CURVES_PRESET` (the tetrapod/star sweeps' preset, default fast),
//! `CURVES_SEEDS` (default 1), `CURVES_COUNT` (bodies per run; default: from the preset's bed),
//! `CURVES_THREADS` (default 1), `CURVES_OUT` (records and SVGs, default
//! docs/figures/dem_bridge). Every run appends one JSON line to `CURVES_OUT/<sweep>.jsonl` and
//! one row to `CURVES_OUT/<sweep>.csv` (both rewritten atomically after each run, so a stopped
//! sweep keeps what it finished); a run whose key (sweep, shape, AR, preset, seed, count) is
//! already there is skipped, so an interrupted sweep resumes where it stopped. After the runs
//! the program prints the Markdown tables of every record in the directory and writes the
//! figures (`aggfab::report::plot`).
//!
//! `CURVES_SWEEP=tetrapod CURVES_SEEDS=1,2 nice -n 10 cargo bench --bench dem_bridge_curves`

use aggfab::dem::{Fidelity, SceneKind};
use aggfab::dem_bridge::forces::DistributionType;
use aggfab::dem_bridge::sintered::AnisotropicScale;
use aggfab::dem_bridge::strength::StrengthModel;
use aggfab::dem_bridge::validate::{BodySource, LoadModel, ValidateRequest, validate};
use aggfab::dem_bridge::verdict::{StrengthOptions, study_strength};
use aggfab::geometry::{Resolution, Shape, ShapeKind, ShapeRequest, measure, resolve};
use aggfab::report::plot::{Figure, Series, Style, render_svg};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The study's particle volume (SPEC §1), mm³.
const STUDY_VOLUME_MM3: f64 = 733.0;
/// Design load for the verdict (the CLI's default), kPa. Ratios i do not depend on it.
const DESIGN_LOAD_KPA: f64 = 700.0;

/// One run of the bridge, as recorded.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Record {
    sweep: String,
    case: String,
    shape: String,
    scene: String,
    ar: f64,
    dp_mm: f64,
    volume_mm3: f64,
    sphericity: f64,
    convexity: f64,
    preset: String,
    seed: u64,
    /// The body count asked for (`CURVES_COUNT`); `None`: the preset's bed.
    #[serde(default)]
    count: Option<usize>,
    threads: usize,
    bodies: usize,
    porosity: f64,
    porosity_interior: f64,
    coordination: f64,
    particle_contacts: usize,
    k_tail: Option<f64>,
    k_tail_ci: Option<[f64; 2]>,
    tail_contacts: Option<usize>,
    dist_type: Option<String>,
    low_force_depletion: Option<f64>,
    pf: Option<Vec<f64>>,
    max_i: f64,
    q999_i: f64,
    q99_i: Option<f64>,
    stress_particles: Option<usize>,
    stress_region: String,
    bed_height_mm: f64,
    container_diameter_mm: f64,
    dt_s: f64,
    steps: u64,
    simulated_s: f64,
    settled: bool,
    stop_reason: String,
    max_overlap_dp_run: f64,
    max_overlap_dp: f64,
    ke_per_body_j: f64,
    warnings: Vec<String>,
    /// The DEM run's wall time, and the whole bridge's (shape, template, run, analysis).
    dem_wall_s: f64,
    wall_s: f64,
    load_start: String,
    load_end: String,
    started_utc_s: u64,
}

/// Whether a record is the result of a job (for resuming a sweep).
fn matches(r: &Record, job: &Job) -> bool {
    r.sweep == job.sweep
        && r.case == job.case
        && r.shape == job.kind.name()
        && r.scene == job.scene.name()
        && (r.ar - job.ar).abs() < 1e-9
        && r.preset == job.preset.name()
        && r.seed == job.seed
        && r.count == job.count
        && job.dp_mm.is_none_or(|d| (r.dp_mm - d).abs() < 1e-6)
}

fn env_list<T: std::str::FromStr>(name: &str, default: &str) -> Vec<T> {
    std::env::var(name)
        .unwrap_or_else(|_| default.to_string())
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            s.trim()
                .parse()
                .unwrap_or_else(|_| panic!("{name}: cannot read '{s}'"))
        })
        .collect()
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .split_whitespace()
        .take(3)
        .collect::<Vec<_>>()
        .join(" ")
}

/// What to run.
#[derive(Clone, Debug)]
struct Job {
    sweep: &'static str,
    case: String,
    kind: ShapeKind,
    scene: SceneKind,
    ar: f64,
    /// Either a fixed dp or a fixed volume.
    dp_mm: Option<f64>,
    volume_mm3: Option<f64>,
    preset: Fidelity,
    seed: u64,
    count: Option<usize>,
}

fn run(job: &Job, threads: usize) -> Record {
    let load_start = loadavg();
    let started_utc_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let t0 = Instant::now();
    let shape: Shape = if job.kind == ShapeKind::Sphere {
        Shape::build(ShapeKind::Sphere, 1.0, job.dp_mm.expect("sphere dp")).expect("sphere")
    } else {
        let req = ShapeRequest {
            ar: Some(job.ar),
            dp_mm: job.dp_mm,
            volume_mm3: job.volume_mm3,
            sphericity: None,
            edge_mm: None,
        };
        resolve(job.kind, &req, None, Resolution::Standard).expect("shape")
    };
    let metrics = measure(&shape, Resolution::Standard);
    let scale = AnisotropicScale::from_shrinkage_pct(0.0, 0.0, shape.pd).expect("identity");
    let req = ValidateRequest {
        body: BodySource::Shape {
            shape: shape.clone(),
            scale,
        },
        scene: job.scene,
        profile: None,
        count: job.count,
        fidelity: job.preset,
        threads: Some(threads),
        seed: job.seed,
        design_load_kpa: DESIGN_LOAD_KPA,
        // The study's own loads (a pour's weight, the 500 N piston), as SPEC §4 ran them.
        load_model: LoadModel::Linear,
        strength: study_strength(),
        powder_bed: false,
        resolution: Resolution::Standard,
        strength_options: StrengthOptions::of(StrengthModel::Fast),
        checkpoint: None,
        checkpoint_every_s: 60.0,
    };
    let v = validate(&req, None).unwrap_or_else(|e| panic!("{}: {e}", job.case));
    let wall_s = t0.elapsed().as_secs_f64();
    let a = &v.analysis;
    let s = &v.packing.stats;
    let f = a.forces.as_ref();
    Record {
        sweep: job.sweep.to_string(),
        case: job.case.clone(),
        shape: job.kind.name().to_string(),
        scene: job.scene.name().to_string(),
        ar: job.ar,
        dp_mm: shape.dp_mm,
        volume_mm3: metrics.volume_mm3,
        sphericity: metrics.sphericity,
        convexity: metrics.convexity,
        preset: job.preset.name().to_string(),
        seed: job.seed,
        count: job.count,
        threads,
        bodies: a.bodies,
        porosity: a.porosity,
        porosity_interior: a.porosity_interior,
        coordination: a.coordination,
        particle_contacts: a.particle_contacts,
        k_tail: f.map(|f| f.k_tail),
        k_tail_ci: f.map(|f| f.k_tail_ci),
        tail_contacts: f.map(|f| f.tail_contacts),
        dist_type: f.map(|f| match f.dist_type {
            DistributionType::A => "A".to_string(),
            DistributionType::B => "B".to_string(),
        }),
        low_force_depletion: f.map(|f| f.low_force_depletion),
        pf: f.map(|f| f.p.clone()),
        max_i: v.verdict.max_stress_ratio,
        q999_i: v.verdict.q999_stress_ratio,
        q99_i: a.stress.as_ref().map(|d| d.q99_ratio),
        stress_particles: a.stress.as_ref().map(|d| d.particles),
        stress_region: a.stress_region.to_string(),
        bed_height_mm: s.bed_height_m * 1e3,
        container_diameter_mm: 2.0 * v.packing.container.radius_m * 1e3,
        dt_s: s.dt_s,
        steps: s.steps,
        simulated_s: s.simulated_s,
        settled: s.settled,
        stop_reason: s.stop_reason.clone(),
        max_overlap_dp_run: s.max_overlap_dp_run,
        max_overlap_dp: s.max_overlap_dp,
        ke_per_body_j: s.kinetic_energy_per_body_j,
        warnings: s.warnings.clone(),
        dem_wall_s: s.wall_s,
        wall_s,
        load_start,
        load_end: loadavg(),
        started_utc_s,
    }
}

fn read_records(path: &Path) -> Vec<Record> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .collect()
}

/// The records of one sweep as CSV, one run a row (P(f) and the warnings left out).
fn write_csv(path: &Path, records: &[Record]) {
    let opt = |x: Option<f64>| x.map(|v| format!("{v}")).unwrap_or_default();
    let mut text = String::from(
        "sweep,case,shape,scene,ar,dp_mm,volume_mm3,sphericity,convexity,preset,seed,count,\
         threads,bodies,porosity,porosity_interior,coordination,particle_contacts,k_tail,k_tail_ci_lo,\
         k_tail_ci_hi,tail_contacts,dist_type,low_force_depletion,max_i,q999_i,q99_i,\
         bed_height_mm,container_diameter_mm,dt_s,steps,simulated_s,settled,\
         max_overlap_dp_run,dem_wall_s,wall_s,load_start,load_end\n",
    );
    for r in records {
        let ci = r
            .k_tail_ci
            .map(|c| (Some(c[0]), Some(c[1])))
            .unwrap_or((None, None));
        let row = [
            r.sweep.clone(),
            r.case.clone(),
            r.shape.clone(),
            r.scene.clone(),
            format!("{}", r.ar),
            format!("{}", r.dp_mm),
            format!("{}", r.volume_mm3),
            format!("{}", r.sphericity),
            format!("{}", r.convexity),
            r.preset.clone(),
            format!("{}", r.seed),
            r.count.map(|c| c.to_string()).unwrap_or_default(),
            format!("{}", r.threads),
            format!("{}", r.bodies),
            format!("{}", r.porosity),
            format!("{}", r.porosity_interior),
            format!("{}", r.coordination),
            format!("{}", r.particle_contacts),
            opt(r.k_tail),
            opt(ci.0),
            opt(ci.1),
            r.tail_contacts.map(|c| c.to_string()).unwrap_or_default(),
            r.dist_type.clone().unwrap_or_default(),
            opt(r.low_force_depletion),
            format!("{}", r.max_i),
            format!("{}", r.q999_i),
            opt(r.q99_i),
            format!("{}", r.bed_height_mm),
            format!("{}", r.container_diameter_mm),
            format!("{}", r.dt_s),
            format!("{}", r.steps),
            format!("{}", r.simulated_s),
            format!("{}", r.settled),
            format!("{}", r.max_overlap_dp_run),
            format!("{}", r.dem_wall_s),
            format!("{}", r.wall_s),
            r.load_start.clone(),
            r.load_end.clone(),
        ];
        text.push_str(&row.join(","));
        text.push('\n');
    }
    aggfab::output::write_bytes_atomic(path, &[], text.as_bytes()).expect("CSV written");
}

fn write_records(path: &Path, records: &[Record]) {
    let mut text = String::new();
    for r in records {
        text.push_str(&serde_json::to_string(r).expect("record encodes"));
        text.push('\n');
    }
    aggfab::output::write_bytes_atomic(path, &[], text.as_bytes()).expect("records written");
}

fn jobs(sweep: &str) -> Vec<Job> {
    let seeds: Vec<u64> = env_list("CURVES_SEEDS", "1");
    let preset: Fidelity = std::env::var("CURVES_PRESET")
        .unwrap_or_else(|_| "fast".into())
        .parse()
        .expect("CURVES_PRESET: fast, standard or paper");
    let count: Option<usize> = env_list::<usize>("CURVES_COUNT", "").first().copied();
    let mut out = Vec::new();
    match sweep {
        "tetrapod" => {
            for ar in env_list::<f64>("CURVES_AR", "1.1,1.5,2,2.5,3,4,4.5,5,6") {
                for &seed in &seeds {
                    out.push(Job {
                        sweep: "tetrapod",
                        case: format!("pour-tetrapod-{ar}"),
                        kind: ShapeKind::Tetrapod,
                        scene: SceneKind::Pour,
                        ar,
                        dp_mm: None,
                        volume_mm3: Some(STUDY_VOLUME_MM3),
                        preset,
                        seed,
                        count,
                    });
                }
            }
        }
        "star" => {
            let dp: f64 = env_list("CURVES_STAR_DP", "5")[0];
            for ar in env_list::<f64>("CURVES_AR", "1.1,1.5,2,2.5,3,4,5,6,8,11") {
                for &seed in &seeds {
                    out.push(Job {
                        sweep: "star",
                        case: format!("compress-star-{ar}"),
                        kind: ShapeKind::Star,
                        scene: SceneKind::Compress,
                        ar,
                        dp_mm: Some(dp),
                        volume_mm3: None,
                        preset,
                        seed,
                        count,
                    });
                }
            }
        }
        "fidelity" => {
            let presets: Vec<Fidelity> = env_list("CURVES_PRESETS", "fast,standard,paper");
            for case in env_list::<String>("CURVES_CASES", "pour-tetrapod-4.5,compress-sphere") {
                let (kind, scene, ar, dp, vol) = match case.as_str() {
                    "pour-tetrapod-4.5" => (
                        ShapeKind::Tetrapod,
                        SceneKind::Pour,
                        4.5,
                        None,
                        Some(STUDY_VOLUME_MM3),
                    ),
                    "compress-sphere" => {
                        (ShapeKind::Sphere, SceneKind::Compress, 1.0, Some(5.0), None)
                    }
                    "compress-star-3" => {
                        (ShapeKind::Star, SceneKind::Compress, 3.0, Some(5.0), None)
                    }
                    other => panic!(
                        "CURVES_CASES: unknown case '{other}' (pour-tetrapod-4.5, compress-sphere, compress-star-3)"
                    ),
                };
                for &p in &presets {
                    for &seed in &seeds {
                        out.push(Job {
                            sweep: "fidelity",
                            case: case.clone(),
                            kind,
                            scene,
                            ar,
                            dp_mm: dp,
                            volume_mm3: vol,
                            preset: p,
                            seed,
                            count,
                        });
                    }
                }
            }
        }
        "report" => {}
        other => panic!("CURVES_SWEEP: unknown sweep '{other}' (tetrapod, star, fidelity, report)"),
    }
    out
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    (m, sd)
}

fn fmt_ms(m: f64, sd: f64, digits: usize) -> String {
    if sd.is_finite() {
        format!("{m:.digits$} ± {sd:.digits$}")
    } else {
        format!("{m:.digits$}")
    }
}

/// Records grouped by (preset, AR), in AR order.
fn by_point(records: &[&Record]) -> BTreeMap<(String, i64), Vec<Record>> {
    let mut m: BTreeMap<(String, i64), Vec<Record>> = BTreeMap::new();
    for r in records {
        m.entry((r.preset.clone(), (r.ar * 1000.0).round() as i64))
            .or_default()
            .push((*r).clone());
    }
    m
}

fn tetrapod_report(records: &[Record], out: &Path) {
    let recs: Vec<&Record> = records.iter().filter(|r| r.sweep == "tetrapod").collect();
    if recs.is_empty() {
        return;
    }
    println!("\n### Tetrapods, 733 mm³, pour scene: porosity against AR and Ψ\n");
    println!(
        "| preset | AR | dp mm | Ψ | Ω | seeds | bodies | bed mm | porosity | porosity_interior | coordination | wall s | settled |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let groups = by_point(&recs);
    let mut fig_psi = Figure::new(
        "Tetrapods (733 mm³), pour: porosity against sphericity",
        "sphericity Ψ",
        "porosity ε",
    );
    let mut fig_ar = Figure::new(
        "Tetrapods (733 mm³), pour: porosity against AR",
        "AR = L/dp",
        "porosity ε",
    );
    let presets: Vec<String> = {
        let mut p: Vec<String> = groups.keys().map(|k| k.0.clone()).collect();
        p.dedup();
        p
    };
    for preset in &presets {
        let (mut psi, mut ar, mut eps, mut core) = (vec![], vec![], vec![], vec![]);
        // Every run (seed) as a point, to show the scatter around the mean lines.
        let (mut run_psi, mut run_ar, mut run_eps, mut run_core) = (vec![], vec![], vec![], vec![]);
        for ((p, _), rs) in groups.iter().filter(|(k, _)| &k.0 == preset) {
            for r in rs {
                run_psi.push(r.sphericity);
                run_ar.push(r.ar);
                run_eps.push(r.porosity);
                run_core.push(r.porosity_interior);
            }
            let (e, esd) = mean_sd(&rs.iter().map(|r| r.porosity).collect::<Vec<_>>());
            let (c, csd) = mean_sd(&rs.iter().map(|r| r.porosity_interior).collect::<Vec<_>>());
            let (z, _) = mean_sd(&rs.iter().map(|r| r.coordination).collect::<Vec<_>>());
            let (w, _) = mean_sd(&rs.iter().map(|r| r.wall_s).collect::<Vec<_>>());
            let (h, _) = mean_sd(&rs.iter().map(|r| r.bed_height_mm).collect::<Vec<_>>());
            let r0 = &rs[0];
            println!(
                "| {p} | {} | {:.2} | {:.3} | {:.3} | {} | {} | {:.0} | {} | {} | {:.2} | {:.0} | {} |",
                r0.ar,
                r0.dp_mm,
                r0.sphericity,
                r0.convexity,
                rs.len(),
                r0.bodies,
                h,
                fmt_ms(e, esd, 3),
                fmt_ms(c, csd, 3),
                z,
                w,
                rs.iter().filter(|r| r.settled).count()
            );
            psi.push(r0.sphericity);
            ar.push(r0.ar);
            eps.push(e);
            core.push(c);
        }
        for (fig, x, run_x) in [(&mut fig_psi, &psi, &run_psi), (&mut fig_ar, &ar, &run_ar)] {
            *fig = fig
                .clone()
                .with(Series::new(
                    format!("whole, mean ({preset})"),
                    x.clone(),
                    eps.clone(),
                    Style::Line,
                ))
                .with(Series::new(
                    format!("core, mean ({preset})"),
                    x.clone(),
                    core.clone(),
                    Style::Line,
                ))
                .with(Series::new(
                    format!("whole, each seed ({preset})"),
                    run_x.clone(),
                    run_eps.clone(),
                    Style::Points,
                ))
                .with(Series::new(
                    format!("core, each seed ({preset})"),
                    run_x.clone(),
                    run_core.clone(),
                    Style::Points,
                ));
        }
    }
    save(&fig_psi, &out.join("tetrapod_porosity_vs_sphericity.svg"));
    save(&fig_ar, &out.join("tetrapod_porosity_vs_ar.svg"));
}

fn star_report(records: &[Record], out: &Path) {
    let recs: Vec<&Record> = records.iter().filter(|r| r.sweep == "star").collect();
    if recs.is_empty() {
        return;
    }
    println!("\n### Stars, compress scene: force tail k and stress tail against Ψ\n");
    println!(
        "| preset | L/dp | dp mm | Ψ | seeds | bodies | porosity_interior | contacts | k [95 % CI] | type (depletion) | max i | 99.9 % i | 99 % i | wall s |"
    );
    println!(
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    let groups = by_point(&recs);
    let presets: Vec<String> = {
        let mut p: Vec<String> = groups.keys().map(|k| k.0.clone()).collect();
        p.dedup();
        p
    };
    let mut fig_k = Figure::new(
        "Stars, compress: tail rate k of P(f) (95 % CI) against sphericity",
        "sphericity Ψ",
        "k",
    );
    let mut fig_s = Figure::new(
        "Stars, compress: stress tail i = I1/<I1> against sphericity",
        "sphericity Ψ",
        "i",
    );
    let mut fig_pf = Figure::new("Stars, compress: P(f)", "f = Fn/<Fn>", "P(f)").log_y();
    for preset in &presets {
        let (mut psi, mut k, mut lo, mut hi, mut mx, mut q) =
            (vec![], vec![], vec![], vec![], vec![], vec![]);
        let (mut run_psi, mut run_k, mut run_max) = (vec![], vec![], vec![]);
        for ((p, _), rs) in groups.iter().filter(|(k, _)| &k.0 == preset) {
            for r in rs {
                run_psi.push(r.sphericity);
                run_k.push(r.k_tail.unwrap_or(f64::NAN));
                run_max.push(r.max_i);
            }
            let r0 = &rs[0];
            let ks: Vec<f64> = rs.iter().filter_map(|r| r.k_tail).collect();
            let (km, ksd) = mean_sd(&ks);
            let (mxm, mxsd) = mean_sd(&rs.iter().map(|r| r.max_i).collect::<Vec<_>>());
            let (qm, qsd) = mean_sd(&rs.iter().map(|r| r.q999_i).collect::<Vec<_>>());
            let (q99, _) = mean_sd(&rs.iter().filter_map(|r| r.q99_i).collect::<Vec<_>>());
            let (c, _) = mean_sd(&rs.iter().map(|r| r.porosity_interior).collect::<Vec<_>>());
            let (w, _) = mean_sd(&rs.iter().map(|r| r.wall_s).collect::<Vec<_>>());
            let ci = r0.k_tail_ci.unwrap_or([f64::NAN; 2]);
            let types: Vec<String> = rs
                .iter()
                .map(|r| {
                    format!(
                        "{} ({:.2})",
                        r.dist_type.clone().unwrap_or("-".into()),
                        r.low_force_depletion.unwrap_or(f64::NAN)
                    )
                })
                .collect();
            let ci_text = if rs.len() == 1 {
                format!("{km:.3} [{:.3}, {:.3}]", ci[0], ci[1])
            } else {
                format!(
                    "{} (seed 1: [{:.3}, {:.3}])",
                    fmt_ms(km, ksd, 3),
                    ci[0],
                    ci[1]
                )
            };
            println!(
                "| {p} | {} | {:.2} | {:.3} | {} | {} | {:.3} | {} | {ci_text} | {} | {} | {} | {:.2} | {:.0} |",
                r0.ar,
                r0.dp_mm,
                r0.sphericity,
                rs.len(),
                r0.bodies,
                c,
                r0.particle_contacts,
                types.join(", "),
                fmt_ms(mxm, mxsd, 2),
                fmt_ms(qm, qsd, 2),
                q99,
                w
            );
            psi.push(r0.sphericity);
            k.push(km);
            lo.push(ci[0]);
            hi.push(ci[1]);
            mx.push(mxm);
            q.push(qm);
            // P(f) of seed 1 for three stars: near-sphere, SPEC's L/dp 3, the longest.
            if let Some(pf) = &r0.pf
                && [1.1, 3.0, 11.0].iter().any(|a| (a - r0.ar).abs() < 1e-9)
            {
                let f: Vec<f64> = (0..pf.len()).map(|i| (i as f64 + 0.5) * 0.2).collect();
                fig_pf = fig_pf.with(Series::new(
                    format!(
                        "L/dp {} (Ψ {:.2}, {p}, seed {})",
                        r0.ar, r0.sphericity, r0.seed
                    ),
                    f,
                    pf.clone(),
                    Style::Line,
                ));
            }
        }
        fig_k = fig_k
            .with(Series::new(
                format!("k, mean ({preset})"),
                psi.clone(),
                k,
                Style::Line,
            ))
            .with(Series::new(
                format!("k, each seed ({preset})"),
                run_psi.clone(),
                run_k,
                Style::Points,
            ))
            .with(Series::new(
                format!("95 % CI low, seed 1 ({preset})"),
                psi.clone(),
                lo,
                Style::Points,
            ))
            .with(Series::new(
                format!("95 % CI high, seed 1 ({preset})"),
                psi.clone(),
                hi,
                Style::Points,
            ));
        fig_s = fig_s
            .with(Series::new(
                format!("max i, mean ({preset})"),
                psi.clone(),
                mx,
                Style::Line,
            ))
            .with(Series::new(
                format!("99.9 % i, mean ({preset})"),
                psi.clone(),
                q,
                Style::Line,
            ))
            .with(Series::new(
                format!("max i, each seed ({preset})"),
                run_psi,
                run_max,
                Style::Points,
            ));
    }
    save(&fig_k, &out.join("star_k_vs_sphericity.svg"));
    save(&fig_s, &out.join("star_stress_tail_vs_sphericity.svg"));
    save(&fig_pf, &out.join("star_force_distributions.svg"));
}

fn fidelity_report(records: &[Record], out: &Path) {
    let recs: Vec<&Record> = records.iter().filter(|r| r.sweep == "fidelity").collect();
    if recs.is_empty() {
        return;
    }
    println!("\n### Fidelity presets: wall time and deviation from `paper`\n");
    println!(
        "| case | preset | seeds | bodies | cylinder mm | bed mm | dt s | steps | wall s | porosity | Δ vs paper | porosity_interior | Δ vs paper | k | Δ vs paper | max i | 99.9 % i | settled | load |"
    );
    println!(
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    // A case is a body and a scene at a body count: each preset's own bed, or one count for all.
    let mut cases: Vec<(String, Option<usize>)> =
        recs.iter().map(|r| (r.case.clone(), r.count)).collect();
    cases.sort();
    cases.dedup();
    let mut fig = Figure::new(
        "Bridge presets: |Δ porosity_interior| vs paper against wall time",
        "wall time, s",
        "|Δ porosity_interior|",
    );
    for (case_name, count) in &cases {
        let case = &match count {
            Some(n) => format!("{case_name}, {n} bodies at every preset"),
            None => format!("{case_name}, each preset's bed"),
        };
        let of = |p: &str| -> Vec<&Record> {
            recs.iter()
                .filter(|r| &r.case == case_name && r.count == *count && r.preset == p)
                .copied()
                .collect()
        };
        let paper = of("paper");
        let pm =
            |f: &dyn Fn(&Record) -> f64| mean_sd(&paper.iter().map(|r| f(r)).collect::<Vec<_>>()).0;
        let (pe, pc, pk) = (
            pm(&|r| r.porosity),
            pm(&|r| r.porosity_interior),
            pm(&|r| r.k_tail.unwrap_or(f64::NAN)),
        );
        let (mut xs, mut ys) = (vec![], vec![]);
        for preset in ["fast", "standard", "paper"] {
            let rs = of(preset);
            if rs.is_empty() {
                continue;
            }
            let col =
                |f: &dyn Fn(&Record) -> f64| mean_sd(&rs.iter().map(|r| f(r)).collect::<Vec<_>>());
            let (e, esd) = col(&|r| r.porosity);
            let (c, csd) = col(&|r| r.porosity_interior);
            let (k, ksd) = col(&|r| r.k_tail.unwrap_or(f64::NAN));
            let (w, _) = col(&|r| r.wall_s);
            let (mx, _) = col(&|r| r.max_i);
            let (q, _) = col(&|r| r.q999_i);
            let (h, _) = col(&|r| r.bed_height_mm);
            let dev = |x: f64, p: f64, d: usize| {
                if p.is_finite() && preset != "paper" {
                    format!("{:+.d$}", x - p)
                } else {
                    "—".to_string()
                }
            };
            let r0 = rs[0];
            println!(
                "| {case} | {preset} | {} | {} | {:.0} | {:.0} | {:.2e} | {} | {:.0} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {}/{} | {} → {} |",
                rs.len(),
                r0.bodies,
                r0.container_diameter_mm,
                h,
                r0.dt_s,
                r0.steps,
                w,
                fmt_ms(e, esd, 3),
                dev(e, pe, 3),
                fmt_ms(c, csd, 3),
                dev(c, pc, 3),
                fmt_ms(k, ksd, 3),
                dev(k, pk, 3),
                mx,
                q,
                rs.iter().filter(|r| r.settled).count(),
                rs.len(),
                r0.load_start,
                r0.load_end
            );
            if preset != "paper" && pc.is_finite() {
                xs.push(w);
                ys.push((c - pc).abs());
            }
        }
        fig = fig.with(Series::new(case.clone(), xs, ys, Style::Points));
    }
    save(&fig, &out.join("fidelity_porosity_deviation.svg"));
}

fn save(fig: &Figure, path: &Path) {
    let svg = render_svg(fig).expect("figure renders");
    aggfab::output::write_bytes_atomic(path, &[], svg.as_bytes()).expect("figure written");
    println!("\nwrote {}", path.display());
}

fn main() {
    let out = PathBuf::from(
        std::env::var("CURVES_OUT").unwrap_or_else(|_| "docs/figures/dem_bridge".into()),
    );
    std::fs::create_dir_all(&out).expect("CURVES_OUT is writable");
    let threads: usize = env_list("CURVES_THREADS", "1")[0];
    let sweeps: Vec<String> = env_list("CURVES_SWEEP", "tetrapod");
    println!(
        "# dem_bridge_curves: sweeps {sweeps:?}, {threads} threads, out {} (load {})",
        out.display(),
        loadavg()
    );
    for sweep in &sweeps {
        let path = out.join(format!("{sweep}.jsonl"));
        let mut records = read_records(&path);
        for job in jobs(sweep) {
            let done = records.iter().any(|r| matches(r, &job));
            if done {
                println!(
                    "skip {} {} seed {} (recorded)",
                    job.case,
                    job.preset.name(),
                    job.seed
                );
                continue;
            }
            let r = run(&job, threads);
            println!(
                "done {} {} seed {}: {} bodies, ε {:.4} core {:.4}, k {:?}, max i {:.2}, q999 i {:.2}, {:.1} s wall (load {} → {}), {}",
                r.case,
                r.preset,
                r.seed,
                r.bodies,
                r.porosity,
                r.porosity_interior,
                r.k_tail,
                r.max_i,
                r.q999_i,
                r.wall_s,
                r.load_start,
                r.load_end,
                r.stop_reason
            );
            records.push(r);
            write_records(&path, &records);
            write_csv(&path.with_extension("csv"), &records);
        }
        if !records.is_empty() {
            write_csv(&path.with_extension("csv"), &records);
        }
    }
    let mut all = Vec::new();
    for name in ["tetrapod", "star", "fidelity"] {
        all.extend(read_records(&out.join(format!("{name}.jsonl"))));
    }
    tetrapod_report(&all, &out);
    star_report(&all, &out);
    fidelity_report(&all, &out);
}
