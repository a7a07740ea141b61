//! `aggfab compensate`: the print that sinters to the nominal shape — pre-distorted (the
//! inverse of the predicted displacement field) or scaled (SPEC §3's two factors) — with its
//! residual distortion.

use super::thermal_part::{
    gcode_regions, load_material, load_program, numerics, parse_fidelity, slice_settings,
};
use aggfab::geometry::stl::{StlFormat, write_stl_file};
use aggfab::geometry::{Mesh, Vec3};
use aggfab::pipeline::Fidelity;
use aggfab::slicer::{Overrides, PrintRegions, SliceSettings};
use aggfab::thermal::compensate::{
    CompensationMode, CompensationSettings, DEFAULT_MAX_ROUNDS, DEFAULT_TOLERANCE_MM,
};
use aggfab::thermal::from_slice::Printer;
use aggfab::thermal::{self, PartGeometry, Request, ShrinkageModel};
use aggfab::{Error, Result};
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Args)]
#[command(
    after_help = "The part's structure comes from slicing it (the study process; --infill sets the density) or \
from --gcode (an aggfab G-code of this STL: its region comments; a G-code without them, e.g. from another \
slicer, is stated and aggfab slices the part itself). Every compensated print is sliced the same way and \
its own strain field solved.\n\
--mode predistort (the default): the inverse of the predicted displacement field, iterated until the \
predicted sintered surface is within --tolerance-mm of the nominal; --mode affine: 1/(1 − s_LD) in the \
layer plane and 1/(1 − s_PD) along PD about the part's bed centre, s the predicted box shrinkage; both \
report the residual distortion (largest deviation of the predicted sintered surface from the nominal, \
after a best-fit rigid alignment). --wall-mm describes the part by numbers instead (uniform strains, \
affine only).\n\
--fidelity: fast = 1.5 mm strain-field cells, standard = 1 mm, paper = 0.5 mm (with the debinding \
numerics of `aggfab thermal --help`).\n\
Without -o the output is <stem>-compensated.stl next to the input; the input is never overwritten.\n\
Examples:\n  aggfab compensate tetra.stl --json\n  aggfab compensate tetra.stl --mode affine --overlay tetra-affine.svg\n  \
aggfab compensate cube.stl --infill 1 -o cube-big.stl\n  aggfab compensate tilted.stl --pd 0,0.7071,0.7071\n  \
aggfab compensate tetra.stl --gcode tetra.gcode --program p.toml"
)]
pub struct CompensateArgs {
    /// Part to compensate (STL, watertight)
    pub input: PathBuf,
    /// Output STL; default: <stem>-compensated.stl next to the input
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// predistort (the inverse displacement field, iterated) or affine (two scale factors);
    /// default: predistort where the part's structure is known, affine with --wall-mm
    #[arg(long, value_enum)]
    pub mode: Option<CompensationMode>,
    /// The print as an aggfab G-code of this STL (its region comments give the structure);
    /// default: aggfab slices the part
    #[arg(long, value_name = "IN.gcode", conflicts_with_all = ["infill", "wall_mm"])]
    pub gcode: Option<PathBuf>,
    /// Infill fraction the part is sliced with, 0..1; default: the study's 0.5
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub infill: Option<f64>,
    /// Describe the part by numbers instead of slicing it: one wall thickness, mm (with
    /// --infill, default 0 hollow); uniform strains, affine compensation only; default: none
    #[arg(long = "wall-mm", value_name = "MM", allow_negative_numbers = true)]
    pub wall_mm: Option<f64>,
    /// Print direction in the STL's frame, "X,Y,Z"; default 0,0,1
    #[arg(long, value_name = "X,Y,Z", default_value = "0,0,1")]
    pub pd: String,
    /// Shrinkage model: auto (the table on its own program, the master sintering curve
    /// elsewhere), empirical or kinetic
    #[arg(long = "shrinkage-model", value_enum, default_value_t = ShrinkageModel::Auto)]
    pub shrinkage_model: ShrinkageModel,
    /// Numerics preset: fast, standard or paper
    #[arg(long, value_name = "PRESET", default_value = "standard", value_parser = parse_fidelity)]
    pub fidelity: Fidelity,
    /// Furnace program; default: the study's three-stage program
    #[arg(long, value_name = "FILE")]
    pub program: Option<PathBuf>,
    /// Material profile with [debinding] and [sintering]; default: the study feedstock
    #[arg(long, value_name = "FILE")]
    pub material: Option<PathBuf>,
    /// Pre-distortion tolerance on the predicted sintered surface, mm
    #[arg(long = "tolerance-mm", value_name = "MM", default_value_t = DEFAULT_TOLERANCE_MM)]
    pub tolerance_mm: f64,
    /// Most pre-distortion rounds (re-slice, re-solve, re-invert)
    #[arg(long = "max-rounds", value_name = "N", default_value_t = DEFAULT_MAX_ROUNDS)]
    pub max_rounds: usize,
    /// Write the predicted sintered part over the nominal as SVG; default: none
    #[arg(long, value_name = "OUT.svg")]
    pub overlay: Option<PathBuf>,
    /// Print one JSON object
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Report<'a, C: Serialize> {
    input: String,
    output: String,
    part: &'a str,
    /// Which shrinkage model ran and why.
    shrinkage_model: &'a str,
    mode: CompensationMode,
    #[serde(flatten)]
    compensation: &'a C,
    /// Uniform parts: no residual can be predicted.
    #[serde(skip_serializing_if = "Option::is_none")]
    residual_distortion_mm: Option<Option<f64>>,
    notes: &'a [String],
}

