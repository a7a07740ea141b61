//! `aggfab validate`: pack the sintered aggregates, compute each particle's local stress under
//! the design load and judge the expected share of broken particles (Weibull).

use aggfab::dem::{Fidelity, SceneKind};
use aggfab::dem_bridge::sintered::AnisotropicScale;
use aggfab::dem_bridge::strength::StrengthModel;
use aggfab::dem_bridge::validate::{BodySource, LoadModel, ValidateRequest, Validation, validate};
use aggfab::dem_bridge::verdict::{
    StrengthOptions, StrengthProfile, WorstParticle, study_strength,
};
use aggfab::dem_bridge::{export, plots};
use aggfab::geometry::{self, Capsule, Resolution, ShapeKind};
use aggfab::{Error, Result};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Args)]
#[command(
    after_help = "The body is the designed shape (--shape ...), shrunk by the predicted sintering \
shrinkage when given (--shrinkage-ld-pct/--shrinkage-pd-pct, or read from a thermal/compensate JSON with \
--sintered-from); a compensated print sinters to nominal size, so without shrinkage the shape packs as designed. \
--sintered-from also accepts a JSON with a \"capsules\" list (e.g. `aggfab shape --json`), packed as it is.\n\
The strength comes from the material profile's [strength] section (default: the study feedstock): Weibull \
modulus, characteristic strength and its test, elastic constants. Each particle's peak tensile stress under its \
contact forces (frame model, or FE for the worst with --strength-model paper) gives its failure probability; the \
verdict passes when the expected broken share at the design load is below the profile's allowed share \
(docs/strength.md).\n\
Examples:\n  aggfab validate --shape tetrapod --ar 4.5 --volume 733 --scene pour --design-load-kpa 700 --json\n  \
aggfab validate --shape star --ar 3 --dp 5 --scene compress --fidelity standard --out star-run/\n  \
aggfab validate --shape tetrahedron --sintered-from compensate.json --design-load-kpa 700\n\
LAMMPS (packings beyond one machine; docs/lammps.md):\n  \
aggfab validate --shape tetrapod --ar 4.5 --volume 733 --scene pour --count 40 --fidelity fast --lammps-deck deck/\n  \
(cd deck && mpirun -np 2 lmp -in in.aggfab -log log.lammps)\n  \
aggfab validate --from-lammps deck/ --design-load-kpa 700 --json"
)]
pub struct ValidateArgs {
    /// sphere, tetrapod, dolos, tetrahedron, star, cross or custom (the designed body)
    #[arg(long, value_enum)]
    pub shape: Option<ShapeKind>,
    #[command(flatten)]
    pub body: super::shape_args::ShapeFlags,
    /// JSON with shrinkage_ld_pct and shrinkage_pd_pct (aggfab thermal/compensate --json), or
    /// with a "capsules" list (packed as it is)
    #[arg(long = "sintered-from", value_name = "FILE.json")]
    pub sintered_from: Option<PathBuf>,
    /// Linear sintering shrinkage in the layer plane, % of the printed size (negative: growth);
    /// give it with --shrinkage-pd-pct; default: none (the body packs as designed)
    #[arg(
        long = "shrinkage-ld-pct",
        value_name = "PCT",
        allow_negative_numbers = true
    )]
    pub shrinkage_ld_pct: Option<f64>,
    /// Linear sintering shrinkage along the print direction, % of the printed size; give it
    /// with --shrinkage-ld-pct; default: none
    #[arg(
        long = "shrinkage-pd-pct",
        value_name = "PCT",
        allow_negative_numbers = true
    )]
    pub shrinkage_pd_pct: Option<f64>,
    /// Bodies (default: from the fidelity preset's bed size)
    #[arg(long)]
    pub count: Option<usize>,
    /// pour (SPEC §4 porosity study) or compress (stress study); default: the profile's kind,
    /// else compress. Given with a profile of the other kind: an error, never overridden
    #[arg(long, value_enum)]
    pub scene: Option<SceneKind>,
    /// DEM scene profile over the SPEC defaults
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Vertical design pressure on the packing, kPa
    #[arg(
        long = "design-load-kpa",
        value_name = "KPA",
        default_value_t = 700.0,
        allow_negative_numbers = true
    )]
    pub design_load_kpa: f64,
    /// Material profile with a [strength] section
    #[arg(long)]
    pub material: Option<PathBuf>,
    /// The parts were debound in a powder bed (strength × the profile's powder_bed_factor)
    #[arg(long = "powder-bed")]
    pub powder_bed: bool,
    /// fast | standard | paper [default: standard, the preset that judges a design]
    #[arg(long, value_enum, default_value_t = Fidelity::Standard, long_help = super::FIDELITY_HELP)]
    pub fidelity: Fidelity,
    /// Particle stresses: fast (frame of Timoshenko beams on the capsule skeleton) or paper (FE
    /// of the worst --fe-top-n bodies by the fast model); default: paper at --fidelity paper,
    /// else fast
    #[arg(long = "strength-model", value_name = "MODEL", value_parser = super::parse_arg::<StrengthModel>)]
    pub strength_model: Option<StrengthModel>,
    /// With --strength-model paper: how many bodies (largest fast failure probability first) FE
    /// re-analyses
    #[arg(long = "fe-top-n", value_name = "N", default_value_t = aggfab::dem_bridge::verdict::DEFAULT_FE_TOP_N)]
    pub fe_top_n: usize,
    /// How the design load reaches the packing: piston (pressed to the design pressure and
    /// held at rest) or linear (the scene's own load scaled, a screening estimate); default:
    /// linear at fast, piston at standard and paper (linear with --lammps-deck, whose deck has
    /// no design-load piston)
    #[arg(long = "load-model", value_enum)]
    pub load_model: Option<LoadModel>,
    /// Write the DEM state to FILE every --checkpoint-every seconds; if FILE already holds a
    /// checkpoint of this very scene (same flags, profile and seed), the run resumes from it
    /// (default: none)
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Wall-clock seconds between checkpoints
    #[arg(long = "checkpoint-every", value_name = "S", default_value_t = 60.0)]
    pub checkpoint_every_s: f64,
    /// DEM worker threads (default: all cores; the result does not depend on it)
    #[arg(long)]
    pub threads: Option<usize>,
    /// Random seed of the insertion (orientations, positions, sizes)
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the analysis JSON, figures (SVG), VTK of bodies and contacts into DIR
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON on stdout (keys: docs/dem_bridge.md, docs/strength.md)
    #[arg(long)]
    pub json: bool,
    /// Write the scene as a LAMMPS input deck into DIR (glued-sphere rigid bodies, runnable
    /// under MPI) instead of running aggfab's DEM; docs/lammps.md
    #[arg(
        long = "lammps-deck",
        value_name = "DIR",
        conflicts_with = "from_lammps"
    )]
    pub lammps_deck: Option<PathBuf>,
    /// Spheres per capsule of the deck's glued bodies: auto (grooves between spheres at most
    /// 0.05 dp deep) or a whole number from 2
    #[arg(long = "lammps-spheres", value_name = "K", default_value = "auto")]
    pub lammps_spheres: String,
    /// Run aggfab's DEM on the bodies a LAMMPS deck would have: K glued spheres per capsule
    /// (auto or a whole number from 2), at the deck's step; the porosity is of the capsule
    /// bodies in their final poses. A diagnostic, to tell the body model from the engine
    /// (with `[contact] merge = false` in the profile, as LAMMPS has it); docs/lammps.md
    #[arg(
        long = "glued-spheres",
        value_name = "K",
        conflicts_with_all = ["from_lammps", "lammps_deck"]
    )]
    pub glued_spheres: Option<String>,
    /// Analyse and judge a finished LAMMPS run of a deck written with --lammps-deck: DIR is the
    /// deck directory after `mpirun -np N lmp -in in.aggfab` (the body and scene come from it)
    #[arg(
        long = "from-lammps",
        value_name = "DIR",
        conflicts_with_all = ["shape", "sintered_from", "capsules", "count", "profile"]
    )]
    pub from_lammps: Option<PathBuf>,
}

