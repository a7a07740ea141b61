//! `aggfab compensate`: pre-scale an STL so that the sintered part comes out at nominal size.

use super::thermal::{load_material, load_program, part_from_args};
use aggfab::Result;
use aggfab::geometry::stl::{StlFormat, write_stl_file};
use aggfab::thermal::{self, DebindSettings, Fidelity, Request};
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Args)]
#[command(
    after_help = "Scales by 1/(1 − s_LD) in the layer plane and 1/(1 − s_PD) along the print direction \
(PD = +z unless --pd is given), about the bed-centre of the part. Without -o the output is \
<stem>-compensated.stl next to the input; the input is never overwritten.\n\
Examples:\n  aggfab compensate tetra.stl --json\n  aggfab compensate cube.stl --infill 1 -o cube-big.stl\n  \
aggfab compensate tilted.stl --pd 0,0.7071,0.7071"
)]
pub struct CompensateArgs {
    /// Part to compensate (STL, in its print frame)
    pub input: PathBuf,
    /// Output STL (default: <stem>-compensated.stl)
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Infill fraction, 0..1 (default: the study tetrahedron's walls)
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub infill: Option<f64>,
    /// Wall thickness, mm (with --infill)
    #[arg(long = "wall-mm", value_name = "MM", allow_negative_numbers = true)]
    pub wall_mm: Option<f64>,
    /// Print direction in the STL's frame, "X,Y,Z" (default 0,0,1)
    #[arg(long, value_name = "X,Y,Z", default_value = "0,0,1")]
    pub pd: String,
    /// Shrinkage model: empirical (calibration table) or kinetic (follows --program)
    #[arg(long, default_value = "empirical", value_parser = super::parse_arg::<Fidelity>)]
    pub fidelity: Fidelity,
    /// Furnace program (kinetic fidelity; default: the study's)
    #[arg(long, value_name = "FILE")]
    pub program: Option<PathBuf>,
    /// Material profile with [debinding] and [sintering]
    #[arg(long, value_name = "FILE")]
    pub material: Option<PathBuf>,
    /// Print one JSON object
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Report<'a> {
    input: String,
    output: String,
    part: &'a str,
    fidelity: Fidelity,
    #[serde(flatten)]
    compensation: &'a thermal::Compensation,
    notes: &'a [String],
}

/// `<stem>-compensated.stl` next to the input.
fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map_or("part".into(), |s| s.to_string_lossy().to_string());
    input.with_file_name(format!("{stem}-compensated.stl"))
}

pub fn run(args: CompensateArgs) -> Result<()> {
    let pd = thermal::compensate::parse_pd(&args.pd)?;
    let material = load_material(args.material.as_deref())?;
    let program = load_program(args.program.as_deref())?;
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&args.input));
    // Refuse before any work (the write refuses again, atomically).
    let mut inputs: Vec<&Path> = vec![args.input.as_path()];
    inputs.extend(args.program.as_deref());
    inputs.extend(args.material.as_deref());
    aggfab::output::refuse_input_overwrite(&output, &inputs)?;
    // The slicer's validation: a part to be printed must be a closed solid (repairs are named).
    let solid = aggfab::slicer::load_stl(&args.input)?;
    for r in solid.report.repairs() {
        eprintln!("note: {}: {r}", args.input.display());
    }
    let solid_format_ascii = solid.report.format.eq_ignore_ascii_case("ascii");
    let mesh = solid.mesh;
    // Without --wall-mm the part's walls come from slicing it (the study process; --infill
    // overrides the density).
    let part = match args.wall_mm {
        Some(_) => part_from_args(args.infill, args.wall_mm)?,
        None => {
            let settings = aggfab::slicer::SliceSettings::load(
                &[],
                &aggfab::slicer::Overrides {
                    infill_density: args.infill,
                    ..Default::default()
                },
            )?;
            thermal::PartGeometry::from_mesh(
                &mesh,
                pd,
                &settings,
                &args.input.display().to_string(),
            )?
        }
    };
    let run = thermal::simulate(&Request {
        material: &material,
        program: &program,
        part: &part,
        powder_bed: false,
        fidelity: args.fidelity,
        mass_loss: false,
        settings: DebindSettings::default(),
    })?;
    let (compensated, report) = thermal::compensate::compensate(&mesh, &run.shrinkage, pd)?;
    // Keep the input's STL flavour.
    let format = if solid_format_ascii {
        StlFormat::Ascii
    } else {
        StlFormat::Binary
    };
    write_stl_file(&output, &compensated, format, &inputs)?;
    let out = Report {
        input: args.input.display().to_string(),
        output: output.display().to_string(),
        part: &part.label,
        fidelity: args.fidelity,
        compensation: &report,
        notes: &run.shrinkage.notes,
    };
    if args.json {
        return super::print_json(&out);
    }
    let r = &report;
    let b = |v: [f64; 3]| format!("{:.3} × {:.3} × {:.3} mm", v[0], v[1], v[2]);
    outln!("{} → {} ({})", out.input, out.output, part.label);
    outln!(
        "  shrinkage LD {:.2} ± {:.2} %, PD {:.2} ± {:.2} % (PD = {:.4},{:.4},{:.4})",
        r.shrinkage_ld_pct,
        r.shrinkage_ld_sd_pct,
        r.shrinkage_pd_pct,
        r.shrinkage_pd_sd_pct,
        r.pd[0],
        r.pd[1],
        r.pd[2]
    );
    outln!("  scale LD {:.5}, PD {:.5}", r.scale_ld, r.scale_pd);
    outln!("  nominal                {}", b(r.nominal_bbox_mm));
    outln!("  compensated (printed)  {}", b(r.compensated_bbox_mm));
    outln!(
        "  sintered, compensated  {}  (band {} .. {})",
        b(r.predicted_sintered_bbox_mm),
        b(r.predicted_sintered_bbox_small_mm),
        b(r.predicted_sintered_bbox_large_mm)
    );
    outln!(
        "  sintered, as printed   {}  (band {} .. {})",
        b(r.uncompensated_sintered_bbox_mm),
        b(r.uncompensated_sintered_bbox_small_mm),
        b(r.uncompensated_sintered_bbox_large_mm)
    );
    for n in &run.shrinkage.notes {
        outln!("  note: {n}");
    }
    Ok(())
}
