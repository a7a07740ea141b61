//! Palabos side by side and beyond one machine: a deck that runs the very lattice aggfab runs
//! with Palabos under `mpirun -np N`, and the reader that brings its result back.
//!
//! `write_deck` writes into a new directory: `geometry.dat` (the voxels in Palabos's format,
//! Palabos's x along aggfab's z), `params.txt`, `permeability.cpp` (aggfab's own Palabos
//! program: same boundary set-up, same measurement and same convergence test as aggfab's
//! solver), `build.sh`, `run.sh`, `README.txt`, and `manifest.json` (the request, the packing's
//! hash and the geometry's hash, so the result is only ever read against the same geometry).
//! `read_deck` re-voxelises the packing with the manifest's request, checks the geometry
//! hash, and turns Palabos's `out/result.json` into the same report aggfab's solver gives.

use super::bed::Bed;
use super::compute::{
    CollisionKind, DriveKind, FlowRequest, FlowResult, Prepared, RunInfo, flow_figures, prepare,
    with_flow,
};
use super::lbm::lattice::{C, Q};
use super::lbm::solver::default_check_every;
use super::lbm::{Collision, LatticeFigures, Precision, Sample};
use super::picture::Slice;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

const PROGRAM: &str = include_str!("palabos/permeability.cpp");
const BUILD: &str = include_str!("palabos/build.sh");
const RUN: &str = include_str!("palabos/run.sh");

/// Palabos 1.5's `TRTdynamics` fixes the odd rate at ω⁻ = 1.1 (trtDynamics.hh, `sMinus`).
pub const PALABOS_TRT_OMEGA_MINUS: f64 = 1.1;

/// What a deck records about itself.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub aggfab_version: String,
    pub packing: String,
    pub packing_blake3: String,
    pub geometry_blake3: String,
    pub request: FlowRequest,
    /// The geometric figures of the section, as aggfab computed them for the deck.
    pub prepared: FlowResult,
    pub dims_aggfab: [usize; 3],
    pub dims_palabos: [usize; 3],
    pub sample: Sample,
    pub collision_palabos: String,
    pub omega_palabos: f64,
    /// The collision as aggfab would run it on the same lattice.
    pub collision_aggfab: Collision,
    pub dp: f64,
    pub tolerance: f64,
    pub max_iterations: u64,
    pub check_every: u64,
}

/// Hash of the solver's lattice: the connected-fluid mask.
fn geometry_hash(prep: &Prepared) -> String {
    let mut h = blake3::Hasher::new();
    h.update(
        &(prep.voxels.dims.map(|d| d as u64))
            .iter()
            .flat_map(|d| d.to_le_bytes())
            .collect::<Vec<u8>>(),
    );
    h.update(&prep.connected.iter().map(|c| *c as u8).collect::<Vec<u8>>());
    h.update(&prep.voxels.dx_m.to_le_bytes());
    h.finalize().to_hex().to_string()
}

/// Palabos's collision and ω for aggfab's: TRT at the same magic parameter (Palabos fixes ω⁻,
/// so ω⁺ follows from Λ; the steady state depends on Λ only), BGK at the same τ.
fn palabos_collision(c: &Collision) -> (String, f64) {
    match *c {
        Collision::Trt { magic, .. } => {
            let tau_plus = 0.5 + magic / (1.0 / PALABOS_TRT_OMEGA_MINUS - 0.5);
            ("trt".into(), 1.0 / tau_plus)
        }
        Collision::Bgk { tau } => ("bgk".into(), 1.0 / tau),
    }
}