/// What `--sintered-from` may hold.
#[derive(Deserialize)]
struct SinteredFrom {
    capsules: Option<Vec<Capsule>>,
    shrinkage_ld_pct: Option<f64>,
    shrinkage_pd_pct: Option<f64>,
    pd: Option<[f64; 3]>,
}

/// The JSON line `aggfab validate --json` prints (issue 5's keys first, then issue 12's).
#[derive(Serialize)]
struct Summary<'a> {
    porosity: f64,
    /// The issue-5 contract's name of `porosity_interior`.
    porosity_core: f64,
    /// Porosity at least one particle length from every wall and the bed top.
    porosity_interior: f64,
    /// Porosity of the bed less 30 mm at the bottom and the top (`aggfab pack`'s).
    porosity_trimmed: f64,
    /// How the design load reached the packing: piston or linear.
    load_model: &'static str,
    k_tail: Option<f64>,
    k_tail_ci: Option<[f64; 2]>,
    dist_type: Option<&'static str>,
    max_stress_ratio: f64,
    q999_stress_ratio: f64,
    /// Load at which 0.1 % break over the design load (null: never reached).
    safety_factor: Option<f64>,
    pass: bool,
    strength_model: &'a str,
    broken_fraction: f64,
    load_at_0p1pct_broken_kpa: Option<f64>,
    load_at_1pct_broken_kpa: Option<f64>,
    worst_particles: &'a [WorstParticle],
    bodies: usize,
    contacts: usize,
    wall_s: f64,
    /// The DEM run's steps and wall time, phase by phase (pour/settle/piston approach/hold).
    phases: &'a [aggfab::dem::packing::PhaseStats],
    coordination: f64,
    permeability_m2: f64,
    tortuosity: f64,
    sphericity: f64,
    verdict: &'a aggfab::dem_bridge::verdict::Verdict,
    sintered_volume_rel_error: Option<f64>,
    sintered_surface_rel_error: Option<f64>,
    scene: &'static str,
    fidelity: &'static str,
    /// Which DEM made the packing: aggfab, or lammps (read back with --from-lammps).
    engine: &'static str,
    /// The packing's warnings (an overlap above SPEC's limit, a bed too low to trim, a
    /// diagnostic run of stand-in bodies).
    warnings: &'a [String],
    #[serde(skip_serializing_if = "Option::is_none")]
    lammps: Option<&'a aggfab::dem_bridge::lammps::ImportReport>,
    outputs: Vec<String>,
}

