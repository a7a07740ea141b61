//! `aggfab pack`: pour or compress a packing of aggregates with the DEM (SPEC §4).

use aggfab::dem::scene::{self, BodySpec, RunOptions, SceneConfig, SceneKind};
use aggfab::dem::{BodyTemplate, Fidelity, Integrator, Packing};
use aggfab::geometry::{self, Resolution, ShapeKind};
use aggfab::{Error, Result};
use clap::Args;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args)]
#[command(
    after_help = "Scene parameters come from the scene profile (the SPEC §4 values are built in: \
profiles/scenes/pour.toml and compress.toml); --profile FILE overrides keys, flags override the profile.\n\
Examples:\n  aggfab pack --shape sphere --count 2470 --json          (SPEC pour of 733 mm³ spheres)\n  \
aggfab pack --shape tetrapod --ar 4.5 --count 500 --threads 2 --vtk out/\n  \
aggfab pack --shape star --dp 5 --count 3000 --scene compress --checkpoint run.ckpt\n  \
aggfab pack --resume run.ckpt --json"
)]
pub struct PackArgs {
    /// sphere, tetrapod, dolos, tetrahedron, star, cross or custom
    #[arg(
        long,
        value_enum,
        required_unless_present = "resume",
        conflicts_with = "resume"
    )]
    pub shape: Option<ShapeKind>,
    #[command(flatten)]
    pub body: super::shape_args::ShapeFlags,
    /// Number of bodies
    #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
    pub count: Option<usize>,
    /// pour (SPEC §4 porosity study) or compress (stress study); default: the profile's kind,
    /// else pour. Given with a profile of the other kind: an error, never overridden
    #[arg(long, value_enum)]
    pub scene: Option<SceneKind>,
    /// Scene profile (TOML) merged over the built-in one of its kind
    #[arg(long)]
    pub profile: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = Fidelity::Paper, long_help = super::FIDELITY_HELP)]
    /// fast | standard | paper [default: paper = the profile as written, SPEC values]
    pub fidelity: Fidelity,
    /// verlet or ab3 (overrides the profile; default: the profile's, verlet)
    #[arg(long, value_enum)]
    pub integrator: Option<Integrator>,
    /// Time step, s (overrides the profile)
    #[arg(long = "dt", value_name = "S")]
    pub dt_s: Option<f64>,
    /// Worker threads (default: all cores)
    #[arg(long)]
    pub threads: Option<usize>,
    /// Random seed for insertion positions, orientations and velocities
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the run's state to FILE periodically (resume with --resume FILE)
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Wall-clock seconds between checkpoints
    #[arg(long = "checkpoint-every", value_name = "S", default_value_t = 60.0)]
    pub checkpoint_every_s: f64,
    /// Continue a checkpointed run (its scene, bodies and seed come from the file)
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Write VTK frames of the bodies (ParaView) into DIR
    #[arg(long, value_name = "DIR")]
    pub vtk: Option<PathBuf>,
    /// Write the whole packing (bodies, contacts, container, figures) as JSON to FILE
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Print one JSON object with the run's figures
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Summary<'a> {
    scene: &'static str,
    shape: &'a str,
    #[serde(flatten)]
    stats: &'a aggfab::dem::RunStats,
    /// The issue-4 contract's name of `porosity_trimmed` (30 mm off the bottom and the top).
    porosity_core: f64,
    output: Option<String>,
    checkpoint: Option<String>,
}

