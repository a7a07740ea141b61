//! Collision operators: two-relaxation-time (TRT) and single-relaxation-time (BGK), D3Q19.
//!
//! TRT (Ginzburg, Verhaeghe & d'Humières 2008, Commun. Comput. Phys. 3:427) relaxes the
//! even and odd parts of the populations with two rates, ω⁺ (which sets the viscosity,
//! `ν = (1/ω⁺ − ½)/3`) and ω⁻. Their "magic" combination `Λ = (1/ω⁺ − ½)(1/ω⁻ − ½)` fixes
//! where bounce-back puts a wall: with Λ fixed, the steady solution in lattice units, and so
//! the permeability, does not depend on ω⁺ (it does for BGK, ω⁺ = ω⁻). Λ = 3/16 puts the wall
//! exactly halfway for a straight channel, and is the usual choice for porous media
//! (Khirevich, Ginzburg & Tallarek 2015, J. Comput. Phys. 281:708). BGK is offered because the
//! study used it (SPEC §4b); its permeability drifts with the relaxation time.
//!
//! The equilibrium is the usual second-order one written with the momentum `j = ρu`:
//! `f_i^eq = w_i (ρ + 3 c_i·j + (4.5 (c_i·j)² − 1.5 j²)/ρ)`; populations are stored shifted by
//! `w_i` (see [`super::real`]). A body force enters with Guo's scheme split into its even and
//! odd parts (`j_eq = j + F/2`).

use super::lattice::{HALF, Q, W};
use super::nodes::LANES;
use super::real::Real;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Ginzburg's magic parameter Λ = 3/16: bounce-back walls exactly halfway in a straight
/// channel; permeability independent of the viscosity (Ginzburg et al. 2008; Khirevich et al.
/// 2015).
pub const MAGIC_TRT: f64 = 3.0 / 16.0;

/// Which collision operator, with its relaxation times (lattice units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Collision {
    /// TRT: `tau_plus` = 1/ω⁺ (> ½) sets ν; ω⁻ follows from the magic parameter `magic`.
    Trt { tau_plus: f64, magic: f64 },
    /// BGK: one relaxation time `tau` (> ½).
    Bgk { tau: f64 },
}

impl Collision {
    /// TRT at Λ = 3/16.
    pub fn trt(tau_plus: f64) -> Collision {
        Collision::Trt {
            tau_plus,
            magic: MAGIC_TRT,
        }
    }

    /// (ω⁺, ω⁻); errors on a relaxation time at or below ½ (negative viscosity).
    pub fn rates(&self) -> Result<(f64, f64)> {
        let check = |what: &str, tau: f64| -> Result<f64> {
            if !(tau.is_finite() && tau > 0.5) {
                return Err(Error::input(
                    what,
                    format!("relaxation time {tau} is not above 1/2 (the viscosity would be ≤ 0)"),
                    "give a relaxation time > 0.5, e.g. 1",
                ));
            }
            Ok(1.0 / tau)
        };
        match *self {
            Collision::Trt { tau_plus, magic } => {
                let wp = check("--tau", tau_plus)?;
                if !(magic.is_finite() && magic > 0.0) {
                    return Err(Error::input(
                        "TRT magic parameter",
                        format!("{magic} is not positive"),
                        "use 3/16",
                    ));
                }
                let tau_minus = 0.5 + magic / (tau_plus - 0.5);
                Ok((wp, 1.0 / tau_minus))
            }
            Collision::Bgk { tau } => {
                let w = check("--tau", tau)?;
                Ok((w, w))
            }
        }
    }

    /// Lattice kinematic viscosity `ν = (τ⁺ − ½)/3`.
    pub fn viscosity(&self) -> f64 {
        match *self {
            Collision::Trt { tau_plus, .. } => (tau_plus - 0.5) / 3.0,
            Collision::Bgk { tau } => (tau - 0.5) / 3.0,
        }
    }

    /// The magic parameter Λ this operator runs at (BGK: `(τ − ½)²`).
    pub fn magic(&self) -> f64 {
        match *self {
            Collision::Trt { magic, .. } => magic,
            Collision::Bgk { tau } => (tau - 0.5) * (tau - 0.5),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Collision::Trt { .. } => "trt",
            Collision::Bgk { .. } => "bgk",
        }
    }
}

/// The collision's constants in the storage type.
#[derive(Clone, Copy, Debug)]
pub struct Kernel<T> {
    pub omega_plus: T,
    pub omega_minus: T,
    /// Body force density (lattice units), zero when there is none.
    pub force: [T; 3],
    /// Guo's prefactors `1 − ω/2` of the even and odd source terms.
    pub source_plus: T,
    pub source_minus: T,
}

