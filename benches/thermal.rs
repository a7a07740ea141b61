//! Thermal stage benchmark: the stiff integrator's step-size/accuracy trade, the spatial
//! resolution trade, the explicit-method step count it avoids, and the shrinkage models' speed.
//!
//! Run: `cargo bench --bench thermal` (about two minutes on 2 cores; `-- --q-only` for the
//! MSC sensitivity table alone). Prints Markdown tables (docs/thermal.md). Times are medians of repeated runs, reported as ratios to the default
//! settings measured in the same run.

use aggfab::thermal::debinding::{
    DebindSettings, DebindingResult, GAS_CONSTANT_J_PER_MOL_K, debind,
};
use aggfab::thermal::fit;
use aggfab::thermal::part::{CuboidPose, PartGeometry};
use aggfab::thermal::program::{FurnaceProgram, KELVIN_OFFSET, StageRole};
use aggfab::thermal::stiff::Tolerances;
use aggfab::thermal::{self, Request, ShrinkageModel, ThermalMaterial};
use std::time::Instant;

struct Case {
    hollow: DebindingResult,
    full: DebindingResult,
    tga: DebindingResult,
    bed: f64,
    seconds: f64,
}

fn settings(cells: usize, rtol: f64) -> DebindSettings {
    DebindSettings {
        cells,
        tolerances: Tolerances {
            rtol,
            atol: rtol * 1e-4,
            h_max_s: f64::INFINITY,
        },
        sample_dt_s: 30.0,
    }
}

fn run_case(m: &ThermalMaterial, s: &DebindSettings, repeats: usize) -> Case {
    let study = FurnaceProgram::study();
    let tga = FurnaceProgram::tga_5c_per_min();
    let hollow = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
    let full = PartGeometry::calibration_cuboid(true, CuboidPose::Upright);
    let tetra = PartGeometry::study_tetrahedron();
    let mut times = Vec::new();
    let mut out = None;
    for _ in 0..repeats {
        let t0 = Instant::now();
        let h = debind(m, &study, &hollow, false, s).unwrap();
        let f = debind(m, &study, &full, false, s).unwrap();
        let t = debind(m, &tga, &PartGeometry::filament_piece(), false, s).unwrap();
        let ta = debind(m, &study, &tetra, false, s).unwrap();
        let tb = debind(m, &study, &tetra, true, s).unwrap();
        times.push(t0.elapsed().as_secs_f64());
        let p = |r: &DebindingResult| r.loss_after_role(StageRole::PartialDebinding).unwrap();
        out = Some((h, f, t, p(&tb) / p(&ta)));
    }
    times.sort_by(f64::total_cmp);
    let (hollow, full, tga, bed) = out.unwrap();
    Case {
        hollow,
        full,
        tga,
        bed,
        seconds: times[times.len() / 2],
    }
}

fn partial(r: &DebindingResult) -> f64 {
    r.loss_after_role(StageRole::PartialDebinding).unwrap()
}

fn steps(c: &Case) -> usize {
    c.hollow.stats.accepted + c.full.stats.accepted + c.tga.stats.accepted
}

/// Steps forward Euler would need on a wall in the study program: h < 2/λ_max with λ_max the
/// largest of the diffusion operator's 4·m·D_eff/Δx² and the reaction rates, integrated over
/// the program; `opening` is the pore-opening factor assumed throughout (1: closed, the lower
/// bound; exp κ: fully open, what the end of debinding reaches).
fn explicit_steps(m: &ThermalMaterial, cells: usize, thickness_mm: f64, opening: f64) -> f64 {
    let d = &m.debinding;
    let tl = FurnaceProgram::study().timeline();
    let dx = thickness_mm / cells as f64;
    let t_ref = d.diffusivity_ref_c + KELVIN_OFFSET;
    let mut n = 0.0;
    let dt = 60.0;
    let mut t = 0.0;
    while t < tl.duration_s() {
        let temp = tl.temp_k(t);
        let f = (-d.transport_activation_kj_per_mol * 1e3 / GAS_CONSTANT_J_PER_MOL_K
            * (1.0 / temp - 1.0 / t_ref))
            .exp();
        let mut lam: f64 = 0.0;
        for c in &d.components {
            let diff =
                4.0 * c.mobility * d.diffusivity_mm2_per_min / 60.0 * f * opening / (dx * dx);
            let k = (c.ln_a_per_s
                - c.activation_kj_per_mol * 1e3 / (GAS_CONSTANT_J_PER_MOL_K * temp))
                .exp();
            lam = lam.max(diff).max(k);
        }
        n += dt * lam / 2.0;
        t += dt;
    }
    n
}