/// `<stem>-compensated.stl` next to the input.
fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map_or("part".into(), |s| s.to_string_lossy().to_string());
    input.with_file_name(format!("{stem}-compensated.stl"))
}

/// The slicer settings an aggfab G-code was made with (its header's `; key = value` lines) for
/// what compensation re-slices: layer heights, perimeters, infill density.
fn gcode_settings(path: &Path) -> Result<SliceSettings> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable(path, &e))?;
    let get = |key: &str| {
        text.lines()
            .take_while(|l| !l.starts_with(";LAYER_CHANGE"))
            .find_map(|l| l.strip_prefix(&format!("; {key} = ")))
            .and_then(|v| v.trim().parse::<f64>().ok())
    };
    SliceSettings::load(
        &[],
        &Overrides {
            layer_height_mm: get("layer_height_mm"),
            first_layer_height_mm: get("first_layer_height_mm"),
            infill_density: get("infill_density"),
            perimeters: get("perimeters").map(|p| p as i64),
        },
    )
}

/// Checks that `regions` print `mesh` along `pd`: their extents match the rotated mesh's.
fn check_gcode_matches(regions: &PrintRegions, mesh: &Mesh, pd: Vec3, gcode: &Path) -> Result<()> {
    let frame = thermal::distortion::PrintFrame::new(pd, regions.placement_mm)?;
    let (lo, hi) = regions.bounds_mm().ok_or_else(|| {
        Error::input(
            gcode.display().to_string(),
            "prints nothing",
            "re-slice the part",
        )
    })?;
    let (mut mlo, mut mhi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for v in &mesh.vertices {
        let q = frame.to_bed(Vec3::from(*v));
        mlo = mlo.inf(&q);
        mhi = mhi.sup(&q);
    }
    for k in 0..3 {
        let (a, b) = (hi[k] - lo[k], mhi[k] - mlo[k]);
        let slack = if k == 2 { 0.6 } else { 0.5f64.max(0.03 * b) };
        if (a - b).abs() > slack || (lo[k] - mlo[k]).abs() > slack {
            return Err(Error::input(
                gcode.display().to_string(),
                format!(
                    "does not print this STL along this PD: its layers span {a:.2} mm along {}, the part {b:.2} mm",
                    ["x", "y", "z"][k]
                ),
                "give the G-code sliced from this STL with the same --pd, or leave out --gcode (aggfab slices it)",
            ));
        }
    }
    Ok(())
}

pub fn run(args: CompensateArgs) -> Result<()> {
    let pd = thermal::compensate::parse_pd(&args.pd)?;
    if let Some(p) = &args.overlay {
        thermal::curves::check_plot_path(p)?;
    }
    let material = load_material(args.material.as_deref())?;
    let program = load_program(args.program.as_deref())?;
    let num = numerics(args.fidelity);
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&args.input));
    // Refuse before any work (the write refuses again, atomically).
    let mut inputs: Vec<&Path> = vec![args.input.as_path()];
    inputs.extend(args.program.as_deref());
    inputs.extend(args.material.as_deref());
    inputs.extend(args.gcode.as_deref());
    aggfab::output::refuse_input_overwrite(&output, &inputs)?;
    // The slicer's validation: a part to be printed must be a closed solid (repairs are named).
    let solid = aggfab::slicer::load_stl(&args.input)?;
    let mut notes: Vec<String> = solid
        .report
        .repairs()
        .into_iter()
        .map(|r| format!("{}: {r}", args.input.display()))
        .collect();
    let ascii = solid.report.format.eq_ignore_ascii_case("ascii");
    let mesh = solid.mesh;
    let label = args.input.display().to_string();
    // The structure: a G-code's region map, or a slice of the part.
    let uniform = args.wall_mm.is_some();
    let mode = match (args.mode, uniform) {
        (Some(CompensationMode::Predistort), true) => {
            return Err(Error::input(
                "--mode predistort",
                "pre-distortion needs the print's structure, and --wall-mm describes the part by numbers",
                "drop --wall-mm (aggfab slices the part), or use --mode affine",
            ));
        }
        (Some(m), _) => m,
        (None, true) => CompensationMode::Affine,
        (None, false) => CompensationMode::Predistort,
    };
    let (part, regions, printer) = if uniform {
        let part = PartGeometry::from_infill_and_wall(args.infill.unwrap_or(0.0), args.wall_mm)?;
        (part, None, None)
    } else {
        let from_gcode = match &args.gcode {
            Some(g) => match gcode_regions(g)? {
                Some(r) => {
                    check_gcode_matches(&r, &mesh, pd, g)?;
                    let printer = Printer {
                        settings: gcode_settings(g)?,
                        pd,
                    };
                    Some((PartGeometry::from_gcode_file(g)?, r, printer))
                }
                None => {
                    notes.push(format!(
                        "{}: no aggfab region comments (another slicer?): aggfab sliced the part itself with the study process; give an aggfab G-code to use your print's structure",
                        g.display()
                    ));
                    None
                }
            },
            None => None,
        };
        match from_gcode {
            Some((part, r, printer)) => (part, Some(r), Some(printer)),
            None => {
                let printer = Printer {
                    settings: slice_settings(args.infill)?,
                    pd,
                };
                let print = printer.print(&mesh, &label)?;
                (print.part, Some(print.regions), Some(printer))
            }
        }
    };
    let run = thermal::simulate(&Request {
        material: &material,
        program: &program,
        part: &part,
        powder_bed: false,
        shrinkage_model: args.shrinkage_model,
        mass_loss: false,
        settings: num.debinding,
    })?;
    let range = &run.structures.choice.calibration;
    if !range.sinters() {
        return Err(Error::input(
            program.origin.clone(),
            format!("never reaches sintering: {}", range.summary),
            "compensate for the program the part will be sintered with (e.g. profiles/furnace/study-three-stage.toml)",
        ));
    }
    notes.extend(run.shrinkage.notes.iter().cloned());
    let format = if ascii {
        StlFormat::Ascii
    } else {
        StlFormat::Binary
    };
    let (Some(regions), Some(printer)) = (regions, printer) else {
        // Uniform: SPEC §3's two factors from one structure's strains.
        let (compensated, report) = thermal::compensate::compensate(&mesh, &run.shrinkage, pd)?;
        write_stl_file(&output, &compensated, format, &inputs)?;
        notes.push("uniform strains (--wall-mm): the whole part shrinks as one structure, so no residual distortion can be predicted; slice the part (drop --wall-mm) for the local prediction".into());
        let out = Report {
            input: args.input.display().to_string(),
            output: output.display().to_string(),
            part: &part.label,
            shrinkage_model: &run.shrinkage.model_reason,
            mode,
            compensation: &report,
            residual_distortion_mm: Some(None),
            notes: &notes,
        };
        if args.json {
            return super::print_json(&out);
        }
        print_boxes(&out.input, &out.output, &part.label, &report, mode, None);
        return print_notes(&notes);
    };
    let comp = thermal::compensate::compensate_local(
        &mesh,
        &[],
        Some(&regions),
        &printer,
        &run.structures.strains(),
        &num.local,
        &CompensationSettings {
            mode,
            tolerance_mm: args.tolerance_mm,
            max_rounds: args.max_rounds,
        },
    )?;
    write_stl_file(&output, &comp.output, format, &inputs)?;
    let r = &comp.report;
    if let Some(p) = &r.predistortion
        && !p.converged
    {
        notes.push(format!(
            "pre-distortion stopped after {} rounds at {:.4} mm, above the {} mm tolerance (raise --max-rounds or --tolerance-mm)",
            p.rounds, r.residual_distortion_mm, p.tolerance_mm
        ));
    }
    if let Some(path) = &args.overlay {
        let uncompensated = thermal::compensate::deviation(&comp.sintered_nominal, &mesh, false)?;
        let svg = thermal::overlay::render(
            &mesh,
            &[
                thermal::overlay::OverlayCase {
                    sintered: &comp.sintered_output.aligned,
                    signed_mm: &comp.sintered_output.signed_mm,
                    caption: format!(
                        "{} print, sintered (largest deviation {:.3} mm)",
                        mode.name(),
                        r.residual_distortion_mm
                    ),
                },
                thermal::overlay::OverlayCase {
                    sintered: &comp.sintered_nominal,
                    signed_mm: &uncompensated.signed_mm,
                    caption: "printed at nominal size, sintered".into(),
                },
            ],
            &format!("{label} — {}", program.name),
        )?;
        aggfab::output::write_bytes_atomic(path, &inputs, svg.as_bytes())?;
    }
    let out = Report {
        input: args.input.display().to_string(),
        output: output.display().to_string(),
        part: &part.label,
        shrinkage_model: &run.shrinkage.model_reason,
        mode,
        compensation: r,
        residual_distortion_mm: None,
        notes: &notes,
    };
    if args.json {
        return super::print_json(&out);
    }
    print_boxes(
        &out.input,
        &out.output,
        &part.label,
        &r.boxes,
        mode,
        Some(r),
    );
    print_notes(&notes)
}

