//! `aggfab thermal`: the furnace simulation of a part (debinding mass loss, defect risk,
//! sintering shrinkage), its curves as CSV and SVG, and `--fit`, the calibration routine.

use aggfab::output::write_atomic;
use aggfab::thermal::{
    self, DebindSettings, Fidelity, FurnaceProgram, PartGeometry, Request, ThermalMaterial,
};
use aggfab::{Error, Result};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args)]
#[command(
    after_help = "Without --infill/--wall-mm the part is the study's printed tetrahedron (hollow upright rods, \
50 % infill horizontal rods); without --program the study's three-stage program \
(profiles/furnace/study-three-stage.toml); without --material the study feedstock \
(profiles/material/alumina-eva-50.toml).\n\
Examples:\n  aggfab thermal --json\n  aggfab thermal --infill 1 --program profiles/furnace/tga-5c-per-min.toml\n  \
aggfab thermal --infill 0 --wall-mm 0.6 --powder-bed --plot furnace.svg --csv furnace.csv\n  \
aggfab thermal --fit            (refit the [debinding] and [sintering] parameters; prints the facts)"
)]
pub struct ThermalArgs {
    /// Infill fraction of the part, 0..1 (0: hollow, contour only)
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub infill: Option<f64>,
    /// Wall thickness, mm: the diffusion path (bead width × perimeters for hollow walls, half
    /// the solid section for infilled ones); default 0.6 hollow, 1.77 infilled
    #[arg(long = "wall-mm", value_name = "MM", allow_negative_numbers = true)]
    pub wall_mm: Option<f64>,
    /// Furnace program (TOML, see profiles/furnace/)
    #[arg(long, value_name = "FILE")]
    pub program: Option<PathBuf>,
    /// Material profile with [debinding] and [sintering] sections
    #[arg(long, value_name = "FILE")]
    pub material: Option<PathBuf>,
    /// Partial debinding with the part buried in a powder bed (wicks the melt out)
    /// The printed part as an STL: aggfab slices it (study process, --infill overrides) and
    /// reads its wall thicknesses and infill from the slice
    #[arg(long = "part", value_name = "IN.stl", conflicts_with_all = ["gcode", "wall_mm"])]
    pub part: Option<PathBuf>,
    /// The print as G-code made by `aggfab slice` (its footer carries the slicer's measurements)
    #[arg(long = "gcode", value_name = "IN.gcode", conflicts_with_all = ["part", "wall_mm", "infill"])]
    pub gcode: Option<PathBuf>,
    #[arg(long = "powder-bed")]
    pub powder_bed: bool,
    /// Shrinkage model: empirical (calibration table, fast) or kinetic (follows the program)
    #[arg(long, default_value = "kinetic", value_parser = super::parse_arg::<Fidelity>)]
    pub fidelity: Fidelity,
    /// Print one JSON object
    #[arg(long)]
    pub json: bool,
    /// Write temperature/mass and shrinkage vs time as SVG
    #[arg(long, value_name = "OUT.svg")]
    pub plot: Option<PathBuf>,
    /// Write the curves as CSV
    #[arg(long, value_name = "OUT.csv")]
    pub csv: Option<PathBuf>,
    /// Run the calibration fit on SPEC §3's facts instead of a simulation
    #[arg(long)]
    pub fit: bool,
}

/// The material from `--material` or the embedded study profile.
pub fn load_material(path: Option<&Path>) -> Result<ThermalMaterial> {
    match path {
        Some(p) => ThermalMaterial::from_toml_file(p),
        None => Ok(ThermalMaterial::study()),
    }
}

/// The program from `--program` or the embedded study program.
pub fn load_program(path: Option<&Path>) -> Result<FurnaceProgram> {
    match path {
        Some(p) => FurnaceProgram::from_toml_file(p),
        None => Ok(FurnaceProgram::study()),
    }
}

