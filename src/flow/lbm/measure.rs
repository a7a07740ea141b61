//! Permeability and the other figures of a converged lattice run, in lattice units.
//!
//! Darcy's law `q = (k/μ)·G` with the superficial velocity `q` (flux over the whole
//! cross-section inside the walls) and the driving pressure gradient `G`:
//! - the flux is the z-momentum summed over each z-plane of the sample, averaged over the
//!   sample's planes, over the plane's open area (cells inside the walls);
//! - `G = F + Δp/L`: the body force plus the drop of the plane-averaged pressure `c_s² ρ̄`
//!   between the plane just before the sample and the plane just after it (`L` cells apart),
//!   so the boundary condition's details at the faces, outside those planes, do not enter.
//!   A lattice periodic in z whose sample is the whole lattice has `G = F`.
//!
//! Then `k = ν ρ̄ q / G` with the lattice viscosity ν (μ = ρ̄ν) — `k_lattice`, in cells².

use super::lattice::CS2;
use super::solver::LbmRun;
use serde::{Deserialize, Serialize};

/// Where the sample sits in the lattice.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Sample planes `z_start..z_end`.
    pub z_start: usize,
    pub z_end: usize,
    /// Cells inside the walls in one z-plane (the area the superficial velocity is over).
    pub open_cells: f64,
}

/// Figures of the flow through the sample, lattice units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeFigures {
    /// Permeability, cells².
    pub k_lattice: f64,
    /// Superficial mass flux `ρ̄ q` (flux / open area).
    pub superficial: f64,
    /// Mean z-velocity over the sample's fluid nodes (the interstitial velocity).
    pub interstitial: f64,
    /// Hydraulic tortuosity `<|u|>/<u_z>` over the sample's fluid nodes.
    pub tortuosity_hydraulic: f64,
    /// Driving pressure gradient G, lattice pressure per cell.
    pub gradient: f64,
    /// Pressure drop between the measuring planes, and their distance in cells.
    pub dp: f64,
    pub length_cells: f64,
    /// Largest relative deviation of a sample plane's flux from the mean (mass conservation;
    /// small at steady state).
    pub plane_flux_spread: f64,
    /// Largest speed |u| of any node (a Mach number ×√3).
    pub max_speed: f64,
    /// Largest relative density deviation |ρ − 1| (compressibility).
    pub max_density_deviation: f64,
    pub fluid_nodes_in_sample: usize,
}

/// Measures a run over `sample`.
pub fn measure(run: &LbmRun, sample: &Sample) -> LatticeFigures {
    let nodes = &run.nodes;
    let nz = nodes.dims[2];
    let plane = |z: usize| nodes.plane_start[z] as usize..nodes.plane_start[z + 1] as usize;
    let plane_flux = |z: usize| plane(z).map(|n| run.j[n][2]).sum::<f64>();
    let plane_rho = |z: usize| {
        let r = plane(z);
        let count = r.len();
        if count == 0 {
            f64::NAN
        } else {
            r.map(|n| run.rho[n]).sum::<f64>() / count as f64
        }
    };
    let (z0, z1) = (sample.z_start, sample.z_end.min(nz));
    let fluxes: Vec<f64> = (z0..z1).map(plane_flux).collect();
    let mean_flux = fluxes.iter().sum::<f64>() / fluxes.len().max(1) as f64;
    let spread = fluxes
        .iter()
        .map(|f| ((f - mean_flux) / mean_flux).abs())
        .fold(0.0, f64::max);
    let superficial = mean_flux / sample.open_cells;
    let whole_periodic = nodes.periodic[2] && z0 == 0 && z1 == nz;
    let (dp, length) = if whole_periodic {
        (0.0, nz as f64)
    } else {
        let before = if z0 >= 1 { z0 - 1 } else { z0 };
        let after = if z1 < nz { z1 } else { z1 - 1 };
        (
            CS2 * (plane_rho(before) - plane_rho(after)),
            (after - before) as f64,
        )
    };
    let gradient = run.force[2] + dp / length;
    let (mut sum_uz, mut sum_speed, mut sum_rho, mut count) = (0.0, 0.0, 0.0, 0usize);
    for z in z0..z1 {
        for n in plane(z) {
            let r = run.rho[n];
            let u = run.j[n].map(|c| c / r);
            sum_uz += u[2];
            sum_speed += (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            sum_rho += r;
            count += 1;
        }
    }
    let mean_rho = if count > 0 {
        sum_rho / count as f64
    } else {
        1.0
    };
    let (max_speed, max_dev) =
        run.rho
            .iter()
            .zip(&run.j)
            .fold((0.0f64, 0.0f64), |(s, d), (r, j)| {
                let u2 = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]) / (r * r);
                (s.max(u2.sqrt()), d.max((r - 1.0).abs()))
            });
    LatticeFigures {
        k_lattice: run.viscosity * superficial / gradient,
        superficial: superficial / mean_rho,
        interstitial: sum_uz / count.max(1) as f64,
        tortuosity_hydraulic: sum_speed / sum_uz,
        gradient,
        dp,
        length_cells: length,
        plane_flux_spread: spread,
        max_speed,
        max_density_deviation: max_dev,
        fluid_nodes_in_sample: count,
    }
}