/// Writes a Palabos deck for `req` on `bed` into the new directory `dir`.
pub fn write_deck(dir: &Path, bed: &Bed, req: &FlowRequest, packing: &Path) -> Result<Manifest> {
    if dir.exists() {
        return Err(Error::input(
            format!("--palabos-deck {}", dir.display()),
            "the directory exists; a deck is never written over an existing one",
            "give a new directory name, or remove the old deck first",
        ));
    }
    if req.solver.drive != DriveKind::Pressure {
        return Err(Error::input(
            "--drive",
            format!(
                "the Palabos deck runs the pressure drive, not '{}'",
                req.solver.drive.name()
            ),
            "drop --drive (pressure is the default) for a deck",
        ));
    }
    if req.solver.precision != Precision::F64 {
        return Err(Error::input(
            "--precision",
            "the Palabos deck runs in double precision",
            "drop --precision f32 for a deck",
        ));
    }
    let prep = prepare(bed, req)?;
    let packing_blake3 = super::super::pipeline::cache::hash_file(packing)?;
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(Error::input(
            format!("--palabos-deck {}", dir.display()),
            format!("the parent directory {} does not exist", parent.display()),
            "create it first or choose another path",
        ));
    }
    std::fs::create_dir(dir).map_err(|e| Error::io(dir, "create the deck directory", e))?;
    let v = &prep.voxels;
    let [nx, ny, nz] = v.dims;
    let (collision_palabos, omega) = palabos_collision(&prep.settings.collision);
    let check_every = default_check_every(nz);
    // geometry.dat: Palabos x = aggfab z (slowest), Palabos y = aggfab x, Palabos z = aggfab y
    // (fastest). Fluid the solver would not run (isolated pockets) is solid, as in aggfab.
    let fluid = |x: usize, y: usize, z: usize| prep.connected[v.index(x, y, z)];
    crate::output::write_atomic(&dir.join("geometry.dat"), &[packing], |w| {
        let mut line = Vec::with_capacity(2 * ny + 1);
        for z in 0..nz {
            for x in 0..nx {
                line.clear();
                for y in 0..ny {
                    let code = if fluid(x, y, z) {
                        b'0'
                    } else {
                        let touches = C.iter().take(Q).skip(1).any(|d| {
                            let (a, b, c) = (
                                x as i64 + d[0] as i64,
                                y as i64 + d[1] as i64,
                                z as i64 + d[2] as i64,
                            );
                            a >= 0
                                && b >= 0
                                && c >= 0
                                && (a as usize) < nx
                                && (b as usize) < ny
                                && (c as usize) < nz
                                && fluid(a as usize, b as usize, c as usize)
                        });
                        if touches { b'1' } else { b'2' }
                    };
                    line.push(code);
                    line.push(b' ');
                }
                line.push(b'\n');
                w.write_all(&line)?;
            }
        }
        Ok(())
    })?;
    let dp = match prep.settings.drive {
        super::lbm::Drive::Pressure { dp } => dp,
        _ => unreachable!("the deck runs the pressure drive (checked above)"),
    };
    let params = format!(
        "# aggfab flow deck: {}\ngeometry geometry.dat\nout_dir out\nnx {nz}\nny {nx}\nnz {ny}\ncollision {collision_palabos}\nomega {omega:.17}\ndp {dp:.17e}\ntolerance {:e}\nmax_iterations {}\ncheck_every {check_every}\nsample_start {}\nsample_end {}\nopen_cells {}\n",
        v.section.describe(),
        prep.settings.tolerance,
        prep.settings.max_iterations,
        prep.sample.z_start,
        prep.sample.z_end,
        prep.sample.open_cells
    );
    crate::output::write_bytes_atomic(&dir.join("params.txt"), &[packing], params.as_bytes())?;
    crate::output::write_bytes_atomic(
        &dir.join("permeability.cpp"),
        &[packing],
        PROGRAM.as_bytes(),
    )?;
    for (name, text) in [("build.sh", BUILD), ("run.sh", RUN)] {
        let p = dir.join(name);
        crate::output::write_bytes_atomic(&p, &[packing], text.as_bytes())?;
        make_executable(&p)?;
    }
    let readme = format!(
        "aggfab flow deck for {packing}\n\nSection: {sec}; cells {dx:.4} mm; Palabos lattice {nz} x {nx} x {ny} (flow along Palabos x = aggfab z).\n\
Collision: {collision_palabos}, omega {omega:.6} (aggfab runs {agg:?}; TRT at the same magic parameter has the same steady state).\n\n\
  ./build.sh              # installs Palabos 1.5 (libplb-dev) with MPI if missing, builds ./permeability\n\
  NP=4 ./run.sh           # mpirun -np 4 ./permeability params.txt -> out/result.json\n\
  aggfab flow {packing} --from-palabos {deck}   # the same report from Palabos's result\n\n\
geometry.dat: one integer per cell, Palabos x slowest and z fastest; 0 fluid, 1 solid next to fluid (bounce-back), 2 solid interior.\n",
        packing = packing.display(),
        sec = v.section.describe(),
        dx = v.dx_m * 1e3,
        agg = prep.settings.collision,
        deck = dir.display()
    );
    crate::output::write_bytes_atomic(&dir.join("README.txt"), &[packing], readme.as_bytes())?;
    let manifest = Manifest {
        aggfab_version: env!("CARGO_PKG_VERSION").into(),
        packing: packing.display().to_string(),
        packing_blake3,
        geometry_blake3: geometry_hash(&prep),
        request: req.clone(),
        prepared: prep.result.clone(),
        dims_aggfab: v.dims,
        dims_palabos: [nz, nx, ny],
        sample: prep.sample,
        collision_palabos,
        omega_palabos: omega,
        collision_aggfab: prep.settings.collision,
        dp,
        tolerance: prep.settings.tolerance,
        max_iterations: prep.settings.max_iterations,
        check_every,
    };
    let json = serde_json::to_vec_pretty(&manifest)
        .map_err(|e| Error::Internal(format!("encoding the manifest: {e}")))?;
    crate::output::write_bytes_atomic(&dir.join("manifest.json"), &[packing], &json)?;
    Ok(manifest)
}

fn make_executable(p: &Path) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755))
        .map_err(|e| Error::io(p, "make executable", e))
}

