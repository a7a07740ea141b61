//! `aggfab slice`: STL in, G-code out (SPEC §2 process by default).

use aggfab::Result;
use aggfab::output::{sibling_with_extension, write_atomic};
use aggfab::slicer::{self, Overrides, SliceSettings};
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Args)]
#[command(
    after_help = "Defaults: the study's process (SPEC §2): K8200, 0.6 mm nozzle, 1.75 mm filament, \
170 °C, 0.5 mm layers, one contour, 50 % rectilinear infill, multiplier 0.9, 800 mm/min.\n\
Each --profile FILE overrides the [printer] / [print] keys it holds (later files win); flags override profiles.\n\
Examples:\n  aggfab slice tetra.stl                      (writes tetra.gcode next to it)\n  \
aggfab slice tetra.stl -o out.gcode --infill 0 --json\n  \
aggfab slice part.stl --profile profiles/printer/k8200-0.6.toml --profile my-material.toml"
)]
pub struct SliceArgs {
    /// The part, binary or ASCII STL, in print pose (the build direction is +z)
    pub input: PathBuf,
    /// Output G-code (default: <input stem>.gcode next to the input)
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// A TOML profile with [printer] and/or [print] sections (repeatable; later ones win)
    #[arg(long = "profile", value_name = "FILE")]
    pub profiles: Vec<PathBuf>,
    /// Layer height, mm (also the first layer's unless --first-layer-height is given)
    #[arg(
        long = "layer-height",
        value_name = "MM",
        allow_negative_numbers = true
    )]
    pub layer_height_mm: Option<f64>,
    /// First layer height, mm
    #[arg(
        long = "first-layer-height",
        value_name = "MM",
        allow_negative_numbers = true
    )]
    pub first_layer_height_mm: Option<f64>,
    /// Infill density as a fraction 0–1 (0.5 = 50 %)
    #[arg(
        long = "infill",
        value_name = "FRACTION",
        allow_negative_numbers = true
    )]
    pub infill: Option<f64>,
    /// Number of contour perimeters
    #[arg(long = "perimeters", value_name = "N", allow_negative_numbers = true)]
    pub perimeters: Option<i64>,
    /// Print one JSON object with the slice statistics
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Summary<'a> {
    input: String,
    output: String,
    mesh: &'a slicer::MeshReport,
    repairs: Vec<String>,
    placement: &'a slicer::Placement,
    #[serde(flatten)]
    stats: &'a slicer::SliceStats,
}

pub fn run(args: SliceArgs) -> Result<()> {
    let overrides = Overrides {
        layer_height_mm: args.layer_height_mm,
        first_layer_height_mm: args.first_layer_height_mm,
        infill_density: args.infill,
        perimeters: args.perimeters,
    };
    let profiles: Vec<&Path> = args.profiles.iter().map(|p| p.as_path()).collect();
    let settings = SliceSettings::load(&profiles, &overrides)?;
    let out = match &args.output {
        Some(o) => o.clone(),
        None => sibling_with_extension(&args.input, "gcode")?,
    };
    // Refuse an output over any input before the work, not after it.
    let mut inputs: Vec<&Path> = vec![args.input.as_path()];
    inputs.extend(profiles.iter().copied());
    aggfab::output::refuse_input_overwrite(&out, &inputs)?;
    let job = slicer::slice_file(&args.input, &settings)?;
    let source = args.input.display().to_string();
    write_atomic(&out, &inputs, |w| {
        slicer::write_gcode(w, &job.toolpaths, &settings, &job.stats, &source)
    })?;
    let repairs = job.report.repairs();
    if args.json {
        super::print_json(&Summary {
            input: source,
            output: out.display().to_string(),
            mesh: &job.report,
            repairs,
            placement: &job.placement,
            stats: &job.stats,
        })?;
    } else {
        for r in &repairs {
            eprintln!("note: {}: {r}", args.input.display());
        }
        let st = &job.stats;
        let hollow_layers = st.per_layer.iter().filter(|l| !l.infill_placed).count();
        outln!(
            "{}: {} triangles, {:.1} mm³; {} layers of {} mm ({} without infill)",
            args.input.display(),
            job.report.triangles,
            st.part_volume_mm3,
            st.layers,
            st.layer_height_mm,
            hollow_layers
        );
        outln!(
            "  paths       perimeter {:.1} mm, infill {:.1} mm, travel {:.1} mm",
            st.perimeter_mm,
            st.infill_mm,
            st.travel_mm
        );
        outln!(
            "  material    filament {:.1} mm, extruded {:.1} mm³ (solid fraction {:.3})",
            st.filament_mm,
            st.extruded_volume_mm3,
            st.solid_fraction
        );
        outln!(
            "  islands     {} infilled, {} hollow (narrow-region rule {})",
            st.infilled_islands,
            st.hollow_islands,
            if settings.narrow.enabled { "on" } else { "off" }
        );
        outln!(
            "  time        {:.0} s estimated ({:.1} min)",
            st.print_time_s,
            st.print_time_s / 60.0
        );
        outln!("  wrote       {}", out.display());
    }
    Ok(())
}
