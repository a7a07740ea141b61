//! `aggfab flow`: porosity, tortuosity and lattice-Boltzmann permeability of a packing section.

use aggfab::dem::Fidelity;
use aggfab::flow::compute::{CollisionKind, DriveKind, FlowRequest, SolverRequest};
use aggfab::flow::lbm::Precision;
use aggfab::flow::tortuosity::PathSettings;
use aggfab::flow::{FlowResult, SectionRequest};
use aggfab::{Error, Result};
use clap::Args;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Args)]
#[command(
    after_help = "PACKING.json is what `aggfab pack -o` writes. The default section is the bed less the study's 30 mm at top \
and bottom (SPEC §4b); flow runs along +z between two open faces held at a pressure difference, with free-fluid \
buffers before and after the sample. Permeability by a D3Q19 lattice Boltzmann solver (TRT, Λ = 3/16: k does not \
depend on the relaxation time), on the fluid nodes only; tortuosity by the study's slice-by-slice path method and \
as the shortest pore path through the voxels.\n\
Examples:\n  aggfab flow p.json                                   (standard fidelity, default section)\n  \
aggfab flow p.json --fidelity fast --json\n  \
aggfab flow p.json --section-mm 40,160 --dx-mm 0.5 --out flow/\n  \
aggfab flow p.json --box-mm -20,20,-20,20,60,100 --tortuosity-only\n  \
aggfab flow p.json --dx-mm 0.5 --palabos-deck deck/ && deck/run.sh && aggfab flow p.json --from-palabos deck/"
)]
pub struct FlowArgs {
    /// The packing (JSON written by `aggfab pack -o`)
    pub packing: PathBuf,
    /// Cylinder section between two heights Z0,Z1, mm (packing coordinates); default: the bed
    /// less 30 mm at top and bottom
    #[arg(long = "section-mm", value_name = "Z0,Z1", value_parser = pair, conflicts_with = "box_mm", allow_hyphen_values = true)]
    pub section_mm: Option<[f64; 2]>,
    /// Box section X0,X1,Y0,Y1,Z0,Z1, mm; its four side faces are walls; default: none
    #[arg(long = "box-mm", value_name = "X0,X1,Y0,Y1,Z0,Z1", value_parser = six, allow_hyphen_values = true)]
    pub box_mm: Option<[f64; 6]>,
    /// Cell size, mm; default: from --fidelity (cells per smallest capsule diameter)
    #[arg(long = "dx-mm", value_name = "MM", allow_negative_numbers = true)]
    pub dx_mm: Option<f64>,
    /// fast (4 cells per smallest capsule diameter, flux tolerance 1e-3), standard (8, 1e-4) or
    /// paper (30, 1e-5)
    #[arg(long, default_value = "standard", value_parser = super::parse_arg::<Fidelity>)]
    pub fidelity: Fidelity,
    /// Porosity and tortuosity only: no flow computation
    #[arg(long)]
    pub tortuosity_only: bool,
    /// Worker threads; default: all cores (results are identical for any count)
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write a Palabos deck (voxels, C++ program, build and run scripts) into the new DIR
    /// instead of running aggfab's solver
    #[arg(long = "palabos-deck", value_name = "DIR", conflicts_with_all = ["from_palabos", "tortuosity_only"])]
    pub palabos_deck: Option<PathBuf>,
    /// Read the result of a run Palabos deck DIR into the same report
    #[arg(
        long = "from-palabos",
        value_name = "DIR",
        conflicts_with = "tortuosity_only"
    )]
    pub from_palabos: Option<PathBuf>,
    /// Write flow.json, velocity_slice.svg and flow_field.vtk into DIR (created if missing)
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object with every figure
    #[arg(long)]
    pub json: bool,
    /// Collision operator: trt (permeability independent of tau) or bgk (the study's)
    #[arg(long, default_value = "trt", value_parser = super::parse_arg::<CollisionKind>)]
    pub collision: CollisionKind,
    /// Relaxation time (TRT: tau+; lattice units, > 0.5); default: TRT chooses tau+ in
    /// 0.55–1 for the fewest iterations from the lattice's length and Carman–Kozeny (k does
    /// not depend on it), 1 for --drive force; BGK 1 (Palabos's tutorial's)
    #[arg(long)]
    pub tau: Option<f64>,
    /// f64 or f32 storage of the populations; default f64. f32 is 1.9× faster on large
    /// lattices (memory-bound) with k within 4e-7 of f64 (docs/flow.md)
    #[arg(long, default_value = "f64", value_parser = super::parse_arg::<Precision>)]
    pub precision: Precision,
    /// Flux tolerance (estimated relative distance from the steady flux); default: from --fidelity
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Iteration cap; default: from --fidelity (20,000 / 100,000 / 1,000,000)
    #[arg(long)]
    pub max_iterations: Option<u64>,
    /// pressure (difference between the open faces; default), study (Poiseuille velocity
    /// inlet, outlet at ambient pressure: the study's set-up) or force (body force, periodic)
    #[arg(long, default_value = "pressure", value_parser = super::parse_arg::<DriveKind>)]
    pub drive: DriveKind,
    /// Free fluid before and after the sample, mm; default: one smallest capsule diameter
    /// (at least 2 cells; 15 mm, the study's, with --drive study)
    #[arg(long = "buffer-mm", value_name = "MM")]
    pub buffer_mm: Option<f64>,
    /// Superficial velocity at which pressure drop and Reynolds numbers are quoted, mm/s;
    /// default 0.05 (the study's inlet, SPEC §4b)
    #[arg(long = "velocity-mm-s", value_name = "MM/S", default_value_t = 0.05)]
    pub velocity_mm_s: f64,
    /// Path method: slice spacing, mm; default 0.2 (SPEC §4b)
    #[arg(long = "slice-mm", value_name = "MM", default_value_t = 0.2)]
    pub slice_mm: f64,
    /// Path method: seed grid spacing, mm; default 5 (SPEC §4b)
    #[arg(long = "seed-grid-mm", value_name = "MM", default_value_t = 5.0)]
    pub seed_grid_mm: f64,
    /// Path method: pixel size of the binary slices, mm; default: the slice spacing
    #[arg(long = "pixel-mm", value_name = "MM")]
    pub pixel_mm: Option<f64>,
    /// Path method: largest turn between successive slices, degrees; default 45 (SPEC §4b)
    #[arg(long = "max-turn-deg", value_name = "DEG", default_value_t = 45.0)]
    pub max_turn_deg: f64,
}