fn body_source(args: &ValidateArgs) -> Result<BodySource> {
    let from: Option<SinteredFrom> = match &args.sintered_from {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| Error::unreadable(p, &e))?;
            Some(serde_json::from_str(&text).map_err(|e| {
                Error::input(p.display().to_string(), format!("not a JSON report ({e})"), "give the JSON of `aggfab compensate --json`, `aggfab thermal --json` or `aggfab shape --json`")
            })?)
        }
        None => None,
    };
    if let Some(SinteredFrom {
        capsules: Some(c), ..
    }) = &from
    {
        if args.shape.is_some() {
            return Err(Error::input(
                "--sintered-from",
                "the file already holds the capsules",
                "drop --shape",
            ));
        }
        return Ok(BodySource::Capsules {
            name: "sintered".into(),
            capsules: c.clone(),
        });
    }
    let kind = args.shape.ok_or_else(|| {
        Error::input(
            "--shape",
            "no body to pack",
            "give --shape KIND (with --ar/--dp/--volume), or --sintered-from FILE with capsules",
        )
    })?;
    let custom = args.body.custom()?;
    let req = args.body.request();
    let shape = geometry::resolve(kind, &req, custom, Resolution::Standard)?;
    let (ld, pd_pct, pd) = match &from {
        Some(f) => {
            if args.shrinkage_ld_pct.is_some() || args.shrinkage_pd_pct.is_some() {
                return Err(Error::input(
                    "--sintered-from",
                    "shrinkage given twice (file and flags)",
                    "use one of them",
                ));
            }
            let origin = args.sintered_from.as_ref().unwrap().display().to_string();
            let need = |v: Option<f64>, k: &str| {
                v.ok_or_else(|| Error::input(&origin, format!("no {k}"), "give a thermal/compensate report (they carry shrinkage_ld_pct and shrinkage_pd_pct)"))
            };
            (
                need(f.shrinkage_ld_pct, "shrinkage_ld_pct")?,
                need(f.shrinkage_pd_pct, "shrinkage_pd_pct")?,
                f.pd.unwrap_or(shape.pd),
            )
        }
        None => match (args.shrinkage_ld_pct, args.shrinkage_pd_pct) {
            (Some(l), Some(p)) => (l, p, shape.pd),
            (None, None) => (0.0, 0.0, shape.pd),
            _ => {
                return Err(Error::input(
                    "--shrinkage-ld-pct/--shrinkage-pd-pct",
                    "only one direction given",
                    "give both, or neither",
                ));
            }
        },
    };
    Ok(BodySource::Shape {
        shape,
        scale: AnisotropicScale::from_shrinkage_pct(ld, pd_pct, pd)?,
    })
}

