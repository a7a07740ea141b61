//! `aggfab thermal`: the furnace simulation of a part (debinding mass loss, defect risk,
//! sintering shrinkage per printed region and the sintered shape), its curves as CSV and SVG,
//! and `--fit`, the calibration routine.

use super::thermal_part::{
    DescribedPart, load_material, load_program, numerics, parse_fidelity, part_from_gcode,
    part_from_numbers, slice_settings, study_tetrahedron,
};
use aggfab::geometry::{self, Resolution, ShapeKind, Vec3};
use aggfab::output::write_atomic;
use aggfab::pipeline::Fidelity;
use aggfab::thermal::{self, Request, ShrinkageModel};
use aggfab::{Error, Result};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args)]
#[command(
    after_help = "The part: --part STL (aggfab slices it with the study process), --gcode (an aggfab G-code: \
its region comments and footer), --shape KIND with the shape flags (built, then sliced), or --infill F \
[--wall-mm MM] alone (one structure, no geometry: uniform strains). Without any: the study's printed \
tetrahedron (3 mm rods, 20 mm edge, 50 % infill), sliced. Without --program the study's three-stage \
program (profiles/furnace/study-three-stage.toml); without --material the study feedstock \
(profiles/material/alumina-eva-50.toml).\n\
Shrinkage model (--shrinkage-model): auto runs SPEC §3's table on the program it was measured on and \
the master sintering curve on any other; empirical is refused off that program.\n\
--fidelity sets the numerics (the same words on every subcommand): fast = 6 debinding cells, rtol 1e-3, \
1.5 mm strain-field cells; standard = 12 cells, rtol 1e-4, 1 mm cells; paper = 24 cells, rtol 1e-5, \
0.5 mm cells (docs/thermal.md gives what each costs and buys).\n\
Examples:\n  aggfab thermal --json\n  aggfab thermal --powder-bed --overlay tetra-sintered.svg\n  \
aggfab thermal --infill 1 --program profiles/furnace/tga-5c-per-min.toml --plot tga.svg --csv tga.csv\n  \
aggfab thermal --part tetra.stl --infill 0.5 --json\n  aggfab thermal --fit > fitted-material.toml"
)]
pub struct ThermalArgs {
    /// Infill fraction, 0..1 (0: hollow, contour only). Alone: a part of one structure (uniform
    /// strains); with --part or --shape: the density the part is sliced with. Default: the
    /// study's 0.5 when slicing
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub infill: Option<f64>,
    /// With --infill alone: the wall thickness, mm, the debinding model's diffusion path
    /// (default 0.6 for a hollow wall, 1.63 for an infilled one: the 100 % cuboid's)
    #[arg(long = "wall-mm", value_name = "MM", allow_negative_numbers = true)]
    pub wall_mm: Option<f64>,
    /// The part as an STL (print frame, PD = +z unless --pd): aggfab slices it with the study
    /// process (--infill overrides the density); default: the study tetrahedron
    #[arg(long = "part", value_name = "IN.stl", conflicts_with_all = ["gcode", "wall_mm", "shape"])]
    pub part: Option<PathBuf>,
    /// The print as G-code made by `aggfab slice` (its region comments and footer carry the
    /// slicer's measurements); default: none
    #[arg(long = "gcode", value_name = "IN.gcode", conflicts_with_all = ["part", "wall_mm", "infill", "shape"])]
    pub gcode: Option<PathBuf>,
    /// A built-in aggregate (tetrapod, dolos, tetrahedron, star, cross, sphere, custom), built
    /// with the shape flags and sliced; default: the study tetrahedron
    #[arg(long, value_name = "KIND", value_parser = super::parse_arg::<ShapeKind>, conflicts_with = "wall_mm")]
    pub shape: Option<ShapeKind>,
    #[command(flatten)]
    pub shape_flags: super::shape_args::ShapeFlags,
    /// Print direction in the STL's frame, "X,Y,Z" (--part only); default 0,0,1
    #[arg(long, value_name = "X,Y,Z", default_value = "0,0,1")]
    pub pd: String,
    /// Furnace program (TOML, see profiles/furnace/); default: the study's three-stage program
    #[arg(long, value_name = "FILE")]
    pub program: Option<PathBuf>,
    /// Material profile with [debinding] and [sintering] sections; default: the study
    /// feedstock
    #[arg(long, value_name = "FILE")]
    pub material: Option<PathBuf>,
    /// Partial debinding with the part buried in a powder bed (wicks the melt out); default:
    /// in air
    #[arg(long = "powder-bed")]
    pub powder_bed: bool,
    /// Shrinkage model: auto (the table on its own program, the master sintering curve
    /// elsewhere), empirical or kinetic
    #[arg(long = "shrinkage-model", value_enum, default_value_t = ShrinkageModel::Auto)]
    pub shrinkage_model: ShrinkageModel,
    /// Numerics preset: fast, standard or paper (see below)
    #[arg(long, value_name = "PRESET", default_value = "standard", value_parser = parse_fidelity)]
    pub fidelity: Fidelity,
    /// Print one JSON object
    #[arg(long)]
    pub json: bool,
    /// Write temperature/mass and shrinkage vs time as SVG; default: none
    #[arg(long, value_name = "OUT.svg")]
    pub plot: Option<PathBuf>,
    /// Write the curves as CSV; default: none
    #[arg(long, value_name = "OUT.csv")]
    pub csv: Option<PathBuf>,
    /// Write the predicted sintered part over the nominal as SVG (needs a mesh: --part,
    /// --shape or the default part); default: none
    #[arg(long, value_name = "OUT.svg")]
    pub overlay: Option<PathBuf>,
    /// Run the calibration fit on SPEC §3's facts instead of a simulation: prints the fitted
    /// material profile (TOML, the facts as comments) or, with --json, one object
    #[arg(long)]
    pub fit: bool,
}

