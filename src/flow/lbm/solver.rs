//! The time loop: pull streaming with halfway bounce-back, open-face boundary conditions,
//! collision, and the convergence test on the flux.
//!
//! One iteration reads the post-collision populations of the previous step through the
//! neighbour table (pull), finishes the links through the open faces, collides, and writes the
//! new post-collision populations to the second array. Work is split in fixed runs of blocks
//! whatever the thread count, and the only reduction (the flux) is summed run by run in order,
//! so a run is bit-identical on any number of threads.
//!
//! Open faces (`z = −½` and `z = nz − ½`):
//! - **pressure**: anti-bounce-back (Ginzburg, Verhaeghe & d'Humières 2008):
//!   `f_i(x, t+1) = −f*_ī(x, t) + 2 w_i ρ_w`, which imposes the density `ρ_w` at the face, link
//!   by link like bounce-back (so a face cut through solid needs no special case). The
//!   quadratic part of the even equilibrium is left out: it is O(u²) and the runs are creeping
//!   flow;
//! - **velocity**: bounce-back of a moving wall (Ladd 1994): `f_i = f*_ī + 6 w_i c_i·u_w`.

use super::collision::{Collision, Kernel, collide_block};
use super::lattice::{C, CS2, Q, W};
use super::nodes::{BLOCK_LEN, Face, LANES, LatticeGeometry, Nodes, slot};
use super::real::{Precision, Real};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// How the flow is driven (lattice units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Drive {
    /// Pressure `c_s² ρ` higher by `dp` at the inlet face than at the outlet face; the lattice
    /// starts from the linear pressure profile between them at rest.
    Pressure { dp: f64 },
    /// Velocity inlet `u_z(x, y) = u_mean · profile[x + nx·y]` and the pressure `c_s²` at the
    /// outlet face (the study's set-up). `dp_guess` sets the starting pressure profile.
    Velocity {
        u_mean: f64,
        profile: Vec<f64>,
        dp_guess: f64,
    },
    /// A body force density `g` along +z; the lattice must be periodic in z.
    Force { g: f64 },
}

/// Solver settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LbmSettings {
    pub collision: Collision,
    pub precision: Precision,
    /// Converged when the estimated relative distance of the flux from its steady value falls
    /// below this, at two checks in a row (see [`FluxMonitor`]).
    pub tolerance: f64,
    pub max_iterations: u64,
    /// Iterations between convergence checks (None: about one sound crossing of the lattice
    /// along z, `nz·√3`, at least 50).
    pub check_every: Option<u64>,
    /// Share of the starting pressure drop across each z-plane, `nz` weights ≥ 0 (None: the
    /// same share for every plane, a linear profile over the whole lattice). The closer the
    /// start to the steady profile, the fewer the iterations (see [`solve`]'s start).
    pub start_drop: Option<Vec<f64>>,
    pub drive: Drive,
}

/// What a run produced: the converged (or last) macroscopic field on the fluid nodes.
#[derive(Clone, Debug)]
pub struct LbmRun {
    pub nodes: Nodes,
    /// Density of each node.
    pub rho: Vec<f64>,
    /// Momentum `ρu` of each node (with Guo's half-force).
    pub j: Vec<[f64; 3]>,
    pub iterations: u64,
    /// The flux residual at the end: estimated relative distance from the steady flux.
    pub residual: f64,
    /// (iteration, total z-momentum Σ j_z) at each check.
    pub flux_history: Vec<(u64, f64)>,
    /// Seconds in the time loop (table building excluded).
    pub loop_s: f64,
    /// Seconds building the node table.
    pub setup_s: f64,
    /// Million fluid-node updates per second in the time loop.
    pub mlups: f64,
    pub threads: usize,
    pub viscosity: f64,
    pub force: [f64; 3],
}

/// Called at each convergence check with (iteration, residual); return false to stop.
pub type Progress<'a> = dyn FnMut(u64, f64) -> bool + Send + 'a;