/// The strength model: the flag, or paper at the paper fidelity.
fn strength_options(args: &ValidateArgs) -> StrengthOptions {
    let model = args.strength_model.unwrap_or(match args.fidelity {
        Fidelity::Paper => StrengthModel::Paper,
        _ => StrengthModel::Fast,
    });
    StrengthOptions {
        fe_top_n: args.fe_top_n,
        ..StrengthOptions::of(model)
    }
}

pub fn run(args: ValidateArgs) -> Result<()> {
    let strength: StrengthProfile = match &args.material {
        Some(p) => StrengthProfile::from_file(p)?,
        None => study_strength(),
    };
    aggfab::error::require_positive("--design-load-kpa", args.design_load_kpa, "kPa")?;
    aggfab::error::require_positive("--checkpoint-every", args.checkpoint_every_s, "s")?;
    if let Some(ck) = &args.checkpoint {
        let inputs: Vec<&Path> = args
            .body
            .capsules
            .iter()
            .chain(args.profile.iter())
            .chain(args.sintered_from.iter())
            .map(|p| p.as_path())
            .collect();
        aggfab::output::refuse_input_overwrite(ck, &inputs)?;
    }
    if let Some(0) = args.count {
        return Err(Error::input("--count", "0 bodies", "give at least 1"));
    }
    if let Some(dir) = &args.from_lammps {
        let (v, import) = aggfab::dem_bridge::lammps::validate_from_lammps(
            dir,
            args.design_load_kpa,
            &strength,
            args.powder_bed,
            &strength_options(&args),
        )?;
        return report(&args, &v, Some(&import));
    }
    let body = body_source(&args)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| {
            Error::input(
                dir.display().to_string(),
                format!("cannot create it ({e})"),
                "choose a writable --out directory",
            )
        })?;
    }
    let scene = match (args.scene, &args.profile) {
        (Some(k), _) => k,
        (None, Some(p)) => aggfab::dem::SceneConfig::from_file(p, None)?.kind(),
        (None, None) => SceneKind::Compress,
    };
    let req = ValidateRequest {
        body,
        scene,
        profile: args.profile.clone(),
        count: args.count,
        fidelity: args.fidelity,
        threads: args.threads,
        seed: args.seed,
        design_load_kpa: args.design_load_kpa,
        // A LAMMPS deck replays the scene without a design-load piston: linear unless asked.
        load_model: args.load_model.unwrap_or(
            if args.lammps_deck.is_some() || args.glued_spheres.is_some() {
                LoadModel::Linear
            } else {
                LoadModel::default_for(args.fidelity)
            },
        ),
        strength,
        powder_bed: args.powder_bed,
        resolution: Resolution::Standard,
        strength_options: strength_options(&args),
        checkpoint: args.checkpoint.clone(),
        checkpoint_every_s: args.checkpoint_every_s,
    };
    if let Some(dir) = &args.lammps_deck {
        return super::lammps::write(dir, &args, &req);
    }
    let show = !args.json && std::io::stderr().is_terminal();
    let bar = super::progress::DemBar::new(show);
    let mut progress = bar.callback();
    let v = match &args.glued_spheres {
        Some(k) => {
            let spheres =
                aggfab::dem_bridge::lammps::SpheresPerCapsule::parse_option(k, "--glued-spheres")?;
            let (v, _k) = aggfab::dem_bridge::lammps::validate_glued(
                &req,
                spheres,
                if show { Some(&mut progress) } else { None },
            )?;
            v
        }
        None => validate(&req, if show { Some(&mut progress) } else { None })?,
    };
    bar.finish();
    report(&args, &v, None)
}

