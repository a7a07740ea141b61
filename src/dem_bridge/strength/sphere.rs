//! Compact bodies (the sphere, AR 1, and near-spheres): the diametral-compression estimate.
//!
//! A sphere of diameter `d` squeezed by two opposed contact forces `F` has a peak tensile
//! stress of about `0.9 F/d²` (Hiramatsu & Oka, Int. J. Rock Mech. Min. Sci. 3 (1966) 89;
//! SPEC §5). For any set of contact forces the "diametral" load is read from the particle's
//! averaged stress tensor `σ̄ = (1/V) Σ F ⊗ r`: two opposed forces give `σ̄ = diag(0, 0, −F d/V)`,
//! so `F = (σ̄_max − σ̄_min) V/d` and, with `V = π d³/6`, the estimate is
//! `σ_t = 0.9 · (π/6) · (σ̄_max − σ̄_min)`. The difference of the extreme principal values is
//! the part of the load that splits (an all-round pressure gives none). It is exact for the
//! diametral case and positively homogeneous in the loads (doubling them doubles it), which the
//! load-scaling of the verdict needs.
//!
//! Its Weibull effective volume is that of the FE field of a sphere in diametral compression,
//! `V_eff = k(m, ν) V` with `k = ∫(σ₁⁺/σ_HO)^m dV / V` (σ_HO = 0.9 F/d²), computed once per
//! `(m, ν)` by the `paper` model and cached.

use super::fe::{self, FeOptions, Supports};
use super::fe_field;
use super::loads::ContactLoad;
use crate::geometry::{Capsule, Vec3};
use nalgebra::Matrix3;
use std::sync::Mutex;

/// Hiramatsu & Oka's coefficient: σ_t = 0.9 F/d².
pub const HIRAMATSU_OKA: f64 = 0.9;

/// The averaged (symmetrised) stress tensor `(1/V) Σ F ⊗ (x − c)` of a load set, MPa.
pub fn averaged_tensor(loads: &[ContactLoad], centre_mm: &Vec3, volume_mm3: f64) -> Matrix3<f64> {
    let mut s = Matrix3::<f64>::zeros();
    for l in loads {
        s += l.force() * (l.point() - centre_mm).transpose();
    }
    (s + s.transpose()) / (2.0 * volume_mm3)
}

/// Extreme principal values (min, max) of a symmetric tensor.
pub fn principal_range(s: &Matrix3<f64>) -> (f64, f64) {
    let e = s.symmetric_eigen().eigenvalues;
    (e.min(), e.max())
}

/// The splitting estimate `0.9 (π/6) (σ̄_max − σ̄_min)`, MPa.
pub fn splitting_stress_mpa(avg: &Matrix3<f64>) -> f64 {
    let (lo, hi) = principal_range(avg);
    HIRAMATSU_OKA * std::f64::consts::PI / 6.0 * (hi - lo)
}

static CACHE: Mutex<Vec<((u64, u64), f64)>> = Mutex::new(Vec::new());

/// Cell of the calibration sphere's mesh, in diameters.
pub const CALIBRATION_CELL_DP: f64 = 1.0 / 8.0;

/// `k(m, ν)`: the effective volume of a sphere in diametral compression relative to its volume,
/// with the Hiramatsu–Oka stress as the reference.
pub fn effective_volume_ratio(m: f64, nu: f64) -> f64 {
    let key = (m.to_bits(), nu.to_bits());
    if let Some(k) = CACHE
        .lock()
        .ok()
        .and_then(|c| c.iter().find(|e| e.0 == key).map(|e| e.1))
    {
        return k;
    }
    let k = compute_ratio(m, nu);
    if let Ok(mut c) = CACHE.lock() {
        c.push((key, k));
    }
    k
}

fn compute_ratio(m: f64, nu: f64) -> f64 {
    let (d, f) = (1.0, 1.0);
    let r = d / 2.0;
    let c = [Capsule::new(Vec3::zeros(), Vec3::zeros(), r)];
    let loads = [
        ContactLoad {
            point_mm: [0.0, 0.0, r],
            force_n: [0.0, 0.0, -f],
            wall: false,
        },
        ContactLoad {
            point_mm: [0.0, 0.0, -r],
            force_n: [0.0, 0.0, f],
            wall: false,
        },
    ];
    let opts = FeOptions {
        cell_dp: CALIBRATION_CELL_DP,
        ..fe::DEFAULT_FE
    };
    let Ok(sol) = fe::solve(&c, &loads, 1e5, nu, &opts, &Supports::Free) else {
        return f64::NAN;
    };
    let field = fe_field::field(&sol);
    let ho = HIRAMATSU_OKA * f / (d * d);
    fe_field::effective_volume_mm3(&field, m, ho) / sol.volume_mm3
}
