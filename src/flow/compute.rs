//! The whole flow job on one section: voxels, porosity against the capsules, the two
//! tortuosities, the lattice Boltzmann permeability and everything derived from it.

use super::bed::{Bed, CapsuleGrid};
use super::correlations::{
    DARCY_M2, WATER_DENSITY_KG_M3, WATER_VISCOSITY_M2_S, carman_kozeny_m2, tortuosity_correlation,
};
use super::geodesic::{Geodesic, shortest_path};
use super::lbm::{
    Collision, Drive, LatticeFigures, LbmRun, LbmSettings, Precision, Sample, measure, solve,
};
use super::presets::FlowPreset;
use super::section::{SectionRequest, resolve};
use super::tortuosity::{PathSettings, PathTortuosity, path_tortuosity};
use super::voxels::{FLUID, Voxels, voxelise};
use crate::dem::Fidelity;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Largest relative density variation the driving may cause across the lattice: the
/// compressibility error on k is of this order (0.1 %).
pub const DENSITY_SPAN: f64 = 1e-3;

/// TRT relaxation time τ⁺ of the body-force drive when no `--tau` is given. With Λ fixed, k
/// does not depend on τ⁺ (tests/it/flow_lbm.rs; docs/flow.md, "Relaxation time"), so τ⁺ is
/// chosen for speed alone. A periodic body-force lattice has no pressure field to build, only
/// its pores' flow to settle (~w²/ν), so it wants a large viscosity; τ⁺ 1 is the measured
/// compromise of the sweeps in docs/flow.md.
pub const TAU_TRT_DEFAULT: f64 = 1.0;

/// Bounds of the automatic τ⁺ of the open-face drives ([`auto_tau_plus`]). Below 0.55 the odd
/// rate of TRT at Λ = 3/16 passes τ⁻ 4.25 and the slow settling of the pores dominates
/// (docs/flow.md: 3420 iterations at τ⁺ 0.55 on the 30 mm sphere cube against 1026 at 0.7);
/// above 1 the pressure settles ever slower and nothing is gained for the pores.
pub const TAU_AUTO_RANGE: (f64, f64) = (0.55, 1.0);

/// Width of the widest free space of a lattice, cells, for [`auto_tau_plus`]: the buffers, one
/// smallest capsule diameter (the gaps between grains of a dense bed are of that size), or the
/// bed's hydraulic pore diameter `(2/3) d_eq ε/(1 − ε)` (Kozeny; `d_eq` the volume-equivalent
/// diameter), whichever is widest. The last one rules in loose beds: the default scene's
/// tetrahedra (ε 0.77, 3 mm rods) have pores of ~26 mm between rods 5 cells thick.
pub fn widest_space_cells(
    dp_cells: f64,
    buffer_cells: usize,
    d_eq_cells: f64,
    porosity: f64,
) -> f64 {
    let pore = 2.0 / 3.0 * d_eq_cells * porosity / (1.0 - porosity).max(1e-6);
    dp_cells.max(buffer_cells as f64).max(pore)
}