/// The part from `--infill`/`--wall-mm`, or the study tetrahedron.
/// The part a thermal run describes: sliced from an STL (`--part`, or the compensated input),
/// read from an aggfab G-code (`--gcode`), or given as numbers (`--infill`, `--wall-mm`).
pub fn describe_part(
    stl: Option<&Path>,
    gcode: Option<&Path>,
    pd: aggfab::geometry::Vec3,
    infill: Option<f64>,
    wall_mm: Option<f64>,
) -> Result<PartGeometry> {
    if let Some(g) = gcode {
        if infill.is_some() || wall_mm.is_some() || stl.is_some() {
            return Err(Error::input(
                "--gcode",
                "the G-code already fixes the part",
                "drop --part, --infill and --wall-mm with --gcode",
            ));
        }
        return PartGeometry::from_gcode_file(g);
    }
    match (stl, wall_mm) {
        (Some(path), None) => {
            let settings = aggfab::slicer::SliceSettings::load(
                &[],
                &aggfab::slicer::Overrides {
                    infill_density: infill,
                    ..Default::default()
                },
            )?;
            let solid = aggfab::slicer::load_stl(path)?;
            PartGeometry::from_mesh(&solid.mesh, pd, &settings, &path.display().to_string())
        }
        _ => part_from_args(infill, wall_mm),
    }
}

pub fn part_from_args(infill: Option<f64>, wall_mm: Option<f64>) -> Result<PartGeometry> {
    match (infill, wall_mm) {
        (None, None) => Ok(PartGeometry::study_tetrahedron()),
        (Some(f), w) => PartGeometry::from_infill_and_wall(f, w),
        (None, Some(_)) => Err(Error::input(
            "--wall-mm",
            "a wall thickness needs the infill it belongs to",
            "add --infill 0 for a hollow wall or --infill F for an infilled one",
        )),
    }
}

