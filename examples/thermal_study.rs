//! The measurements of docs/thermal.md that no single CLI call gives: the sintering-peak and
//! dwell sweeps (Markdown tables and SVGs) and the four calibration cuboids, built, sliced and
//! predicted locally against SPEC §3's table.
//!
//! Run: `cargo run --release --example thermal_study -- docs/figures` (writes
//! `thermal-peak-sweep.svg` and `thermal-dwell-sweep.svg` there; about a minute on 2 cores).

use aggfab::Result;
use aggfab::geometry::Vec3;
use aggfab::thermal::sintering::ShrinkageModel;
use aggfab::thermal::sintering::sweep::{self, largest_step};
use aggfab::thermal::{self, CuboidPose, FurnaceProgram, ThermalMaterial, calibration_parts, spec};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<()> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    let m = ThermalMaterial::study();
    let base = FurnaceProgram::study();

    let t = Instant::now();
    let peaks: Vec<f64> = (0..=25).map(|i| 1400.0 + 10.0 * i as f64).collect();
    let by_peak = sweep::peak_sweep(&m, &base, &peaks)?;
    let dwells: Vec<f64> = (0..=14).map(|i| 30.0 + 15.0 * i as f64).collect();
    let by_dwell = sweep::dwell_sweep(&m, &base, &dwells)?;
    let secs = t.elapsed().as_secs_f64();
    println!("## Peak sweep (1 h dwell)\n\n{}", sweep::markdown(&by_peak));
    println!("## Dwell sweep (1600 °C)\n\n{}", sweep::markdown(&by_dwell));
    let (sp, ip) = largest_step(&by_peak);
    let (sd, id) = largest_step(&by_dwell);
    println!(
        "largest step between neighbours: peak sweep {sp:.3} % ({:.0}→{:.0} °C), dwell sweep {sd:.3} % ({:.2}→{:.2} h); {} programs in {secs:.1} s\n",
        by_peak[ip].peak_c,
        by_peak[ip + 1].peak_c,
        by_dwell[id].dwell_min / 60.0,
        by_dwell[id + 1].dwell_min / 60.0,
        by_peak.len() + by_dwell.len()
    );
    let svg = sweep::render(
        &by_peak,
        &peaks,
        "Sintering peak sweep (1 h dwell, study program otherwise)",
        "sintering peak (°C)",
    )?;
    aggfab::output::write_bytes_atomic(&dir.join("thermal-peak-sweep.svg"), &[], svg.as_bytes())?;
    let hours: Vec<f64> = dwells.iter().map(|d| d / 60.0).collect();
    let svg = sweep::render(
        &by_dwell,
        &hours,
        "Sintering dwell sweep (1600 °C, study program otherwise)",
        "dwell at the peak (h)",
    )?;
    aggfab::output::write_bytes_atomic(&dir.join("thermal-dwell-sweep.svg"), &[], svg.as_bytes())?;

    // The four cuboids, sliced and predicted locally (the default model on the study program).
    let sp = sweep::structures_in(&m, &base, ShrinkageModel::Auto, 120.0)?;
    let strains = sp.strains();
    println!("## Calibration cuboids, local prediction vs SPEC §3\n");
    println!(
        "| cuboid | LD (%) | PD (%) | SPEC LD (%) | SPEC PD (%) | time (s) |\n|---|---|---|---|---|---|"
    );
    let solid_ld = combine(spec::PRESINTER_SOLID_LD_PCT, spec::SINTER_SOLID_LD_PCT);
    let solid_pd = combine(spec::PRESINTER_SOLID_PD_PCT, spec::SINTER_SOLID_PD_PCT);
    for full in [false, true] {
        for pose in [CuboidPose::Recumbent, CuboidPose::Upright] {
            let t = Instant::now();
            let print = calibration_parts::cuboid_print(full, pose)?;
            let mesh = calibration_parts::cuboid_mesh(pose);
            let run = thermal::predict_local(
                &strains,
                &print.regions,
                Vec3::z(),
                Some(&mesh),
                &[],
                &thermal::distortion::LocalSettings::default(),
            )?;
            let p = &run.prediction;
            let (ld, pd) = if full {
                (solid_ld, solid_pd)
            } else {
                (spec::TOTAL_HOLLOW_LD_PCT, spec::TOTAL_HOLLOW_PD_PCT)
            };
            println!(
                "| {} | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.2} |",
                print.part.label,
                p.shrinkage_ld_pct,
                p.shrinkage_ld_sd_pct,
                p.shrinkage_pd_pct,
                p.shrinkage_pd_sd_pct,
                ld.0,
                ld.1,
                pd.0,
                pd.1,
                t.elapsed().as_secs_f64()
            );
        }
    }
    Ok(())
}

/// Two stages' SPEC shrinkages (mean, SD) combined: `1 − (1 − a)(1 − b)`, SDs in quadrature.
fn combine(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (
        100.0 * (1.0 - (1.0 - a.0 / 100.0) * (1.0 - b.0 / 100.0)),
        a.1.hypot(b.1),
    )
}