/// Prints (or writes, with --out) a validation, aggfab's own or read back from LAMMPS.
fn report(
    args: &ValidateArgs,
    v: &Validation,
    lammps: Option<&aggfab::dem_bridge::lammps::ImportReport>,
) -> Result<()> {
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| {
            Error::input(
                dir.display().to_string(),
                format!("cannot create it ({e})"),
                "choose a writable --out directory",
            )
        })?;
    }
    let outputs = match &args.out {
        Some(dir) => write_outputs(dir, v, args)?,
        None => Vec::new(),
    };
    let a = &v.analysis;
    let summary = Summary {
        porosity: a.porosity,
        porosity_core: a.porosity_interior,
        porosity_interior: a.porosity_interior,
        porosity_trimmed: v.packing.stats.porosity_trimmed,
        load_model: v.load_model.name(),
        k_tail: a.forces.as_ref().map(|f| f.k_tail),
        k_tail_ci: a.forces.as_ref().map(|f| f.k_tail_ci),
        dist_type: a.forces.as_ref().map(|f| match f.dist_type {
            aggfab::dem_bridge::forces::DistributionType::A => "A",
            aggfab::dem_bridge::forces::DistributionType::B => "B",
        }),
        max_stress_ratio: v.verdict.max_stress_ratio,
        q999_stress_ratio: v.verdict.q999_stress_ratio,
        safety_factor: v.verdict.safety_factor,
        pass: v.verdict.pass,
        strength_model: &v.verdict.strength_model,
        broken_fraction: v.verdict.broken_fraction,
        load_at_0p1pct_broken_kpa: v.verdict.load_at_0p1pct_broken_kpa,
        load_at_1pct_broken_kpa: v.verdict.load_at_1pct_broken_kpa,
        worst_particles: &v.verdict.worst_particles,
        bodies: a.bodies,
        contacts: a.contacts,
        wall_s: v.packing.stats.wall_s,
        phases: &v.packing.stats.phases,
        coordination: a.coordination,
        permeability_m2: a.permeability_m2,
        tortuosity: a.tortuosity,
        sphericity: v.sphericity,
        verdict: &v.verdict,
        sintered_volume_rel_error: v.sintered.as_ref().map(|s| s.volume_rel_error),
        sintered_surface_rel_error: v.sintered.as_ref().map(|s| s.surface_rel_error),
        scene: v.packing.scene.kind().name(),
        fidelity: v.preset.fidelity.name(),
        engine: match (lammps.is_some(), args.glued_spheres.is_some()) {
            (true, _) => "lammps",
            (false, true) => "aggfab, glued spheres",
            (false, false) => "aggfab",
        },
        warnings: &v.packing.stats.warnings,
        lammps,
        outputs,
    };
    if args.json {
        return super::print_json(&summary);
    }
    outln!(
        "{} {} bodies ({} scene, {} preset): porosity {:.4} (interior {:.4}), coordination {:.2}",
        summary.bodies,
        v.body_name,
        summary.scene,
        summary.fidelity,
        a.porosity,
        a.porosity_interior,
        a.coordination
    );
    if !summary.phases.is_empty() {
        outln!(
            "  dem         {:.1} s: {}",
            summary.wall_s,
            aggfab::dem::packing::PhaseStats::summary(summary.phases)
        );
    }
    if let Some(r) = lammps {
        outln!(
            "  lammps      {} atoms on {} ranks, {} steps ({:.3} s simulated, loop {:.1} s), {} sphere contacts → {} capsule contacts, rigid fit within {:.1e} m",
            r.atoms,
            r.ranks,
            r.steps,
            r.simulated_s,
            r.lammps_loop_s,
            r.sphere_contacts,
            r.capsule_contacts,
            r.max_fit_residual_m
        );
    }
    if let Some(f) = &a.forces {
        outln!(
            "  forces      P(f) type {:?}, tail k = {:.3} [{:.3}, {:.3}] over {} contacts",
            f.dist_type,
            f.k_tail,
            f.k_tail_ci[0],
            f.k_tail_ci[1],
            f.contacts
        );
    }
    outln!(
        "  stress      max i = {:.2}, 99.9 % i = {:.2}",
        v.verdict.max_stress_ratio,
        v.verdict.q999_stress_ratio
    );
    let vd = &v.verdict;
    let kpa = |x: Option<f64>| x.map_or("never".to_string(), |l| format!("{l:.0} kPa"));
    outln!(
        "  verdict     {} — expected broken share {:.3e} at {} kPa (allowed {}); 0.1 % break at {}, 1 % at {}; safety factor {} ({} model)",
        if vd.pass { "PASS" } else { "FAIL" },
        vd.broken_fraction,
        vd.design_load_kpa,
        vd.allowed_broken_fraction,
        kpa(vd.load_at_0p1pct_broken_kpa),
        kpa(vd.load_at_1pct_broken_kpa),
        vd.safety_factor
            .map_or("—".to_string(), |s| format!("{s:.2}")),
        vd.strength_model
    );
    for w in vd.worst_particles.iter().take(3) {
        outln!(
            "  worst       body {} ({}): peak tensile {:.1} MPa at the {} (averaged {:.2} MPa, ×{:.0}), P_f {:.3e}",
            w.body,
            w.shape,
            w.peak_tensile_stress_mpa,
            w.peak_region,
            w.averaged_stress_mpa,
            w.peak_to_averaged,
            w.failure_probability
        );
    }
    for o in &summary.outputs {
        outln!("  wrote       {o}");
    }
    for w in summary.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