/// The TRT τ⁺ that settles a pressure- or velocity-driven lattice in the fewest iterations
/// (no `--tau`). Two slow processes set the iteration count, and the viscosity ν trades one
/// against the other:
/// - a compressible lattice evens out its pressure by diffusion through the bed at
///   `D = c_s² k / (ν ε)` (Darcy plus continuity), so a lattice `length_cells` long settles in
///   `~L² ν ε / (π² c_s² k)` iterations: faster at a small ν;
/// - the flow in the widest free space (the buffers and the pores between grains, about
///   `width_cells` across: [`widest_space_cells`]) settles in `~w² / (π² ν)`: faster at a
///   large ν.
///
/// Their sum is least where they are equal: `ν* = w √(c_s² k / ε) / L`, τ⁺ = ½ + 3ν*, clamped
/// to [`TAU_AUTO_RANGE`]. k is the Carman–Kozeny prediction (lattice units), known before the
/// run; its error enters as a square root. Measured (docs/flow.md, "Relaxation time"):
/// on a 120 mm sphere section at 1 mm, τ⁺ 1 took 5976 iterations, 0.7 2739, 0.6 1743 and 0.55
/// 996 (this rule: 0.58); on the 30 mm sphere cube at 0.8 mm the sweep's best was 0.7 (1026
/// against 1482 at τ⁺ 1; this rule: 0.73, 1026 iterations); on the default scene's loose tetrahedra (30 mm box
/// at 0.6 mm, ε 0.77) τ⁺ 1 took 600 iterations and 0.76 took 1000 before the hydraulic pore
/// diameter entered w (now: 1, the clamp); on the 16 mm tetrapod box (ε 0.61) τ⁺ 1 took 528
/// and 0.71 took 726 (now: 1, 528 iterations). The former automatic choice used a mean pore's
/// radius `√(8k/ε)` for w and gave τ⁺ 0.537 on the cube (4560 iterations): the slowest flow is
/// that of the widest space, not of the mean pore.
pub fn auto_tau_plus(length_cells: f64, width_cells: f64, k_lattice: f64, porosity: f64) -> f64 {
    let (lo, hi) = TAU_AUTO_RANGE;
    let nu = width_cells * (super::lbm::lattice::CS2 * k_lattice / porosity).sqrt()
        / length_cells.max(1.0);
    let tau = 0.5 + 3.0 * nu;
    if tau.is_finite() {
        tau.clamp(lo, hi)
    } else {
        TAU_TRT_DEFAULT
    }
}

/// Default BGK relaxation time: Palabos's permeability tutorial's ω = 1.
pub const TAU_BGK_DEFAULT: f64 = 1.0;

/// How the flow is driven (`--drive`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DriveKind {
    /// Pressure difference between the open inlet and outlet faces (Palabos's tutorial).
    Pressure,
    /// The study's set-up: Poiseuille velocity inlet, outlet at ambient pressure.
    Study,
    /// Body force, periodic along z (the outlet buffer joins the inlet buffer).
    Force,
}

impl DriveKind {
    pub fn name(self) -> &'static str {
        match self {
            DriveKind::Pressure => "pressure",
            DriveKind::Study => "study",
            DriveKind::Force => "force",
        }
    }
}

impl std::str::FromStr for DriveKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<DriveKind> {
        match s {
            "pressure" => Ok(DriveKind::Pressure),
            "study" => Ok(DriveKind::Study),
            "force" => Ok(DriveKind::Force),
            _ => Err(Error::input(
                "--drive",
                format!("unknown drive '{s}'"),
                "use pressure, study or force",
            )),
        }
    }
}

/// `--collision`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CollisionKind {
    Trt,
    Bgk,
}

impl std::str::FromStr for CollisionKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<CollisionKind> {
        match s {
            "trt" => Ok(CollisionKind::Trt),
            "bgk" => Ok(CollisionKind::Bgk),
            _ => Err(Error::input(
                "--collision",
                format!("unknown collision operator '{s}'"),
                "use trt or bgk",
            )),
        }
    }
}

/// The solver's knobs; `None` takes the default or the preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverRequest {
    pub collision: CollisionKind,
    pub tau: Option<f64>,
    pub precision: Precision,
    pub tolerance: Option<f64>,
    pub max_iterations: Option<u64>,
    pub drive: DriveKind,
}

impl Default for SolverRequest {
    fn default() -> Self {
        SolverRequest {
            collision: CollisionKind::Trt,
            tau: None,
            precision: Precision::F64,
            tolerance: None,
            max_iterations: None,
            drive: DriveKind::Pressure,
        }
    }
}

/// A flow job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlowRequest {
    pub section: SectionRequest,
    /// Cell size, mm (None: from the fidelity preset).
    pub dx_mm: Option<f64>,
    pub fidelity: Fidelity,
    /// Free fluid before and after the sample, mm (None: one smallest capsule diameter, at
    /// least two cells; the study's 15 mm for the study drive).
    pub buffer_mm: Option<f64>,
    pub tortuosity_only: bool,
    pub paths: PathSettings,
    pub solver: SolverRequest,
    /// Superficial velocity at which pressure drops and Reynolds numbers are quoted, m/s.
    pub velocity_m_s: f64,
}