/// Runs the lattice to a steady flux. Runs in the caller's rayon pool.
pub fn solve(
    g: &LatticeGeometry,
    s: &LbmSettings,
    progress: Option<&mut Progress<'_>>,
) -> Result<LbmRun> {
    check_settings(g, s)?;
    let t0 = Instant::now();
    let nodes = Nodes::build(g)?;
    if nodes.n == 0 {
        return Err(Error::input(
            "flow section",
            "the lattice has no fluid node",
            "choose a section with pore space (a lower --dx-mm or another --section-mm/--box-mm)",
        ));
    }
    let setup_s = t0.elapsed().as_secs_f64();
    match s.precision {
        Precision::F64 => run::<f64>(nodes, s, progress, setup_s),
        Precision::F32 => run::<f32>(nodes, s, progress, setup_s),
    }
}

fn check_settings(g: &LatticeGeometry, s: &LbmSettings) -> Result<()> {
    s.collision.rates()?;
    if !(s.tolerance.is_finite() && s.tolerance > 0.0) {
        return Err(Error::input(
            "--tolerance",
            format!("{} is not a positive number", s.tolerance),
            "give a relative flux tolerance > 0, e.g. 1e-4",
        ));
    }
    if s.max_iterations == 0 {
        return Err(Error::input(
            "--max-iterations",
            "0 iterations",
            "give at least 1",
        ));
    }
    if let Drive::Force { .. } = s.drive {
        if !g.periodic[2] {
            return Err(Error::Internal(
                "a body-force drive needs a lattice periodic in z".into(),
            ));
        }
    }
    if let Drive::Velocity { profile, .. } = &s.drive {
        if profile.len() != g.dims[0] * g.dims[1] {
            return Err(Error::Internal(
                "velocity profile does not match the inlet face".into(),
            ));
        }
    }
    Ok(())
}

/// Iterations between convergence checks on a lattice `nz` cells long: about one sound
/// crossing (`nz·√3`), at least 50.
pub fn default_check_every(nz: usize) -> u64 {
    ((nz as f64 * 3f64.sqrt()).round() as u64).max(50)
}

/// Fraction of the starting pressure drop upstream of each plane's centre: half the plane's
/// own share plus all of the planes before it. Uniform shares without `weights` (or with
/// weights of the wrong length, none positive, or not finite).
fn start_shares(weights: Option<&[f64]>, nz: usize) -> Vec<f64> {
    let uniform = vec![1.0; nz];
    let w = match weights {
        Some(w)
            if w.len() == nz
                && w.iter().all(|v| v.is_finite() && *v >= 0.0)
                && w.iter().any(|v| *v > 0.0) =>
        {
            w
        }
        _ => &uniform[..],
    };
    let total: f64 = w.iter().sum();
    let mut before = 0.0;
    w.iter()
        .map(|wz| {
            let t = (before + 0.5 * wz) / total;
            before += wz;
            t.clamp(0.0, 1.0)
        })
        .collect()
}

/// A link fix-up: `f[slot] = sign · f[slot] + add` after the gather.
#[derive(Clone, Copy)]
struct LinkFix<T> {
    local: u16,
    sign: T,
    add: T,
}

/// Inlet and outlet densities of a drive.
fn face_densities(d: &Drive) -> (f64, f64) {
    match d {
        Drive::Pressure { dp } => (1.0 + 0.5 * dp / CS2, 1.0 - 0.5 * dp / CS2),
        Drive::Velocity { .. } => (f64::NAN, 1.0),
        Drive::Force { .. } => (1.0, 1.0),
    }
}

fn link_fixes<T: Real>(nodes: &Nodes, d: &Drive) -> Vec<LinkFix<T>> {
    let (rho_in, rho_out) = face_densities(d);
    nodes
        .open_links
        .iter()
        .map(|k| {
            let i = k.dir as usize;
            let n = k.node as usize;
            let local = (i * LANES + n % LANES) as u16;
            let abb = |rho_w: f64| LinkFix {
                local,
                sign: -T::ONE,
                add: T::of(2.0 * W[i] * (rho_w - 1.0)),
            };
            match (d, k.face) {
                (
                    Drive::Velocity {
                        u_mean, profile, ..
                    },
                    Face::Inlet,
                ) => {
                    let [x, y, _] = nodes.coords(n);
                    let uz = u_mean * profile[x + nodes.dims[0] * y];
                    LinkFix {
                        local,
                        sign: T::ONE,
                        add: T::of(6.0 * W[i] * C[i][2] as f64 * uz),
                    }
                }
                (_, Face::Inlet) => abb(rho_in),
                (_, Face::Outlet) => abb(rho_out),
            }
        })
        .collect()
}