impl<T: Real> Kernel<T> {
    pub fn new(c: &Collision, force: [f64; 3]) -> Result<Kernel<T>> {
        let (wp, wm) = c.rates()?;
        Ok(Kernel {
            omega_plus: T::of(wp),
            omega_minus: T::of(wm),
            force: force.map(T::of),
            source_plus: T::of(1.0 - wp / 2.0),
            source_minus: T::of(1.0 - wm / 2.0),
        })
    }
}

/// Collides the populations of one block (`f[i·LANES + l]`, shifted by `w_i`), writing the
/// post-collision populations to `out` (same layout), and returns the sum of the momentum
/// `j_z` (with Guo's half-force) over its first `valid` lanes.
/// `FORCE`: whether a body force acts (a compile-time switch, so the force-free loop carries
/// none of its arithmetic).
#[inline(always)]
pub fn collide_block<T: Real, const FORCE: bool>(
    f: &[T; Q * LANES],
    out: &mut [T],
    k: &Kernel<T>,
    valid: usize,
) -> f64 {
    let out: &mut [T; Q * LANES] = out.try_into().expect("a block of Q·LANES values");
    // Written as loops over the lanes for each quantity, so that every inner loop is a
    // stride-1 sweep the compiler turns into SIMD.
    let h = T::of(0.5);
    let three = T::of(3.0);
    let c15 = T::of(1.5);
    let c45 = T::of(4.5);
    let c9 = T::of(9.0);
    let (wp, wm) = (k.omega_plus, k.omega_minus);
    let mut rho_bar = [T::ZERO; LANES];
    for i in 0..Q {
        let fi = &f[i * LANES..(i + 1) * LANES];
        for l in 0..LANES {
            rho_bar[l] += fi[l];
        }
    }
    // d_i = f_i − f_{i+9} for the pairs; c_{i+9} = −c_i (see lattice::C).
    let mut d = [[T::ZERO; LANES]; HALF + 1];
    for (i, di) in d.iter_mut().enumerate().skip(1) {
        for l in 0..LANES {
            di[l] = f[i * LANES + l] - f[(i + HALF) * LANES + l];
        }
    }
    let mut jx = [T::ZERO; LANES];
    let mut jy = [T::ZERO; LANES];
    let mut jz = [T::ZERO; LANES];
    let mut inv_rho = [T::ZERO; LANES];
    for l in 0..LANES {
        jx[l] = -(d[1][l] + d[4][l] + d[5][l] + d[6][l] + d[7][l]);
        jy[l] = -d[2][l] - d[4][l] + d[5][l] - d[8][l] - d[9][l];
        jz[l] = -d[3][l] - d[6][l] + d[7][l] - d[8][l] + d[9][l];
        inv_rho[l] = (T::ONE + rho_bar[l]).recip();
    }
    let mut fx = [T::ZERO; LANES];
    let mut fy = [T::ZERO; LANES];
    let mut fz = [T::ZERO; LANES];
    let mut uf = [T::ZERO; LANES];
    if FORCE {
        for l in 0..valid.min(LANES) {
            fx[l] = k.force[0];
            fy[l] = k.force[1];
            fz[l] = k.force[2];
        }
        for l in 0..LANES {
            jx[l] += h * fx[l];
            jy[l] += h * fy[l];
            jz[l] += h * fz[l];
            uf[l] = (jx[l] * fx[l] + jy[l] * fy[l] + jz[l] * fz[l]) * inv_rho[l];
        }
    }
    let mut jz_sum = T::ZERO;
    let mut quad0 = [T::ZERO; LANES];
    for l in 0..LANES {
        jz_sum += jz[l];
        quad0[l] = c15 * (jx[l] * jx[l] + jy[l] * jy[l] + jz[l] * jz[l]) * inv_rho[l];
    }
    // Rest population: even only.
    let w0 = T::of(W[0]);
    for l in 0..LANES {
        let f0 = f[l];
        let e0 = w0 * (rho_bar[l] - quad0[l]);
        let mut n0 = f0 - wp * (f0 - e0);
        if FORCE {
            n0 += k.source_plus * w0 * (-three * uf[l]);
        }
        out[l] = n0;
    }
    // The nine pairs (i, i + 9): c_i·j and c_i·F from signed sums (c ∈ {−1, 0, 1}).
    let (ws, we) = (T::of(W[1]), T::of(W[4]));
    macro_rules! pair {
        ($i:expr, $w:expr, |$x:ident, $y:ident, $z:ident| $comb:expr) => {{
            let (i, w) = ($i, $w);
            for l in 0..LANES {
                let cj = {
                    let ($x, $y, $z) = (jx[l], jy[l], jz[l]);
                    $comb
                };
                let a = f[i * LANES + l];
                let b = f[(i + HALF) * LANES + l];
                let ep = w * (rho_bar[l] + (c45 * cj * cj * inv_rho[l] - quad0[l]));
                let em = w * three * cj;
                let plus = wp * (h * (a + b) - ep);
                let minus = wm * (h * (a - b) - em);
                let mut na = a - plus - minus;
                let mut nb = b - plus + minus;
                if FORCE {
                    let cf = {
                        let ($x, $y, $z) = (fx[l], fy[l], fz[l]);
                        $comb
                    };
                    let sp = k.source_plus * w * (c9 * cj * inv_rho[l] * cf - three * uf[l]);
                    let sm = k.source_minus * w * three * cf;
                    na += sp + sm;
                    nb += sp - sm;
                }
                out[i * LANES + l] = na;
                out[(i + HALF) * LANES + l] = nb;
            }
        }};
    }
    pair!(1, ws, |x, _y, _z| -x);
    pair!(2, ws, |_x, y, _z| -y);
    pair!(3, ws, |_x, _y, z| -z);
    pair!(4, we, |x, y, _z| -x - y);
    pair!(5, we, |x, y, _z| -x + y);
    pair!(6, we, |x, _y, z| -x - z);
    pair!(7, we, |x, _y, z| -x + z);
    pair!(8, we, |_x, y, z| -y - z);
    pair!(9, we, |_x, y, z| -y + z);
    jz_sum.f64()
}