fn numbers<const N: usize>(s: &str) -> std::result::Result<[f64; N], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{p}' is not a number (mm)"))
        })
        .collect::<std::result::Result<_, _>>()?;
    v.try_into().map_err(|v: Vec<f64>| {
        format!(
            "{} numbers given, {N} expected (comma-separated, mm)",
            v.len()
        )
    })
}

fn pair(s: &str) -> std::result::Result<[f64; 2], String> {
    numbers::<2>(s)
}

fn six(s: &str) -> std::result::Result<[f64; 6], String> {
    numbers::<6>(s)
}

impl FlowArgs {
    fn request(&self) -> Result<FlowRequest> {
        let v = aggfab::error::require_positive("--velocity-mm-s", self.velocity_mm_s, "mm/s")?;
        let section = match (self.section_mm, self.box_mm) {
            (Some([z0, z1]), _) => SectionRequest::Cylinder {
                z0_mm: z0,
                z1_mm: z1,
            },
            (None, Some(b)) => SectionRequest::Box {
                x_mm: [b[0], b[1]],
                y_mm: [b[2], b[3]],
                z_mm: [b[4], b[5]],
            },
            (None, None) => SectionRequest::Default,
        };
        if let Some(t) = self.threads {
            if t == 0 {
                return Err(Error::input(
                    "--threads",
                    "0 threads",
                    "give --threads 1 or more",
                ));
            }
        }
        Ok(FlowRequest {
            section,
            dx_mm: self.dx_mm,
            fidelity: self.fidelity,
            buffer_mm: self.buffer_mm,
            tortuosity_only: self.tortuosity_only,
            paths: PathSettings {
                slice_mm: self.slice_mm,
                grid_mm: self.seed_grid_mm,
                pixel_mm: self.pixel_mm.unwrap_or(self.slice_mm),
                max_turn_deg: self.max_turn_deg,
            },
            solver: SolverRequest {
                collision: self.collision,
                tau: self.tau,
                precision: self.precision,
                tolerance: self.tolerance,
                max_iterations: self.max_iterations,
                drive: self.drive,
            },
            velocity_m_s: v * 1e-3,
        })
    }
}