fn describe(args: &ThermalArgs) -> Result<DescribedPart> {
    let pd = thermal::compensate::parse_pd(&args.pd)?;
    if let Some(g) = &args.gcode {
        return part_from_gcode(g);
    }
    if let Some(stl) = &args.part {
        let solid = aggfab::slicer::load_stl(stl)?;
        let label = stl.display().to_string();
        return DescribedPart::sliced(
            solid.mesh,
            Vec::new(),
            pd,
            slice_settings(args.infill)?,
            &label,
        );
    }
    if let Some(kind) = args.shape {
        let custom = args.shape_flags.custom()?;
        let (shape, _, mesh) = geometry::make_shape(
            kind,
            &args.shape_flags.request(),
            custom,
            Resolution::Coarse,
        )?;
        let d = Vec3::from(shape.pd);
        return DescribedPart::sliced(
            mesh,
            shape.capsules,
            d,
            slice_settings(args.infill)?,
            kind.name(),
        );
    }
    if args.wall_mm.is_some() && args.infill.is_none() {
        return Err(Error::input(
            "--wall-mm",
            "a wall thickness needs the infill it belongs to",
            "add --infill 0 for a hollow wall or --infill F for an infilled one",
        ));
    }
    match args.infill {
        Some(f) => part_from_numbers(f, args.wall_mm),
        None => study_tetrahedron(None),
    }
}