impl Default for FlowRequest {
    fn default() -> Self {
        FlowRequest {
            section: SectionRequest::Default,
            dx_mm: None,
            fidelity: Fidelity::Standard,
            buffer_mm: None,
            tortuosity_only: false,
            paths: PathSettings::default(),
            solver: SolverRequest::default(),
            velocity_m_s: super::correlations::STUDY_VELOCITY_M_S,
        }
    }
}

/// The section as computed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SectionInfo {
    pub description: String,
    pub z_mm: [f64; 2],
    pub box_xy_mm: Option<[f64; 4]>,
    pub height_mm: f64,
    pub area_mm2: f64,
    pub note: Option<String>,
}

/// The grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridInfo {
    pub dims: [usize; 3],
    pub dx_mm: f64,
    pub cells_per_dp: f64,
    pub buffer_cells: usize,
    pub open_cells_per_plane: usize,
    pub sample_cells: usize,
    /// Fluid cells no D3Q19 path joins to the inlet or outlet (left out of the solver).
    pub isolated_fluid_cells: usize,
    /// Porosity of the voxels minus that of the capsules (the voxelisation's error).
    pub porosity_error: f64,
}

/// Permeability and the flow figures (SI at the operating point, and the run's own).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlowFigures {
    pub permeability_m2: f64,
    pub permeability_darcy: f64,
    /// Superficial velocity of the operating point, m/s, and the interstitial `q/ε`.
    pub superficial_velocity_m_s: f64,
    pub interstitial_velocity_m_s: f64,
    /// Pressure drop over the section's height at the operating point (Darcy), Pa, and Pa/m.
    pub pressure_drop_pa: f64,
    pub pressure_gradient_pa_m: f64,
    /// Reynolds numbers of the operating point: on the volume-equivalent diameter, and on the
    /// section's width (the study's Re ≈ 5 on the cylinder).
    pub reynolds_particle: f64,
    pub reynolds_width: f64,
    /// The lattice run's own particle Reynolds number (creeping flow: ≪ 1).
    pub reynolds_lattice: f64,
    pub lattice: LatticeFigures,
    pub run: RunInfo,
}

/// How the lattice ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub solver: String,
    pub collision: Collision,
    pub magic: f64,
    pub viscosity_lattice: f64,
    pub precision: Precision,
    pub drive: DriveKind,
    pub tolerance: f64,
    pub residual: f64,
    pub iterations: u64,
    pub loop_s: f64,
    /// Million fluid-node updates per second.
    pub mlups: f64,
    /// Million cell updates per second counting every cell of the lattice, solid included
    /// (how Palabos counts): the same-denominator figure for comparing solvers.
    pub mlups_all_cells: f64,
    pub threads: usize,
    pub memory_mb: f64,
    /// (iteration, total z-momentum) at each convergence check: how the flux settled (empty
    /// for a Palabos result).
    #[serde(default)]
    pub flux_history: Vec<(u64, f64)>,
}

/// Everything `aggfab flow` reports (`--json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlowResult {
    pub porosity: f64,
    pub porosity_reference: f64,
    pub tortuosity_geometric: f64,
    pub tortuosity_hydraulic: Option<f64>,
    pub tortuosity_shortest: f64,
    pub tortuosity_correlation: f64,
    pub permeability_m2: Option<f64>,
    pub permeability_darcy: Option<f64>,
    pub permeability_carman_kozeny_m2: f64,
    /// LBM k over Carman–Kozeny.
    pub carman_kozeny_ratio: Option<f64>,
    pub dx_mm: f64,
    pub fluid_nodes: usize,
    pub iterations: Option<u64>,
    pub mlups: Option<f64>,
    pub wall_s: f64,
    pub sphericity: f64,
    pub equivalent_diameter_mm: f64,
    pub fidelity: Fidelity,
    pub section: SectionInfo,
    pub grid: GridInfo,
    pub paths: PathTortuosity,
    pub geodesic: Geodesic,
    pub flow: Option<FlowFigures>,
    /// Files written with `--out`.
    pub files: Vec<String>,
}