pub fn run(args: FlowArgs) -> Result<()> {
    let req = args.request()?;
    let (_, bed) = aggfab::flow::bed::load_packing(&args.packing)?;
    let inputs: Vec<&Path> = vec![args.packing.as_path()];
    if let Some(dir) = &args.palabos_deck {
        let m = aggfab::flow::palabos::write_deck(dir, &bed, &req, &args.packing)?;
        if args.json {
            return super::print_json(&m);
        }
        outln!(
            "Palabos deck written to {}: lattice {:?} (Palabos axes), {}",
            dir.display(),
            m.dims_palabos,
            m.prepared.section.description
        );
        outln!(
            "  build and run:  {0}/build.sh && NP=2 {0}/run.sh",
            dir.display()
        );
        outln!(
            "  read back:      aggfab flow {} --from-palabos {}",
            args.packing.display(),
            dir.display()
        );
        return Ok(());
    }
    let (mut result, slice, outcome) = match &args.from_palabos {
        Some(dir) => {
            let (r, s) = aggfab::flow::palabos::read_deck(dir, &bed, &args.packing)?;
            (r, s, None)
        }
        None => {
            let show = !args.json && std::io::stderr().is_terminal() && !args.tortuosity_only;
            let bar = indicatif::ProgressBar::hidden();
            if show {
                bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{spinner} lattice Boltzmann: {msg} [{elapsed}]",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
                );
                bar.set_message("voxels and tortuosity");
            }
            let b = bar.clone();
            let mut progress = move |it: u64, residual: f64| {
                b.set_message(format!("iteration {it}, flux residual {residual:.2e}"));
                b.tick();
                true
            };
            let o = aggfab::flow::run(&bed, &req, args.threads, Some(&mut progress))?;
            bar.finish_and_clear();
            let s = aggfab::flow::slice_of(&o);
            (o.result.clone(), s, Some(o))
        }
    };
    let solver = result
        .flow
        .as_ref()
        .map(|f| f.run.solver.clone())
        .unwrap_or_else(|| "aggfab".into());
    if let Some(dir) = &args.out {
        result = aggfab::flow::write_outputs(
            dir,
            &result,
            slice.as_ref(),
            outcome.as_ref(),
            &solver,
            &inputs,
        )?;
    }
    if args.json {
        return super::print_json(&result);
    }
    print_text(&result);
    Ok(())
}

fn print_text(r: &FlowResult) {
    outln!(
        "flow through {} ({} cells of {:.3} mm, {:.1} per smallest capsule diameter)",
        r.section.description,
        r.grid
            .dims
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
            .join(" × "),
        r.dx_mm,
        r.grid.cells_per_dp
    );
    if let Some(n) = &r.section.note {
        outln!("  note          {n}");
    }
    outln!(
        "  porosity      {:.4} of the voxels ({:.4} from the capsules; voxel error {:+.4})",
        r.porosity,
        r.porosity_reference,
        r.grid.porosity_error
    );
    outln!(
        "  tortuosity    {:.3} ± {:.3} by the study's paths ({} paths, {} slices); shortest pore path {:.3}; correlation 1 − 1.5 ln ε = {:.3}",
        r.tortuosity_geometric,
        r.paths.sd,
        r.paths.paths,
        r.paths.slices,
        r.tortuosity_shortest,
        r.tortuosity_correlation
    );
    match &r.flow {
        Some(f) => {
            outln!(
                "  permeability  {:.4e} m² ({:.1} darcy); Carman–Kozeny {:.4e} m² (ratio {:.3}; Ψ {:.3}, d_eq {:.2} mm)",
                f.permeability_m2,
                f.permeability_darcy,
                r.permeability_carman_kozeny_m2,
                f.permeability_m2 / r.permeability_carman_kozeny_m2,
                r.sphericity,
                r.equivalent_diameter_mm
            );
            outln!(
                "  hydraulic     tortuosity <|u|>/<u_z> = {:.3}",
                f.lattice.tortuosity_hydraulic
            );
            outln!(
                "  at q = {:.3} mm/s  interstitial {:.3} mm/s, Δp {:.4} Pa over {:.1} mm ({:.3} Pa/m), Re {:.3} on d_eq, {:.2} on the width",
                f.superficial_velocity_m_s * 1e3,
                f.interstitial_velocity_m_s * 1e3,
                f.pressure_drop_pa,
                r.section.height_mm,
                f.pressure_gradient_pa_m,
                f.reynolds_particle,
                f.reynolds_width
            );
            outln!(
                "  solver        {} {} Λ {:.4}, {} iterations (flux residual {:.1e} < {:.0e}), {} fluid nodes, {:.1} MLUPS on {} threads",
                f.run.solver,
                f.run.collision.name(),
                f.run.magic,
                f.run.iterations,
                f.run.residual,
                f.run.tolerance,
                r.fluid_nodes,
                f.run.mlups,
                f.run.threads
            );
        }
        None => outln!(
            "  permeability  not computed (--tortuosity-only); Carman–Kozeny {:.4e} m²",
            r.permeability_carman_kozeny_m2
        ),
    }
    outln!("  wall time     {:.1} s", r.wall_s);
    for f in &r.files {
        outln!("  wrote         {f}");
    }
}