pub fn run(args: PackArgs) -> Result<()> {
    if !(args.checkpoint_every_s.is_finite() && args.checkpoint_every_s > 0.0) {
        return Err(Error::input(
            "--checkpoint-every",
            format!(
                "{} is not a positive number of seconds",
                args.checkpoint_every_s
            ),
            "give seconds > 0",
        ));
    }
    if let Some(dir) = &args.vtk {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create the VTK directory", e))?;
    }
    let mut inputs: Vec<PathBuf> = args
        .body
        .capsules
        .iter()
        .chain(args.profile.iter())
        .chain(args.resume.iter())
        .cloned()
        .collect();
    inputs.dedup();
    let show = !args.json && std::io::stderr().is_terminal();
    let bar = super::progress::DemBar::new(show);
    let mut progress = bar.callback();
    for out in args.output.iter().chain(args.checkpoint.iter()) {
        aggfab::output::refuse_input_overwrite(
            out,
            &inputs.iter().map(|p| p.as_path()).collect::<Vec<_>>(),
        )?;
    }
    let opts = RunOptions {
        threads: args.threads,
        seed: args.seed,
        fidelity: args.fidelity,
        checkpoint: args.checkpoint.clone(),
        checkpoint_interval_s: args.checkpoint_every_s,
        vtk_dir: args.vtk.clone(),
        progress: if show { Some(&mut progress) } else { None },
        inputs: inputs.clone(),
    };
    let (packing, shape_name) = match &args.resume {
        Some(path) => {
            let p = scene::resume_scene(path, opts)?;
            let name = p
                .templates
                .first()
                .map(|t| t.name.clone())
                .unwrap_or_default();
            (p, name)
        }
        None => {
            let kind = args.shape.expect("clap requires --shape");
            let mut cfg = match &args.profile {
                Some(path) => SceneConfig::from_file(path, args.scene)?,
                None => SceneConfig::spec(args.scene.unwrap_or(SceneKind::Pour)),
            };
            if let Some(kind) = args.scene {
                if cfg.kind() != kind {
                    return Err(Error::input(
                        "--scene",
                        format!(
                            "{} was given, but the profile is a {} scene",
                            kind.name(),
                            cfg.kind().name()
                        ),
                        "drop --scene or use a matching profile",
                    ));
                }
            }
            cfg.apply_preset(args.fidelity);
            if let Some(i) = args.integrator {
                cfg.time.integrator = i;
            }
            if let Some(dt) = args.dt_s {
                cfg.time.dt_s = Some(aggfab::error::require_positive("--dt", dt, "s")?);
            }
            cfg.validate("scene")?;
            let custom = args.body.custom()?;
            let mut req = args.body.request();
            if req.dp_mm.is_none() && req.volume_mm3.is_none() && kind != ShapeKind::Custom {
                req.dp_mm = cfg.particles.dp_mm;
            }
            let shape = geometry::resolve(kind, &req, custom, Resolution::Standard)?;
            let template = BodyTemplate::from_shape(
                &shape,
                cfg.particles.density_kg_per_m3,
                Resolution::Standard,
            )?;
            let count = args.count.expect("clap requires --count");
            let spec = BodySpec::single(template, count);
            (
                scene::run_scene(&cfg, &spec, opts)?,
                kind.name().to_string(),
            )
        }
    };
    bar.finish();
    if let Some(out) = &args.output {
        write_packing(out, &packing, &inputs)?;
    }
    let s = &packing.stats;
    if args.json {
        super::print_json(&Summary {
            scene: packing.scene.kind().name(),
            shape: &shape_name,
            stats: s,
            porosity_core: s.porosity_trimmed,
            output: args.output.as_ref().map(|p| p.display().to_string()),
            checkpoint: args.checkpoint.as_ref().map(|p| p.display().to_string()),
        })?;
    } else {
        outln!(
            "{} scene: {} {} bodies ({} capsules), {}",
            packing.scene.kind().name(),
            s.bodies,
            shape_name,
            s.capsules,
            s.stop_reason
        );
        outln!(
            "  porosity    {:.4} (trimmed {:.4}), bed {:.1} mm, max overlap {:.4} dp",
            s.porosity,
            s.porosity_trimmed,
            s.bed_height_m * 1e3,
            s.max_overlap_dp
        );
        outln!(
            "  time        {} steps of {:.3e} s = {:.3} s simulated in {:.1} s ({:.3e} body-steps/s, {} threads)",
            s.steps,
            s.dt_s,
            s.simulated_s,
            s.wall_s,
            s.body_steps_per_s,
            s.threads
        );
        if !s.phases.is_empty() {
            outln!(
                "  phases      {}",
                aggfab::dem::packing::PhaseStats::summary(&s.phases)
            );
        }
        outln!(
            "  contacts    {} between bodies (coordination {:.2}), {} with walls; kinetic energy {:.3e} J",
            s.contacts,
            s.coordination,
            s.wall_contacts,
            s.kinetic_energy_j
        );
        if let Some(f) = packing.container.piston_force_n {
            outln!(
                "  piston      {:.1} N at z = {:.1} mm",
                f,
                packing.container.piston_z_m.unwrap_or(0.0) * 1e3
            );
        }
        for w in &s.warnings {
            outln!("  warning: {w}");
        }
        if let Some(out) = &args.output {
            outln!("  wrote       {}", out.display());
        }
    }
    Ok(())
}

fn write_packing(path: &std::path::Path, packing: &Packing, inputs: &[PathBuf]) -> Result<()> {
    let inputs: Vec<&std::path::Path> = inputs.iter().map(|p| p.as_path()).collect();
    aggfab::output::write_atomic(path, &inputs, |w| {
        serde_json::to_writer(&mut *w, packing).map_err(std::io::Error::other)?;
        writeln!(w)
    })
}