fn print_boxes(
    input: &str,
    output: &str,
    part: &str,
    r: &thermal::Compensation,
    mode: CompensationMode,
    local: Option<&thermal::compensate::LocalCompensation>,
) {
    let b = |v: [f64; 3]| format!("{:.3} × {:.3} × {:.3} mm", v[0], v[1], v[2]);
    outln!("{input} → {output} ({part}), {} compensation", mode.name());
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
    if let Some(l) = local {
        outln!(
            "  residual distortion    {:.4} mm (RMS {:.4}); affine scaling alone {:.4} mm",
            l.residual_distortion_mm,
            l.residual_distortion_rms_mm,
            l.residual_distortion_affine_mm
        );
        if let Some(p) = &l.predistortion {
            outln!(
                "  pre-distortion         {} rounds, residual {:?} mm, largest move from affine {:.3} mm",
                p.rounds,
                p.residual_history_mm
                    .iter()
                    .map(|v| (v * 1e4).round() / 1e4)
                    .collect::<Vec<_>>(),
                p.max_shift_from_affine_mm
            );
        }
        outln!(
            "  output watertight {}, folded triangles {}; time affine {:.2} s, pre-distortion {}",
            l.watertight,
            l.inverted_triangles,
            l.affine_s,
            l.predistort_s.map_or("—".into(), |s| format!("{s:.2} s"))
        );
    }
}

fn print_notes(notes: &[String]) -> Result<()> {
    for n in notes {
        outln!("  note: {n}");
    }
    Ok(())
}