/// The study program with its sintering segment changed.
fn variant(dwell_min: f64, peak_c: f64, rate: f64) -> FurnaceProgram {
    let text = thermal::program::STUDY_PROGRAM_TOML.replace(
        "rate_c_per_min = 5.0\nto_c = 1600.0\n[[stage.segment]]\nkind = \"dwell\"\ntime_min = 60.0",
        &format!("rate_c_per_min = {rate}\nto_c = {peak_c}\n[[stage.segment]]\nkind = \"dwell\"\ntime_min = {dwell_min}"),
    );
    assert_ne!(
        text,
        thermal::program::STUDY_PROGRAM_TOML,
        "study program layout changed"
    );
    FurnaceProgram::from_toml_str(&text, "variant").unwrap()
}

/// Kinetic shrinkage of the hollow cuboid on program variants, MSC refitted for each Q.
fn q_sensitivity(m0: &ThermalMaterial) {
    let part = PartGeometry::calibration_cuboid(false, CuboidPose::Upright);
    let vars = [
        ("study (1600 °C 1 h, 5 °C/min)", FurnaceProgram::study()),
        ("1600 °C 3 h", variant(180.0, 1600.0, 5.0)),
        ("1550 °C 1 h", variant(60.0, 1550.0, 5.0)),
        ("1500 °C 1 h", variant(60.0, 1500.0, 5.0)),
        ("1600 °C 1 h at 2 °C/min", variant(60.0, 1600.0, 2.0)),
        ("1650 °C 1 h", variant(60.0, 1650.0, 5.0)),
    ];
    println!("\n## MSC activation energy: 0 % infill total LD / PD (%), MSC refitted per Q\n");
    print!("| Q (kJ/mol) |");
    for (n, _) in &vars {
        print!(" {n} |");
    }
    println!("\n|---|{}", "---|".repeat(vars.len()));
    for q in [440.0, 600.0, 700.0] {
        let mut m = m0.clone();
        m.sintering.msc_activation_kj_per_mol = q;
        let f = fit::fit_sintering(&m, &FurnaceProgram::study()).unwrap();
        m.sintering.msc_ln_theta_mid = f.msc_ln_theta_mid;
        m.sintering.msc_width = f.msc_width;
        m.sintering.msc_ln_theta_reference = f.ln_theta_reference;
        print!("| {q} |");
        for (_, p) in &vars {
            let r = thermal::simulate(&Request {
                material: &m,
                program: p,
                part: &part,
                powder_bed: false,
                shrinkage_model: ShrinkageModel::Kinetic,
                mass_loss: false,
                settings: DebindSettings {
                    sample_dt_s: 120.0,
                    ..DebindSettings::default()
                },
            })
            .unwrap();
            print!(
                " {:.2} / {:.2} |",
                r.shrinkage.ld.total_pct, r.shrinkage.pd.total_pct
            );
        }
        println!();
    }
}