/// Blocks per parallel work item: fixed, so the split (and the flux sum) never depends on the
/// number of threads.
const BLOCKS_PER_TASK: usize = 32;

fn step<T: Real, const FORCE: bool>(
    nodes: &Nodes,
    post: &[T],
    next: &mut [T],
    k: &Kernel<T>,
    fixes: &[LinkFix<T>],
) -> f64 {
    let wide = simd_available();
    let sums: Vec<f64> = next
        .par_chunks_mut(BLOCK_LEN * BLOCKS_PER_TASK)
        .enumerate()
        .map(|(t, out)| {
            if wide {
                // SAFETY: the CPU has AVX2 and FMA (checked at run time by simd_available).
                #[cfg(target_arch = "x86_64")]
                return unsafe { task_avx2::<T, FORCE>(nodes, post, out, t, k, fixes) };
            }
            task::<T, FORCE>(nodes, post, out, t, k, fixes)
        })
        .collect();
    sums.iter().sum()
}

/// Whether the AVX2 + FMA build of the kernel can run here.
fn simd_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One work item: blocks `t·BLOCKS_PER_TASK ..` written into `out`.
#[inline(always)]
fn task<T: Real, const FORCE: bool>(
    nodes: &Nodes,
    post: &[T],
    out: &mut [T],
    t: usize,
    k: &Kernel<T>,
    fixes: &[LinkFix<T>],
) -> f64 {
    let mut sum = 0.0;
    let mut f = [T::ZERO; BLOCK_LEN];
    for (kb, ob) in out.chunks_mut(BLOCK_LEN).enumerate() {
        let b = t * BLOCKS_PER_TASK + kb;
        gather(nodes, post, b, &mut f, fixes);
        let valid = nodes.n.saturating_sub(b * LANES).min(LANES);
        sum += collide_block::<T, FORCE>(&f, ob, k, valid);
    }
    sum
}

/// [`task`] compiled for AVX2 and FMA (4 doubles or 8 floats a lane sweep; the portable build
/// targets SSE2). The same arithmetic in the same order: FMA contraction is not applied by the
/// compiler to Rust float code, so results match the portable build bit for bit.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn task_avx2<T: Real, const FORCE: bool>(
    nodes: &Nodes,
    post: &[T],
    out: &mut [T],
    t: usize,
    k: &Kernel<T>,
    fixes: &[LinkFix<T>],
) -> f64 {
    task::<T, FORCE>(nodes, post, out, t, k, fixes)
}

/// Pulls block `b`'s populations into `f` (streaming with bounce-back built into the table)
/// and finishes the links through the open faces.
#[inline(always)]
fn gather<T: Real>(
    nodes: &Nodes,
    post: &[T],
    b: usize,
    f: &mut [T; BLOCK_LEN],
    fixes: &[LinkFix<T>],
) {
    let base = b * BLOCK_LEN;
    f[..LANES].copy_from_slice(&post[base..base + LANES]);
    let src = &nodes.src[b * (Q - 1) * LANES..(b + 1) * (Q - 1) * LANES];
    debug_assert!(src.iter().all(|s| (*s as usize) < post.len()));
    for (fi, si) in f[LANES..].iter_mut().zip(src) {
        // SAFETY: `Nodes::build` makes every slot < blocks·BLOCK_LEN = post.len() (a slot of
        // a node of the table); this is the hot loop, so no bounds check.
        *fi = unsafe { *post.get_unchecked(*si as usize) };
    }
    let (l0, l1) = (
        nodes.link_start[b] as usize,
        nodes.link_start[b + 1] as usize,
    );
    for fx in &fixes[l0..l1] {
        let v = &mut f[fx.local as usize];
        *v = fx.sign * *v + fx.add;
    }
}