/// A result with the fields behind it (for pictures and VTK).
pub struct FlowOutcome {
    pub result: FlowResult,
    pub voxels: Voxels,
    pub run: Option<LbmRun>,
}

/// The voxels and every geometric figure, before any flow: what a Palabos deck carries.
pub struct Prepared {
    pub voxels: Voxels,
    /// Fluid cells connected to the faces.
    pub connected: Vec<bool>,
    pub result: FlowResult,
    pub sample: Sample,
    pub settings: LbmSettings,
}

/// Voxelises, checks and measures the geometry of the section (everything but the flow).
pub fn prepare(bed: &Bed, req: &FlowRequest) -> Result<Prepared> {
    let t0 = Instant::now();
    let preset = FlowPreset::of(req.fidelity);
    let (section, note) = resolve(&req.section, bed)?;
    let (dx_m, dx_flag) = match req.dx_mm {
        Some(d) => (d * 1e-3, "--dx-mm"),
        None => (bed.dp_min_m / preset.cells_per_dp, "--fidelity"),
    };
    crate::error::require_positive(dx_flag, dx_m * 1e3, "mm")?;
    let buffer_m = match (req.buffer_mm, req.solver.drive) {
        (Some(b), _) => b * 1e-3,
        (None, DriveKind::Study) => 15e-3,
        (None, _) => bed.dp_min_m.max(2.0 * dx_m),
    };
    let voxels = voxelise(bed, &section, dx_m, buffer_m, dx_flag)?;
    let (open, fluid) = voxels.sample_counts();
    if fluid == 0 {
        return Err(Error::input(
            "flow section",
            format!(
                "{} is fully solid at {:.3} mm cells: no pore space to flow through",
                voxels.section.describe(),
                dx_m * 1e3
            ),
            "move or enlarge --section-mm/--box-mm, or use smaller cells",
        ));
    }
    if fluid == open {
        return Err(Error::input(
            "flow section",
            format!(
                "{} holds no aggregate: it is empty fluid",
                voxels.section.describe()
            ),
            "choose heights inside the packed bed (--section-mm) or a box that cuts aggregates (--box-mm)",
        ));
    }
    let porosity = voxels.porosity();
    let porosity_reference = super::reference::porosity(bed, &voxels.section);
    let grid = CapsuleGrid::new(&bed.capsules);
    let paths = path_tortuosity(bed, &grid, &voxels.section, &req.paths)?;
    let geodesic = shortest_path(&voxels).ok_or_else(|| {
        Error::input(
            "flow section",
            format!("no pore path through the fluid cells joins the bottom of {} to its top: it is closed to flow", voxels.section.describe()),
            "choose another section, or smaller cells that resolve the throats",
        )
    })?;
    let (connected, isolated) = voxels.connected_fluid();
    let (d_eq, psi) = bed.equivalent_diameter_and_sphericity();
    let k_ck = carman_kozeny_m2(psi, d_eq, porosity);
    // Drive magnitudes: the density may vary by DENSITY_SPAN across the lattice.
    let nz = voxels.dims[2] as f64;
    let dp = DENSITY_SPAN * super::lbm::lattice::CS2;
    let tau_trt = match req.solver.drive {
        DriveKind::Force => TAU_TRT_DEFAULT,
        DriveKind::Pressure | DriveKind::Study => auto_tau_plus(
            nz,
            widest_space_cells(
                bed.dp_min_m / dx_m,
                voxels.buffer_cells,
                d_eq / dx_m,
                porosity,
            ),
            k_ck / (dx_m * dx_m),
            porosity,
        ),
    };
    let collision = match req.solver.collision {
        CollisionKind::Trt => Collision::trt(req.solver.tau.unwrap_or(tau_trt)),
        CollisionKind::Bgk => Collision::Bgk {
            tau: req.solver.tau.unwrap_or(TAU_BGK_DEFAULT),
        },
    };
    collision.rates()?;
    let nu = collision.viscosity();
    let drive = match req.solver.drive {
        DriveKind::Pressure => Drive::Pressure { dp },
        DriveKind::Force => Drive::Force { g: dp / nz },
        DriveKind::Study => {
            let k_lat = k_ck / (dx_m * dx_m);
            let u_mean = k_lat * dp / nz / nu * porosity;
            Drive::Velocity {
                u_mean,
                profile: inlet_profile(&voxels),
                dp_guess: dp,
            }
        }
    };
    let settings = LbmSettings {
        collision,
        precision: req.solver.precision,
        tolerance: req.solver.tolerance.unwrap_or(preset.tolerance),
        max_iterations: req.solver.max_iterations.unwrap_or(preset.max_iterations),
        check_every: None,
        start_drop: Some(start_drop(&voxels, bed.dp_min_m / dx_m)),
        drive,
    };
    let sample = Sample {
        z_start: voxels.sample_z[0],
        z_end: voxels.sample_z[1],
        open_cells: voxels.open_cells as f64,
    };
    let fluid_nodes = connected.iter().filter(|c| **c).count();
    let s = &voxels.section;
    let result = FlowResult {
        porosity,
        porosity_reference,
        tortuosity_geometric: paths.mean,
        tortuosity_hydraulic: None,
        tortuosity_shortest: geodesic.tortuosity_shortest,
        tortuosity_correlation: tortuosity_correlation(porosity),
        permeability_m2: None,
        permeability_darcy: None,
        permeability_carman_kozeny_m2: k_ck,
        carman_kozeny_ratio: None,
        dx_mm: dx_m * 1e3,
        fluid_nodes,
        iterations: None,
        mlups: None,
        wall_s: t0.elapsed().as_secs_f64(),
        sphericity: psi,
        equivalent_diameter_mm: d_eq * 1e3,
        fidelity: req.fidelity,
        section: SectionInfo {
            description: s.describe(),
            z_mm: [s.z_lo_m * 1e3, s.z_hi_m * 1e3],
            box_xy_mm: s.box_xy_m.map(|b| b.map(|v| v * 1e3)),
            height_mm: s.height_m() * 1e3,
            area_mm2: s.area_m2() * 1e6,
            note,
        },
        grid: GridInfo {
            dims: voxels.dims,
            dx_mm: dx_m * 1e3,
            cells_per_dp: bed.dp_min_m / dx_m,
            buffer_cells: voxels.buffer_cells,
            open_cells_per_plane: voxels.open_cells,
            sample_cells: open,
            isolated_fluid_cells: isolated,
            porosity_error: porosity - porosity_reference,
        },
        paths,
        geodesic,
        flow: None,
        files: Vec::new(),
    };
    Ok(Prepared {
        voxels,
        connected,
        result,
        sample,
        settings,
    })
}