/// What Palabos's program writes.
#[derive(Clone, Debug, Deserialize)]
struct PalabosResult {
    solver: String,
    ranks: u32,
    converged: bool,
    iterations: u64,
    residual: f64,
    loop_s: f64,
    cells: u64,
    viscosity: f64,
    k_lattice: f64,
    superficial: f64,
    interstitial: f64,
    mean_speed: f64,
    gradient: f64,
    dp: f64,
    length_cells: f64,
    plane_flux_spread: f64,
    max_speed: f64,
    max_density_deviation: f64,
}

/// Reads a finished deck back: the report from Palabos's result, and its velocity slice.
pub fn read_deck(dir: &Path, bed: &Bed, packing: &Path) -> Result<(FlowResult, Option<Slice>)> {
    let what = |f: &str| format!("--from-palabos {}", dir.join(f).display());
    let read = |f: &str| {
        std::fs::read_to_string(dir.join(f)).map_err(|e| {
            Error::input(
                what(f),
                format!("cannot read it ({e})"),
                "give a deck written by --palabos-deck and run with its run.sh",
            )
        })
    };
    let manifest: Manifest = serde_json::from_str(&read("manifest.json")?).map_err(|e| {
        Error::input(
            what("manifest.json"),
            format!("is not a deck manifest ({e})"),
            "give a deck written by --palabos-deck",
        )
    })?;
    let hash = super::super::pipeline::cache::hash_file(packing)?;
    if hash != manifest.packing_blake3 {
        return Err(Error::input(
            packing.display().to_string(),
            format!(
                "is not the packing the deck was written for ({})",
                manifest.packing
            ),
            "give the same PACKING.json as --palabos-deck was given",
        ));
    }
    let text = read("out/result.json").map_err(|_| {
        Error::input(
            what("out/result.json"),
            "is missing: the deck has not been run",
            format!("run {}/run.sh first", dir.display()),
        )
    })?;
    let r: PalabosResult = serde_json::from_str(&text).map_err(|e| {
        Error::input(
            what("out/result.json"),
            format!("is not a finished result ({e})"),
            "rerun the deck's run.sh",
        )
    })?;
    if !r.converged {
        return Err(Error::numerical(
            "Palabos run",
            format!(
                "did not converge in {} iterations: flux residual {:.3e} is above the tolerance {:.1e}",
                r.iterations, r.residual, manifest.tolerance
            ),
            "raise max_iterations in params.txt (or write the deck with a looser --tolerance) and rerun run.sh",
        ));
    }
    let prep = prepare(bed, &manifest.request)?;
    if geometry_hash(&prep) != manifest.geometry_blake3 {
        return Err(Error::Internal("the re-voxelised geometry differs from the deck's (a different aggfab version wrote the deck?)".into()));
    }
    let fluid_nodes = prep.result.fluid_nodes;
    let collision = match manifest.request.solver.collision {
        CollisionKind::Trt => Collision::Trt {
            tau_plus: 1.0 / manifest.omega_palabos,
            magic: manifest.collision_aggfab.magic(),
        },
        CollisionKind::Bgk => Collision::Bgk {
            tau: 1.0 / manifest.omega_palabos,
        },
    };
    let lattice = LatticeFigures {
        k_lattice: r.k_lattice,
        superficial: r.superficial,
        interstitial: r.interstitial,
        tortuosity_hydraulic: r.mean_speed / r.interstitial,
        gradient: r.gradient,
        dp: r.dp,
        length_cells: r.length_cells,
        plane_flux_spread: r.plane_flux_spread,
        max_speed: r.max_speed,
        max_density_deviation: r.max_density_deviation,
        fluid_nodes_in_sample: prep.voxels.sample_counts().1,
    };
    let info = RunInfo {
        solver: format!("{} ({} MPI ranks)", r.solver, r.ranks),
        collision,
        magic: collision.magic(),
        viscosity_lattice: r.viscosity,
        precision: Precision::F64,
        drive: DriveKind::Pressure,
        tolerance: manifest.tolerance,
        residual: r.residual,
        iterations: r.iterations,
        loop_s: r.loop_s,
        mlups: fluid_nodes as f64 * r.iterations as f64 / r.loop_s.max(1e-12) / 1e6,
        mlups_all_cells: r.cells as f64 * r.iterations as f64 / r.loop_s.max(1e-12) / 1e6,
        threads: r.ranks as usize,
        memory_mb: 0.0,
        flux_history: Vec::new(),
    };
    let flow = flow_figures(&prep.result, lattice, info, manifest.request.velocity_m_s);
    let result = with_flow(prep.result.clone(), flow);
    let slice = read_midplane(dir, &prep, r.superficial);
    Ok((result, slice))
}

/// Palabos's mid-plane speeds (Palabos x slowest = aggfab z, then Palabos y = aggfab x).
fn read_midplane(dir: &Path, prep: &Prepared, superficial: f64) -> Option<Slice> {
    let text = std::fs::read_to_string(dir.join("out/speed_midplane.dat")).ok()?;
    let values: Vec<f64> = text
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let [nx, _, nz] = prep.voxels.dims;
    if values.len() != nx * nz {
        return None;
    }
    Some(Slice::from_grid(&prep.voxels, superficial, |x, z| {
        Some(values[z * nx + x])
    }))
}