/// Density and momentum (with the half-force) of one node's shifted populations.
pub fn moments(f: &[f64; Q], force: [f64; 3]) -> (f64, [f64; 3]) {
    let rho = 1.0 + f.iter().sum::<f64>();
    let mut j = [0.0; 3];
    for (i, fi) in f.iter().enumerate() {
        for (a, ja) in j.iter_mut().enumerate() {
            *ja += super::lattice::C[i][a] as f64 * fi;
        }
    }
    for a in 0..3 {
        j[a] += 0.5 * force[a];
    }
    (rho, j)
}

#[cfg(test)]
mod tests {
    use super::super::lattice::C;
    use super::*;

    /// Shifted equilibrium of (ρ, j), written from the textbook formula independently of the
    /// kernel's pair form.
    fn equilibrium(rho: f64, j: [f64; 3]) -> [f64; Q] {
        let jj = j[0] * j[0] + j[1] * j[1] + j[2] * j[2];
        let mut f = [0.0; Q];
        for i in 0..Q {
            let cj: f64 = (0..3).map(|a| C[i][a] as f64 * j[a]).sum();
            f[i] = W[i] * (rho + 3.0 * cj + (4.5 * cj * cj - 1.5 * jj) / rho) - W[i];
        }
        f
    }

    #[test]
    fn equilibrium_is_a_fixed_point_and_moments_are_conserved() {
        let (rho, j) = (1.02, [0.01, -0.02, 0.03]);
        let eq = equilibrium(rho, j);
        for c in [
            Collision::trt(0.8),
            Collision::trt(2.0),
            Collision::Bgk { tau: 0.7 },
        ] {
            let k = Kernel::<f64>::new(&c, [0.0; 3]).unwrap();
            let mut f = [0.0; Q * LANES];
            for i in 0..Q {
                for l in 0..LANES {
                    f[i * LANES + l] = eq[i];
                }
            }
            let f0 = f;
            let jz = collide_block::<f64, false>(&f0, &mut f, &k, LANES);
            assert!((jz - LANES as f64 * j[2]).abs() < 1e-14);
            for i in 0..Q {
                assert!((f[i * LANES] - eq[i]).abs() < 1e-15, "{c:?} dir {i}");
            }
            // Off equilibrium: mass and momentum are kept.
            let mut g = f;
            for i in 0..Q {
                g[i * LANES + 3] += 1e-3 * (i as f64 - 9.0).sin();
            }
            let before: [f64; Q] = std::array::from_fn(|i| g[i * LANES + 3]);
            let g0 = g;
            collide_block::<f64, false>(&g0, &mut g, &k, LANES);
            let after: [f64; Q] = std::array::from_fn(|i| g[i * LANES + 3]);
            let (r0, j0) = moments(&before, [0.0; 3]);
            let (r1, j1) = moments(&after, [0.0; 3]);
            assert!((r0 - r1).abs() < 1e-15);
            for a in 0..3 {
                assert!((j0[a] - j1[a]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn trt_rates_follow_the_magic_parameter() {
        let (wp, wm) = Collision::trt(1.0).rates().unwrap();
        assert!((wp - 1.0).abs() < 1e-15);
        // Λ = (τ⁺ − ½)(τ⁻ − ½) = 3/16 → τ⁻ = ½ + 0.1875/0.5 = 0.875.
        assert!((1.0 / wm - 0.875).abs() < 1e-12);
        assert!(Collision::Bgk { tau: 0.5 }.rates().is_err());
        assert!((Collision::Bgk { tau: 1.0 }.magic() - 0.25).abs() < 1e-15);
    }
}