fn write_outputs(dir: &Path, v: &Validation, args: &ValidateArgs) -> Result<Vec<String>> {
    let mut out = Vec::new();
    let json = serde_json::to_vec_pretty(v)
        .map_err(|e| Error::Internal(format!("encoding the analysis: {e}")))?;
    let p = dir.join("validation.json");
    aggfab::output::write_bytes_atomic(&p, &[], &json)?;
    out.push(p.display().to_string());
    let p = dir.join("bodies.vtk");
    export::write_bodies_vtk(&p, &v.packing, &v.analysis)?;
    out.push(p.display().to_string());
    let p = dir.join("contacts.vtk");
    export::write_contacts_vtk(&p, &v.packing)?;
    out.push(p.display().to_string());
    let p = dir.join("worst_particles.vtk");
    v.detail
        .write_worst_vtk(&p, &v.verdict, &strength_options(args))?;
    out.push(p.display().to_string());
    let p = dir.join("broken_fraction.svg");
    aggfab::output::write_bytes_atomic(
        &p,
        &[],
        plots::broken_fraction_svg(&v.verdict)?.as_bytes(),
    )?;
    out.push(p.display().to_string());
    for (name, svg) in plots::figures(&v.packing, &v.analysis)? {
        let p = dir.join(format!("{name}.svg"));
        aggfab::output::write_bytes_atomic(&p, &[], svg.as_bytes())?;
        out.push(p.display().to_string());
    }
    Ok(out)
}