/// The starting pressure drop's share of each plane: none in the free-fluid buffers, and in
/// the sample each plane's Carman–Kozeny resistance per unit length, `(1 − ε)²/ε³`, from its
/// porosity averaged over one grain (`grain_cells` planes: a single plane's porosity swings
/// with the grains it cuts, and the flow evens out over a grain). Planes in series: the
/// steady Darcy pressure falls across each by its share of the total resistance, so the
/// lattice starts near its steady profile where the bed is looser or denser along z, and the
/// slow pressure diffusion has less to do (docs/flow.md, "Relaxation time").
fn start_drop(v: &Voxels, grain_cells: f64) -> Vec<f64> {
    let eps = v.plane_porosities();
    let [z0, z1] = v.sample_z;
    let half = (grain_cells / 2.0).round() as usize;
    (0..v.dims[2])
        .map(|z| {
            if !(z0..z1).contains(&z) {
                return 0.0;
            }
            let (a, b) = (z.saturating_sub(half).max(z0), (z + half + 1).min(z1));
            let e = (eps[a..b].iter().sum::<f64>() / (b - a) as f64).clamp(0.02, 0.999);
            (1.0 - e).powi(2) / e.powi(3)
        })
        .collect()
}

/// Inlet profile of the study drive: Poiseuille in the cylinder, `u ∝ 1 − r²/R²`, or the
/// product of two parabolas in a box; normalised to mean 1 over the inlet's open cells.
fn inlet_profile(v: &Voxels) -> Vec<f64> {
    let [nx, ny, _] = v.dims;
    let s = &v.section;
    let mut p = vec![0.0; nx * ny];
    for y in 0..ny {
        for x in 0..nx {
            if v.state[y * nx + x] != FLUID {
                continue;
            }
            let c = v.centre(x, y, 0);
            p[y * nx + x] = match s.box_xy_m {
                None => (1.0 - (c[0] * c[0] + c[1] * c[1]) / (s.radius_m * s.radius_m)).max(0.0),
                Some([x0, x1, y0, y1]) => {
                    let a = (2.0 * (c[0] - x0) / (x1 - x0) - 1.0).powi(2);
                    let b = (2.0 * (c[1] - y0) / (y1 - y0) - 1.0).powi(2);
                    ((1.0 - a) * (1.0 - b)).max(0.0)
                }
            };
        }
    }
    let mean = p.iter().sum::<f64>() / v.open_cells as f64;
    p.iter().map(|q| q / mean).collect()
}