/// The convergence test on the flux.
///
/// Every `every` iterations the total z-momentum `J` (the flux) is recorded. With three
/// successive values, the ratio of successive changes `r = ΔJ₂/ΔJ₁` of an exponential approach
/// gives the distance still to go, `|ΔJ₂|·r/(1 − r)` (Aitken); the residual is the bound
/// `|ΔJ₂|/(1 − r)` relative to `|J|`, which also covers the last change. An oscillating flux
/// (sign change: pressure waves) counts its last change; a growing change counts as infinite.
/// Converged at two residuals in a row below the tolerance.
#[derive(Clone, Debug, Default)]
pub struct FluxMonitor {
    pub history: Vec<(u64, f64)>,
    below: u32,
}

impl FluxMonitor {
    /// Records a flux; returns the residual (infinite until three values exist).
    pub fn push(&mut self, iteration: u64, flux: f64, tolerance: f64) -> f64 {
        self.history.push((iteration, flux));
        let r = self.residual();
        if r < tolerance {
            self.below += 1;
        } else {
            self.below = 0;
        }
        r
    }

    pub fn converged(&self) -> bool {
        self.below >= 2
    }

    pub fn residual(&self) -> f64 {
        let h = &self.history;
        if h.len() < 3 {
            return f64::INFINITY;
        }
        let (j1, j2, j3) = (h[h.len() - 3].1, h[h.len() - 2].1, h[h.len() - 1].1);
        if j3 == 0.0 || !j3.is_finite() {
            return f64::INFINITY;
        }
        let (d1, d2) = (j2 - j1, j3 - j2);
        if d2 == 0.0 {
            return 0.0;
        }
        if d1 * d2 < 0.0 {
            return (d2 / j3).abs();
        }
        let r = d2 / d1;
        if r >= 1.0 {
            return f64::INFINITY;
        }
        (d2 / (1.0 - r) / j3).abs()
    }
}

fn run<T: Real>(
    nodes: Nodes,
    s: &LbmSettings,
    mut progress: Option<&mut Progress<'_>>,
    setup_s: f64,
) -> Result<LbmRun> {
    let force = match s.drive {
        Drive::Force { g } => [0.0, 0.0, g],
        _ => [0.0; 3],
    };
    let kernel = Kernel::<T>::new(&s.collision, force)?;
    let fixes = link_fixes::<T>(&nodes, &s.drive);
    let nz = nodes.dims[2];
    let every = s
        .check_every
        .unwrap_or_else(|| default_check_every(nz))
        .max(1);
    // Start at rest with the pressure falling across each plane by its share of `start_drop`
    // (the caller's guess of the steady profile: e.g. each sample plane's Darcy resistance and
    // none in free-fluid buffers). A compressible lattice redistributes pressure by diffusion
    // at `c_s² k/(ν ε)`, slowly where k is small, so the closer the start, the fewer the
    // iterations.
    let (rho_in, rho_out) = match &s.drive {
        Drive::Velocity { dp_guess, .. } => (1.0 + dp_guess / CS2, 1.0),
        d => face_densities(d),
    };
    let share = start_shares(s.start_drop.as_deref(), nz);
    let mut a = vec![T::ZERO; nodes.slots()];
    for z in 0..nz {
        let t = share[z];
        let rho_bar = (rho_in - 1.0) * (1.0 - t) + (rho_out - 1.0) * t;
        for n in nodes.plane_start[z] as usize..nodes.plane_start[z + 1] as usize {
            for i in 0..Q {
                a[slot(n, i)] = T::of(W[i] * rho_bar);
            }
        }
    }
    let mut b = a.clone();
    let mut monitor = FluxMonitor::default();
    let threads = rayon::current_num_threads();
    let t0 = Instant::now();
    let mut it = 0u64;
    let mut residual = f64::INFINITY;
    let forced = force != [0.0; 3];
    while it < s.max_iterations {
        let flux = if forced {
            step::<T, true>(&nodes, &a, &mut b, &kernel, &fixes)
        } else {
            step::<T, false>(&nodes, &a, &mut b, &kernel, &fixes)
        };
        std::mem::swap(&mut a, &mut b);
        it += 1;
        if it % every == 0 || it == s.max_iterations {
            if !flux.is_finite() {
                return Err(Error::numerical(
                    "lattice Boltzmann run",
                    format!("the flux became {flux} at iteration {it} (the run is unstable)"),
                    "raise --tau towards 1, or lower the driving (the lattice velocity must stay ≪ 0.1)",
                ));
            }
            residual = monitor.push(it, flux, s.tolerance);
            if let Some(p) = progress.as_deref_mut() {
                if !p(it, residual) {
                    break;
                }
            }
            if monitor.converged() {
                break;
            }
        }
    }
    let loop_s = t0.elapsed().as_secs_f64();
    let (rho, j) = macroscopic(&nodes, &a, &fixes, force);
    let mlups = nodes.n as f64 * it as f64 / loop_s.max(1e-12) / 1e6;
    if !monitor.converged() {
        return Err(Error::numerical(
            "lattice Boltzmann run",
            format!(
                "did not converge in {it} iterations: flux residual {residual:.3e} (estimated relative distance from the steady flux) is above the tolerance {:.1e}",
                s.tolerance
            ),
            "raise --max-iterations, loosen --tolerance, or coarsen --dx-mm",
        ));
    }
    Ok(LbmRun {
        iterations: it,
        residual,
        flux_history: monitor.history,
        loop_s,
        setup_s,
        mlups,
        threads,
        viscosity: s.collision.viscosity(),
        force,
        rho,
        j,
        nodes,
    })
}