pub fn run(args: ThermalArgs) -> Result<()> {
    if let Some(p) = &args.plot {
        thermal::curves::check_plot_path(p)?;
    }
    let material = load_material(args.material.as_deref())?;
    if args.fit {
        return run_fit(&material, args.json);
    }
    let program = load_program(args.program.as_deref())?;
    let part = describe_part(
        args.part.as_deref(),
        args.gcode.as_deref(),
        aggfab::geometry::Vec3::z(),
        args.infill,
        args.wall_mm,
    )?;
    let req = Request {
        material: &material,
        program: &program,
        part: &part,
        powder_bed: args.powder_bed,
        fidelity: args.fidelity,
        mass_loss: true,
        settings: DebindSettings::default(),
    };
    let run = thermal::simulate(&req)?;
    let inputs: Vec<&Path> = [
        args.program.as_deref(),
        args.material.as_deref(),
        args.part.as_deref(),
        args.gcode.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    if args.plot.is_some() || args.csv.is_some() {
        let pts = thermal::curves::history(&run, &program, &material)?;
        if let Some(path) = &args.csv {
            write_atomic(path, &inputs, |w| thermal::curves::write_csv(w, &pts))?;
        }
        if let Some(path) = &args.plot {
            let title = format!("{} — {}", part.label, program.name);
            let svg = thermal::curves::render_svg(&pts, &title)?;
            aggfab::output::write_bytes_atomic(path, &inputs, svg.as_bytes())?;
        }
    }
    let summary = thermal::ThermalSummary::new(&run)
        .ok_or_else(|| Error::Internal("the run has no mass-loss result".into()))?;
    if args.json {
        return super::print_json(&summary);
    }
    outln!(
        "{} in {} ({} fidelity{})",
        summary.part,
        summary.program,
        fidelity_name(summary.fidelity),
        if summary.powder_bed {
            ", powder bed"
        } else {
            ""
        }
    );
    outln!(
        "  mass loss (organic content {:.1} %):",
        summary.organic_content_pct
    );
    for s in &summary.mass_loss_stages {
        outln!(
            "    {:<45} {:6.2} %  (cumulative {:6.2} %)",
            s.name,
            s.loss_pct,
            s.cumulative_pct
        );
    }
    outln!(
        "    peak rate {:.4} %/min at {:.0} °C; rate peaks at {}",
        summary.peak_mass_loss_rate_pct_per_min,
        summary.peak_mass_loss_rate_temp_c,
        summary
            .mass_loss_rate_peaks_c
            .iter()
            .map(|t| format!("{t:.0} °C"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let d = &summary.defect;
    outln!(
        "  defect risk: {} (index {:.2}: gas load {:.1} % vs critical {:.1} %, {} mm wall, {:.0} °C)",
        d.level,
        d.index,
        d.trapped_gas_pct,
        d.critical_trapped_gas_pct,
        d.limiting_thickness_mm,
        d.at_temp_c
    );
    outln!("  linear shrinkage (positive = shrinks):      LD            PD");
    for s in &summary.shrinkage_stages {
        outln!(
            "    {:<38} {:6.2} ± {:4.2} %  {:6.2} ± {:4.2} %",
            s.stage,
            s.ld_pct,
            s.ld_sd_pct,
            s.pd_pct,
            s.pd_sd_pct
        );
    }
    outln!(
        "    {:<38} {:6.2} ± {:4.2} %  {:6.2} ± {:4.2} %",
        "total",
        summary.shrinkage_ld_pct,
        summary.shrinkage_ld_sd_pct,
        summary.shrinkage_pd_pct,
        summary.shrinkage_pd_sd_pct
    );
    for n in &summary.notes {
        outln!("  note: {n}");
    }
    for (flag, p) in [("csv", &args.csv), ("plot", &args.plot)] {
        if let Some(p) = p {
            outln!("  wrote {} ({flag})", p.display());
        }
    }
    Ok(())
}

fn fidelity_name(f: Fidelity) -> &'static str {
    match f {
        Fidelity::Empirical => "empirical",
        Fidelity::Kinetic => "kinetic",
    }
}

#[derive(serde::Serialize)]
struct FitOutput {
    debinding: thermal::fit::DebindFit,
    sintering: thermal::fit::SinterFit,
    profile_lines: String,
}

fn run_fit(material: &ThermalMaterial, json: bool) -> Result<()> {
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message("fitting [debinding] on SPEC §3");
    let settings = DebindSettings::default();
    let deb = thermal::fit::fit_debinding(material, &settings, 3000, &mut |e, f| {
        bar.set_message(format!(
            "fitting [debinding]: {e} evaluations, objective {f:.4}"
        ));
        bar.tick();
    })?;
    bar.set_message("fitting [sintering]");
    let mut fitted = material.clone();
    fitted.debinding = deb.params.clone();
    let sin = thermal::fit::fit_sintering(&fitted, &FurnaceProgram::study())?;
    bar.finish_and_clear();
    let lines = thermal::fit::render_profile_lines(&deb.params, Some(&sin));
    if json {
        return super::print_json(&FitOutput {
            debinding: deb,
            sintering: sin,
            profile_lines: lines,
        });
    }
    outln!(
        "debinding fit: objective {:.4} after {} evaluations (Σ squared residuals / tolerance)",
        deb.objective,
        deb.evaluations
    );
    outln!(
        "{:<38} {:>9} {:>9} {:>7}  {:<9} ok",
        "fact",
        "SPEC",
        "model",
        "tol",
        "role"
    );
    for f in deb.facts.iter().chain(&sin.facts) {
        outln!(
            "{:<38} {:>9.3} {:>9.3} {:>7.3}  {:<9} {}",
            f.key,
            f.spec,
            f.model,
            f.tolerance,
            format!("{:?}", f.role).to_lowercase(),
            if f.ok { "yes" } else { "NO" }
        );
    }
    let c = &deb.defect;
    outln!(
        "defect threshold: optimised/hollow {:.2} %, optimised/100 % infill {:.2} %, 5 °C/min/hollow {:.2} % → c_crit {:.2} %",
        c.optimised_hollow_pct,
        c.optimised_full_pct,
        c.tga_hollow_pct,
        c.critical_pct
    );
    outln!("\nprofile values (paste into the material profile):\n{lines}");
    Ok(())
}