/// Figures at the operating point from a lattice permeability (shared with the Palabos reader).
pub fn flow_figures(
    prep: &FlowResult,
    lattice: LatticeFigures,
    run: RunInfo,
    velocity_m_s: f64,
) -> FlowFigures {
    let dx = prep.dx_mm * 1e-3;
    let k = lattice.k_lattice * dx * dx;
    let mu = WATER_DENSITY_KG_M3 * WATER_VISCOSITY_M2_S;
    let h = prep.section.height_mm * 1e-3;
    let width = match prep.section.box_xy_mm {
        None => 2.0 * (prep.section.area_mm2 / std::f64::consts::PI).sqrt() * 1e-3,
        Some([x0, x1, y0, y1]) => (x1 - x0).min(y1 - y0) * 1e-3,
    };
    let d_eq = prep.equivalent_diameter_mm * 1e-3;
    let reynolds_lattice = lattice.superficial * (d_eq / dx) / run.viscosity_lattice;
    FlowFigures {
        permeability_m2: k,
        permeability_darcy: k / DARCY_M2,
        superficial_velocity_m_s: velocity_m_s,
        interstitial_velocity_m_s: velocity_m_s / prep.porosity,
        pressure_drop_pa: mu * velocity_m_s * h / k,
        pressure_gradient_pa_m: mu * velocity_m_s / k,
        reynolds_particle: velocity_m_s * d_eq / WATER_VISCOSITY_M2_S,
        reynolds_width: velocity_m_s * width / WATER_VISCOSITY_M2_S,
        reynolds_lattice,
        lattice,
        run,
    }
}

/// Fills the flow figures of a result.
pub fn with_flow(mut r: FlowResult, f: FlowFigures) -> FlowResult {
    r.permeability_m2 = Some(f.permeability_m2);
    r.permeability_darcy = Some(f.permeability_darcy);
    r.carman_kozeny_ratio = Some(f.permeability_m2 / r.permeability_carman_kozeny_m2);
    r.tortuosity_hydraulic = Some(f.lattice.tortuosity_hydraulic);
    r.iterations = Some(f.run.iterations);
    r.mlups = Some(f.run.mlups);
    r.flow = Some(f);
    r
}

/// Runs a flow job on `bed` in a pool of `threads` workers (None: all cores).
pub fn run(
    bed: &Bed,
    req: &FlowRequest,
    threads: Option<usize>,
    progress: Option<&mut super::lbm::solver::Progress<'_>>,
) -> Result<FlowOutcome> {
    crate::dem::scene::in_pool(threads, move |_| run_here(bed, req, progress))?
}

