//! `aggfab strength`: one particle under given contact loads — its peak tensile stress, where it
//! is, and its Weibull failure probability.

use aggfab::dem_bridge::strength::fe::{DEFAULT_FE, FeOptions, Order};
use aggfab::dem_bridge::strength::loads::{check_loads, read_loads};
use aggfab::dem_bridge::strength::packing::{BodyLoads, analyse_bodies};
use aggfab::dem_bridge::strength::vtk::write_worst_vtk;
use aggfab::dem_bridge::strength::{Material, Particle, ParticleStrength, StrengthModel};
use aggfab::dem_bridge::verdict::{StrengthProfile, study_strength};
use aggfab::geometry::{self, Resolution, ShapeKind, Vec3};
use aggfab::{Error, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;

#[derive(Args)]
#[command(
    after_help = "LOADS.json is a list of contact forces on the particle, in the frame `aggfab shape` builds \
it in (mm, N): [{\"point_mm\": [x, y, z], \"force_n\": [fx, fy, fz]}, ...] (optional \"wall\": true for a steel \
wall contact, for the Hertz check). A particle at rest is in equilibrium: a load set whose residual exceeds 5 % of \
the applied forces is refused unless --inertia-relief balances it by the particle's inertia (the residual removed is \
reported either way).\n\
fast: a frame of Timoshenko beams along the capsule axes (and the diametral-compression estimate for compact \
bodies); paper: linear elasticity on a tetrahedral mesh (quadratic elements). docs/strength.md.\n\
Examples:\n  aggfab strength --shape tetrapod --ar 4.5 --volume 733 --loads loads.json --json\n  \
aggfab strength --shape star --ar 3 --dp 5 --loads loads.json --fidelity paper --vtk star.vtk"
)]
pub struct StrengthArgs {
    /// sphere, tetrapod, dolos, tetrahedron, star, cross or custom
    #[arg(long, value_parser = super::parse_arg::<ShapeKind>)]
    pub shape: ShapeKind,
    #[command(flatten)]
    pub body: super::shape_args::ShapeFlags,
    /// JSON list of {"point_mm": [x, y, z], "force_n": [fx, fy, fz]} in the shape's frame
    #[arg(long, value_name = "LOADS.json")]
    pub loads: PathBuf,
    /// fast (frame model) | paper (FE)
    #[arg(long, default_value = "fast", value_parser = super::parse_arg::<StrengthModel>)]
    pub fidelity: StrengthModel,
    /// Material profile with a [strength] section (default: the study feedstock)
    #[arg(long)]
    pub material: Option<PathBuf>,
    /// The part was debound in a powder bed (σ0 × the profile's powder_bed_factor)
    #[arg(long = "powder-bed")]
    pub powder_bed: bool,
    /// Balance an unbalanced load set by the particle's inertia (d'Alembert) instead of refusing it
    #[arg(long = "inertia-relief")]
    pub inertia_relief: bool,
    /// paper: FE grid cell in capsule diameters (default 1/6 ≈ 0.1667)
    #[arg(long = "fe-cell-dp", value_name = "FRACTION")]
    pub fe_cell_dp: Option<f64>,
    /// paper: linear instead of quadratic tetrahedra (to measure the difference)
    #[arg(long = "fe-linear")]
    pub fe_linear: bool,
    /// Write the stress field as legacy VTK (m, like bodies.vtk)
    #[arg(long, value_name = "FILE.vtk")]
    pub vtk: Option<PathBuf>,
    /// Print the result as JSON on stdout
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Report<'a> {
    shape: &'static str,
    #[serde(flatten)]
    result: &'a ParticleStrength,
    material: &'a Material,
    volume_mm3: f64,
    centre_of_mass_mm: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    vtk: Option<String>,
}

pub fn run(args: StrengthArgs) -> Result<()> {
    let profile: StrengthProfile = match &args.material {
        Some(p) => StrengthProfile::from_file(p)?,
        None => study_strength(),
    };
    let material = profile.material(args.powder_bed)?;
    let custom = args.body.custom()?;
    let shape = geometry::resolve(
        args.shape,
        &args.body.request(),
        custom,
        Resolution::Standard,
    )?;
    let loads = read_loads(&args.loads)?;
    let particle = Particle::measure(shape.capsules.clone(), Resolution::Standard);
    let origin = args.loads.display().to_string();
    check_loads(
        &loads,
        &particle.centre_mm,
        particle.bounding_radius_mm(),
        &origin,
        args.inertia_relief,
    )?;
    let mut fe: FeOptions = DEFAULT_FE;
    if let Some(c) = args.fe_cell_dp {
        if !(c > 0.0 && c <= 0.5) {
            return Err(Error::input(
                "--fe-cell-dp",
                format!("{c} is outside (0, 0.5]"),
                "give a cell of a few per diameter, e.g. 0.1667",
            ));
        }
        fe.cell_dp = c;
    }
    if args.fe_linear {
        fe.order = Order::Linear;
    }
    let body = BodyLoads {
        body: 0,
        particle,
        loads,
        centre_m: Vec3::zeros(),
    };
    let bodies = [body];
    let strength = analyse_bodies(&bodies, &material, args.fidelity, 1, &fe)?;
    let result = strength.bodies[0]
        .as_ref()
        .map(|b| b.best().clone())
        .ok_or_else(|| Error::Internal("a loaded particle without a result".into()))?;
    let mut vtk = None;
    if let Some(p) = &args.vtk {
        let inputs = [args.loads.as_path()];
        aggfab::output::refuse_input_overwrite(p, &inputs)?;
        write_worst_vtk(p, &[0], &bodies, &strength, &material, &fe)?;
        vtk = Some(p.display().to_string());
    }
    let b = &bodies[0].particle;
    let report = Report {
        shape: shape.kind.name(),
        result: &result,
        material: &material,
        volume_mm3: b.volume_mm3,
        centre_of_mass_mm: [b.centre_mm.x, b.centre_mm.y, b.centre_mm.z],
        vtk,
    };
    if args.json {
        return super::print_json(&report);
    }
    let r = &result;
    outln!(
        "{} ({} model): peak tensile stress {:.3} MPa at [{:.3}, {:.3}, {:.3}] mm ({}, capsule {}, {:.0} % along its axis)",
        report.shape,
        r.model,
        r.peak_tensile_stress_mpa,
        r.peak_location_mm[0],
        r.peak_location_mm[1],
        r.peak_location_mm[2],
        r.peak_region,
        r.peak_capsule,
        100.0 * r.peak_axis_fraction
    );
    outln!(
        "  Weibull     P_f {:.4e} (m {}, σ0 {:.1} MPa at V0 {:.2} mm³; V_eff {:.4e} mm³)",
        r.failure_probability,
        material.weibull_modulus,
        material.sigma0_mpa,
        material.v0_mm3,
        r.effective_volume_mm3
    );
    outln!(
        "  residual    [{:.4e}, {:.4e}, {:.4e}] N removed by inertia relief ({:.2} % of the applied forces)",
        r.residual_force_n[0],
        r.residual_force_n[1],
        r.residual_force_n[2],
        100.0 * r.imbalance
    );
    if let Some(h) = &r.hertz {
        outln!(
            "  contact     Hertz pressure {:.0} MPa, ring tension {:.0} MPa at the edge of a {:.3} mm contact (local; not in P_f)",
            h.max_contact_pressure_mpa,
            h.max_ring_tensile_stress_mpa,
            h.contact_radius_mm
        );
    }
    if let Some(v) = &report.vtk {
        outln!("  wrote       {v}");
    }
    Ok(())
}