pub fn run(args: ThermalArgs) -> Result<()> {
    for p in [&args.plot, &args.overlay].into_iter().flatten() {
        thermal::curves::check_plot_path(p)?;
    }
    let material = load_material(args.material.as_deref())?;
    let num = numerics(args.fidelity);
    if args.fit {
        return super::thermal_fit::run_fit(
            &material,
            args.material.as_deref(),
            &num.debinding,
            args.json,
        );
    }
    let program = load_program(args.program.as_deref())?;
    let described = describe(&args)?;
    if args.overlay.is_some() && described.mesh.is_none() {
        return Err(Error::input(
            "--overlay",
            "the picture needs the part's mesh, and this part is given without one",
            "give the part as --part STL or --shape KIND (or leave them out for the study tetrahedron)",
        ));
    }
    let pd = thermal::compensate::parse_pd(&args.pd)?;
    let run = thermal::simulate(&Request {
        material: &material,
        program: &program,
        part: &described.part,
        powder_bed: args.powder_bed,
        shrinkage_model: args.shrinkage_model,
        mass_loss: true,
        settings: num.debinding,
    })?;
    let local = match &described.regions {
        Some(r) => Some(thermal::predict_local(
            &run.structures.strains(),
            r,
            pd,
            described.mesh.as_ref(),
            &described.capsules,
            &num.local,
        )?),
        None => None,
    };
    let mut inputs: Vec<&Path> = [
        args.program.as_deref(),
        args.material.as_deref(),
        args.part.as_deref(),
        args.gcode.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    inputs.extend(args.shape_flags.inputs());
    let label = described.part.label.clone();
    if args.plot.is_some() || args.csv.is_some() {
        let pts = thermal::curves::history(&run, &program, &material)?;
        if let Some(path) = &args.csv {
            write_atomic(path, &inputs, |w| thermal::curves::write_csv(w, &pts))?;
        }
        if let Some(path) = &args.plot {
            let svg = thermal::curves::render_svg(&pts, &format!("{label} — {}", program.name))?;
            aggfab::output::write_bytes_atomic(path, &inputs, svg.as_bytes())?;
        }
    }
    if let (Some(path), Some(l), Some(mesh)) = (&args.overlay, &local, &described.mesh)
        && let (Some(sintered), Some(dev)) = (&l.sintered, &l.deviation)
    {
        let vs_nominal = thermal::compensate::deviation(sintered, mesh, false)?;
        let svg = thermal::overlay::render(
            mesh,
            &[
                thermal::overlay::OverlayCase {
                    sintered,
                    signed_mm: &vs_nominal.signed_mm,
                    caption: "printed at nominal size, sintered".into(),
                },
                thermal::overlay::OverlayCase {
                    sintered: &dev.aligned,
                    signed_mm: &dev.signed_mm,
                    caption: format!(
                        "against a uniform shrink of the nominal (largest {:.3} mm)",
                        dev.max_mm
                    ),
                },
            ],
            &format!("{label} — {}", program.name),
        )?;
        aggfab::output::write_bytes_atomic(path, &inputs, svg.as_bytes())?;
    }
    let mut summary = thermal::ThermalSummary::new(&run, local.as_ref())
        .ok_or_else(|| Error::Internal("the run has no mass-loss result".into()))?;
    summary.notes.extend(described.notes.iter().cloned());
    if args.json {
        return super::print_json(&summary);
    }
    print_summary(&summary);
    for (flag, p) in [
        ("csv", &args.csv),
        ("plot", &args.plot),
        ("overlay", &args.overlay),
    ] {
        if let Some(p) = p {
            outln!("  wrote {} ({flag})", p.display());
        }
    }
    Ok(())
}

fn print_summary(s: &thermal::ThermalSummary) {
    outln!(
        "{} in {}{}",
        s.part,
        s.program,
        if s.powder_bed { ", powder bed" } else { "" }
    );
    outln!("  shrinkage model: {}", s.shrinkage_model);
    outln!("  strains: {}", s.strain_model);
    outln!(
        "  mass loss (organic content {:.1} %):",
        s.organic_content_pct
    );
    for st in &s.mass_loss_stages {
        outln!(
            "    {:<45} {:6.2} %  (cumulative {:6.2} %)",
            st.name,
            st.loss_pct,
            st.cumulative_pct
        );
    }
    outln!(
        "    peak rate {:.4} %/min at {:.0} °C; rate peaks at {}",
        s.peak_mass_loss_rate_pct_per_min,
        s.peak_mass_loss_rate_temp_c,
        s.mass_loss_rate_peaks_c
            .iter()
            .map(|t| format!("{t:.0} °C"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let d = &s.defect;
    outln!(
        "  defect risk: {} (index {:.2}, volume-weighted; {:.0} % of the material in classes at risk; worst class {:.2} mm at {:.2}, {:.0} °C)",
        d.level,
        d.index,
        d.at_risk_volume_pct,
        d.limiting_thickness_mm,
        d.limiting_index,
        d.at_temp_c
    );
    outln!(
        "  linear shrinkage per calibration structure at this part's weight:      LD            PD"
    );
    for st in &s.shrinkage_stages {
        outln!(
            "    {:<38}{} {:6.2} ± {:4.2} %  {:6.2} ± {:4.2} %",
            st.stage,
            if st.reached { " " } else { "!" },
            st.ld_pct,
            st.ld_sd_pct,
            st.pd_pct,
            st.pd_sd_pct
        );
    }
    outln!(
        "  part shrinkage (box in the layer plane / along PD): LD {:.2} ± {:.2} %, PD {:.2} ± {:.2} %",
        s.shrinkage_ld_pct,
        s.shrinkage_ld_sd_pct,
        s.shrinkage_pd_pct,
        s.shrinkage_pd_sd_pct
    );
    if let Some(l) = &s.local {
        for dm in &l.dimensions {
            outln!(
                "    {:<20} {:8.3} → {:8.3} mm  ({:.2} ± {:.2} %)",
                dm.name,
                dm.printed_mm,
                dm.sintered_mm,
                dm.shrinkage_pct,
                dm.sd_pct
            );
        }
        for c in &l.capsules {
            outln!(
                "    capsule {} ({:.0}° to PD): axis {:.3} → {:.3} mm ({:.2} ± {:.2} %)",
                c.index + 1,
                c.angle_to_pd_deg,
                c.printed_axis_mm,
                c.sintered_axis_mm,
                c.shrinkage_pct,
                c.sd_pct
            );
        }
    }
    if let Some(r) = s.residual_distortion_mm {
        outln!("  distortion no uniform scale removes: {r:.3} mm");
    }
    for n in &s.notes {
        outln!("  note: {n}");
    }
}