fn run_here(
    bed: &Bed,
    req: &FlowRequest,
    progress: Option<&mut super::lbm::solver::Progress<'_>>,
) -> Result<FlowOutcome> {
    let t0 = Instant::now();
    let prep = prepare(bed, req)?;
    if req.tortuosity_only {
        let mut result = prep.result;
        result.wall_s = t0.elapsed().as_secs_f64();
        return Ok(FlowOutcome {
            result,
            voxels: prep.voxels,
            run: None,
        });
    }
    let Prepared {
        voxels,
        connected,
        result,
        sample,
        settings,
    } = prep;
    let lattice = voxels.lattice(connected, matches!(settings.drive, Drive::Force { .. }));
    let run = solve(&lattice, &settings, progress)?;
    let figures = measure(&run, &sample);
    let info = RunInfo {
        solver: "aggfab".into(),
        collision: settings.collision,
        magic: settings.collision.magic(),
        viscosity_lattice: run.viscosity,
        precision: settings.precision,
        drive: req.solver.drive,
        tolerance: settings.tolerance,
        residual: run.residual,
        iterations: run.iterations,
        loop_s: run.loop_s,
        mlups: run.mlups,
        mlups_all_cells: voxels.state.len() as f64 * run.iterations as f64
            / run.loop_s.max(1e-12)
            / 1e6,
        threads: run.threads,
        memory_mb: (run.nodes.n * super::lbm::Nodes::bytes_per_node(settings.precision.bytes()))
            as f64
            / 1e6,
        flux_history: run.flux_history.clone(),
    };
    let flow = flow_figures(&result, figures, info, req.velocity_m_s);
    let mut result = with_flow(result, flow);
    result.wall_s = t0.elapsed().as_secs_f64();
    Ok(FlowOutcome {
        result,
        voxels,
        run: Some(run),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rule's values on the two cases of its doc comment (within 0.01 of what is quoted
    /// there), its clamps, and its direction: a longer lattice wants a smaller viscosity.
    #[test]
    fn automatic_tau_follows_the_two_settling_times() {
        // 120 mm sphere section at 1 mm: 144 cells, 11.2-cell grains, CK k 1.37e-7 m², ε 0.4.
        let long = auto_tau_plus(144.0, 11.2, 0.137, 0.4);
        assert!((long - 0.58).abs() < 0.01, "{long}");
        // 30 mm sphere cube at 0.8 mm: 66 cells, 14-cell grains, CK k 8.65e-8 m² (the run's),
        // ε 0.352; the run chose 0.728.
        let cube = auto_tau_plus(66.0, 14.0, 8.65e-8 / 0.8e-3f64.powi(2), 0.352);
        assert!((cube - 0.73).abs() < 0.01, "{cube}");
        assert!(auto_tau_plus(1000.0, 11.2, 0.137, 0.4) < long);
        assert_eq!(auto_tau_plus(1e6, 1.0, 0.1, 0.4), TAU_AUTO_RANGE.0);
        assert_eq!(auto_tau_plus(10.0, 50.0, 10.0, 0.4), TAU_AUTO_RANGE.1);
        assert_eq!(auto_tau_plus(10.0, 5.0, f64::NAN, 0.4), TAU_TRT_DEFAULT);
    }

    /// Dense spheres: the grain (11.2 cells) is wider than the Kozeny pore (5 cells); loose
    /// tetrahedra (d_eq 19.5 cells, ε 0.77): the pore, 43 cells.
    #[test]
    fn widest_space_is_the_grain_in_dense_beds_and_the_pore_in_loose_ones() {
        assert_eq!(widest_space_cells(11.2, 11, 11.2, 0.4), 11.2);
        assert_eq!(widest_space_cells(4.0, 11, 11.2, 0.4), 11.0);
        let loose = widest_space_cells(5.0, 5, 19.5, 0.77);
        assert!((loose - 43.5).abs() < 0.1, "{loose}");
    }
}