/// Density and momentum of every node after streaming the populations `post` (what the next
/// collision would see).
fn macroscopic<T: Real>(
    nodes: &Nodes,
    post: &[T],
    fixes: &[LinkFix<T>],
    force: [f64; 3],
) -> (Vec<f64>, Vec<[f64; 3]>) {
    let per_block: Vec<Vec<(f64, [f64; 3])>> = (0..nodes.blocks)
        .into_par_iter()
        .map(|b| {
            let mut f = [T::ZERO; BLOCK_LEN];
            gather(nodes, post, b, &mut f, fixes);
            let valid = nodes.n.saturating_sub(b * LANES).min(LANES);
            (0..valid)
                .map(|l| {
                    let g: [f64; Q] = std::array::from_fn(|i| f[i * LANES + l].f64());
                    super::collision::moments(&g, force)
                })
                .collect()
        })
        .collect();
    let mut rho = Vec::with_capacity(nodes.n);
    let mut j = Vec::with_capacity(nodes.n);
    for v in per_block {
        for (r, m) in v {
            rho.push(r);
            j.push(m);
        }
    }
    (rho, j)
}

#[cfg(test)]
mod tests {
    use super::start_shares;

    /// Shares are the drop upstream of each plane's centre: buffers with no weight hold the
    /// face pressures, uniform weights give the linear ramp `(z + ½)/nz`, and invalid weights
    /// fall back to it.
    #[test]
    fn starting_pressure_shares() {
        assert_eq!(
            start_shares(Some(&[0.0, 1.0, 1.0, 0.0]), 4),
            vec![0.0, 0.25, 0.75, 1.0]
        );
        let linear = vec![0.125, 0.375, 0.625, 0.875];
        assert_eq!(start_shares(None, 4), linear);
        assert_eq!(start_shares(Some(&[0.0; 4]), 4), linear);
        assert_eq!(start_shares(Some(&[1.0, f64::NAN, 1.0, 1.0]), 4), linear);
        assert_eq!(start_shares(Some(&[1.0; 3]), 4), linear);
        // A plane three times as resistive takes three times the drop.
        let s = start_shares(Some(&[1.0, 3.0]), 2);
        assert_eq!(s, vec![0.125, 0.625]);
    }
}