fn main() {
    let m = ThermalMaterial::study();
    if std::env::args().any(|a| a == "--q-only") {
        q_sensitivity(&m);
        return;
    }
    let default = DebindSettings::default();
    println!("# aggfab thermal benchmark\n");
    println!(
        "Cases per row: the study program on the hollow and 100 % infill cuboids, the 5 °C/min TGA on the \
filament piece, and the tetrahedron in air and in a powder bed (5 runs). Default: {} cells, rtol {:e}.\n",
        default.cells, default.tolerances.rtol
    );

    // 1. Temporal: tolerance sweep at the default cells against a tight reference.
    let reference = run_case(&m, &settings(default.cells, 1e-8), 1);
    let base = run_case(&m, &default, 5);
    println!(
        "## Step size vs accuracy (tolerance sweep, {} cells; reference rtol 1e-8)\n",
        default.cells
    );
    println!(
        "| rtol | accepted steps | rejected | time / default | Δ hollow partial (%) | Δ full partial (%) | Δ TGA peak 1 (°C) | Δ trapped gas, full (%) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for rtol in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
        let c = run_case(&m, &settings(default.cells, rtol), 5);
        let p1 = |c: &Case| fit::tga_peaks(&c.tga).0.unwrap_or(f64::NAN);
        println!(
            "| {rtol:e} | {} | {} | {:.2} | {:.2e} | {:.2e} | {:.2} | {:.2e} |",
            steps(&c),
            c.hollow.stats.rejected + c.full.stats.rejected + c.tga.stats.rejected,
            c.seconds / base.seconds,
            (partial(&c.hollow) - partial(&reference.hollow)).abs(),
            (partial(&c.full) - partial(&reference.full)).abs(),
            (p1(&c) - p1(&reference)).abs(),
            (c.full.defect.trapped_gas_pct - reference.full.defect.trapped_gas_pct).abs(),
        );
    }
    println!(
        "\nDefault settings: {:.3} s for the five runs.\n",
        base.seconds
    );

    // 2. Spatial: cells sweep at a tight tolerance against a fine reference.
    let fine = run_case(&m, &settings(96, 1e-7), 1);
    println!("## Cells across the wall vs accuracy (rtol 1e-6; reference 96 cells, rtol 1e-7)\n");
    println!(
        "| cells | accepted steps | time / default | hollow partial (%) | full partial (%) | powder-bed factor | trapped gas, full (%) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for cells in [3, 6, 12, 24, 48] {
        let c = run_case(&m, &settings(cells, 1e-6), 3);
        println!(
            "| {cells} | {} | {:.2} | {:.4} | {:.4} | {:.4} | {:.3} |",
            steps(&c),
            c.seconds / base.seconds,
            partial(&c.hollow),
            partial(&c.full),
            c.bed,
            c.full.defect.trapped_gas_pct
        );
    }
    println!(
        "| 96 (reference) | {} | — | {:.4} | {:.4} | {:.4} | {:.3} |\n",
        steps(&fine),
        partial(&fine.hollow),
        partial(&fine.full),
        fine.bed,
        fine.full.defect.trapped_gas_pct
    );

    // 3. Stiffness: what an explicit method would need.
    println!("## Stiffness\n");
    println!(
        "| wall | cells | implicit steps (default) | forward-Euler steps, pores closed | pores open | ratio (closed) |"
    );
    println!("|---|---|---|---|---|---|");
    for (label, r, l) in [
        ("hollow 0.6 mm", &base.hollow, 0.6),
        ("full 1.77 mm", &base.full, 1.77),
    ] {
        let lo = explicit_steps(&m, default.cells, l, 1.0);
        let hi = explicit_steps(&m, default.cells, l, m.debinding.pore_opening_ln_gain.exp());
        println!(
            "| {label} | {} | {} | {lo:.2e} | {hi:.2e} | {:.1e} |",
            default.cells,
            r.stats.accepted,
            lo / r.stats.accepted as f64
        );
    }

    // 4. Shrinkage model: empirical vs kinetic shrinkage (shrinkage only, as compensation asks).
    let p = FurnaceProgram::study();
    let part = PartGeometry::study_tetrahedron();
    let time = |fid: ShrinkageModel, reps: usize| {
        let mut ts = Vec::new();
        let mut last = None;
        for _ in 0..reps {
            let t0 = Instant::now();
            let r = thermal::simulate(&Request {
                material: &m,
                program: &p,
                part: &part,
                powder_bed: false,
                shrinkage_model: fid,
                mass_loss: false,
                settings: DebindSettings::default(),
            })
            .unwrap();
            ts.push(t0.elapsed().as_secs_f64());
            last = Some(r);
        }
        ts.sort_by(f64::total_cmp);
        (ts[ts.len() / 2], last.unwrap())
    };
    let (te, re) = time(ShrinkageModel::Empirical, 200);
    let (tk, rk) = time(ShrinkageModel::Kinetic, 5);
    println!("\n## Shrinkage model (study tetrahedron, study program, shrinkage only)\n");
    println!(
        "| model | time (s) | ratio to empirical | LD (%) | PD (%) | debinding steps | MSC evaluations |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (name, t, r) in [("empirical", te, &re), ("kinetic", tk, &rk)] {
        println!(
            "| {name} | {t:.2e} | {:.0} | {:.3} | {:.3} | {} | {} |",
            t / te,
            r.shrinkage.ld.total_pct,
            r.shrinkage.pd.total_pct,
            r.work.debinding_steps,
            r.work.sintering_kinetic_evaluations
        );
    }
    q_sensitivity(&m);
}
