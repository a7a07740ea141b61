//! `aggfab shape`: build, measure and export an aggregate.

use aggfab::Result;
use aggfab::geometry::stl::{StlFormat, write_stl_file};
use aggfab::geometry::{self, Resolution, ShapeKind, ShapeSummary};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
#[command(
    after_help = "Give any two of --ar, --dp, --volume, --sphericity (and --edge for the tetrahedron); \
missing ones default to the study's 733 mm³ and the kind's study AR.\n\
Examples:\n  aggfab shape tetrahedron --dp 3 --edge 20 -o tetra.stl   (the study's printed part)\n  \
aggfab shape tetrapod --ar 4.5 --volume 733 --json\n  aggfab shape star --sphericity 0.7 --volume 733\n  \
aggfab shape custom --capsules my.json -o my.stl"
)]
pub struct ShapeArgs {
    /// sphere, tetrapod, dolos, tetrahedron, star, cross or custom
    #[arg(value_parser = super::parse_arg::<ShapeKind>)]
    pub kind: ShapeKind,
    #[command(flatten)]
    pub shape: super::shape_args::ShapeFlags,
    /// coarse, standard, fine, reference, or a facet size in mm
    #[arg(long, default_value = "standard", value_parser = super::parse_arg::<Resolution>)]
    pub resolution: Resolution,
    /// Write the watertight mesh as STL to this file
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Write ASCII STL instead of binary
    #[arg(long)]
    pub ascii: bool,
    /// Print one JSON object with the metrics
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: ShapeArgs) -> Result<()> {
    let custom = args.shape.custom()?;
    let req = args.shape.request();
    let (shape, metrics, mesh) = geometry::make_shape(args.kind, &req, custom, args.resolution)?;
    if let Some(out) = &args.output {
        let inputs = args.shape.inputs();
        let format = if args.ascii {
            StlFormat::Ascii
        } else {
            StlFormat::Binary
        };
        write_stl_file(out, &mesh, format, &inputs)?;
    }
    let summary = ShapeSummary::new(&shape, &metrics, &mesh, args.resolution);
    if args.json {
        super::print_json(&summary)?;
    } else {
        let ar = summary
            .ar
            .map_or("mixed".to_string(), |a| format!("{a:.4}"));
        outln!(
            "{} AR {ar}, dp {:.4} mm, {} capsules ({})",
            summary.kind,
            summary.dp_mm,
            summary.capsule_count,
            summary.pose
        );
        outln!(
            "  volume      {:.3} mm³   surface {:.3} mm²",
            summary.volume_mm3,
            summary.surface_mm2
        );
        outln!(
            "  sphericity  {:.4}        convexity {:.4} (hull {:.3} mm³)",
            summary.sphericity,
            summary.convexity,
            summary.hull_volume_mm3
        );
        let b = summary.bbox_mm;
        outln!(
            "  bbox        {:.3} × {:.3} × {:.3} mm, PD {:?}",
            b[0],
            b[1],
            b[2],
            summary.pd
        );
        outln!(
            "  mesh        {} triangles, {} ({} resolution)",
            summary.triangles,
            if summary.watertight {
                "watertight"
            } else {
                "NOT watertight"
            },
            summary.resolution
        );
        if let Some(out) = &args.output {
            outln!("  wrote       {}", out.display());
        }
    }
    Ok(())
}
