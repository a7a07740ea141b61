//! Weibull failure of particles and of a packing (SPEC §5).
//!
//! A particle whose tensile stress field under the design load has the peak `σ_p` and the
//! effective volume `V_eff = ∫ (σ_t/σ_p)^m dV` fails with `P_f = 1 − exp(−R)`, the *risk of
//! rupture* `R = (σ_p/σ_0)^m V_eff/V_0`. Linear elasticity makes the stress field proportional to
//! the loads, so under `λ ×` the design load the risk is `λ^m R` (`V_eff` does not change): one
//! stress solve per particle gives its failure probability at every load. The packing's expected
//! broken share at `λ` is the mean of the particles' `P_f(λ)`.

use super::material::Material;
use serde::Serialize;

/// Risk of rupture `(σ_p/σ_0)^m V_eff/V_0` of a stress field with peak `peak_mpa` (≤ 0: no
/// tension, no risk) and effective volume `v_eff_mm3`.
pub fn risk_of_rupture(material: &Material, peak_mpa: f64, v_eff_mm3: f64) -> f64 {
    if !(peak_mpa > 0.0) || !(v_eff_mm3 > 0.0) {
        return 0.0;
    }
    (peak_mpa / material.sigma0_mpa).powf(material.weibull_modulus) * v_eff_mm3 / material.v0_mm3
}

/// `1 − exp(−risk)`, accurate for small risks.
pub fn failure_probability(risk: f64) -> f64 {
    -(-risk.max(0.0)).exp_m1()
}

/// Expected broken share of particles with design-load risks `risks` under `λ ×` the design
/// load (`m` the Weibull modulus).
pub fn broken_fraction(risks: &[f64], m: f64, lambda: f64) -> f64 {
    if risks.is_empty() {
        return 0.0;
    }
    let s = lambda.max(0.0).powf(m);
    risks
        .iter()
        .map(|r| failure_probability(r * s))
        .sum::<f64>()
        / risks.len() as f64
}

/// The load factor λ at which the expected broken share reaches `fraction`; `None` when it never
/// does (fewer than `fraction` of the particles carry any tensile stress).
pub fn load_factor_at(risks: &[f64], m: f64, fraction: f64) -> Option<f64> {
    let loaded = risks.iter().filter(|r| **r > 0.0).count() as f64 / risks.len().max(1) as f64;
    if !(fraction > 0.0) || fraction >= loaded {
        return None;
    }
    // broken_fraction is increasing in λ: bisect on ln λ.
    let (mut lo, mut hi) = (-1.0f64, 1.0f64);
    while broken_fraction(risks, m, lo.exp()) > fraction {
        lo -= 4.0;
        if lo < -700.0 {
            return None;
        }
    }
    while broken_fraction(risks, m, hi.exp()) < fraction {
        hi += 4.0;
        if hi > 700.0 {
            return None;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if broken_fraction(risks, m, mid.exp()) < fraction {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-13 {
            break;
        }
    }
    Some((0.5 * (lo + hi)).exp())
}

/// One point of the broken-share-against-load curve.
#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct CurvePoint {
    pub load_kpa: f64,
    pub broken_fraction: f64,
}

/// The curve on `n` loads spaced evenly in log between the loads at which 1e-5 and 0.5 of the
/// particles are expected to break (clipped to what the packing reaches), through the design load.
pub fn curve(risks: &[f64], m: f64, design_load_kpa: f64, n: usize) -> Vec<CurvePoint> {
    let lo = load_factor_at(risks, m, 1e-5).unwrap_or(0.1).min(0.5);
    let hi = load_factor_at(risks, m, 0.5)
        .or_else(|| {
            load_factor_at(
                risks,
                m,
                0.9 * risks.iter().filter(|r| **r > 0.0).count() as f64 / risks.len().max(1) as f64,
            )
        })
        .unwrap_or(10.0)
        .max(2.0);
    let (a, b) = (lo.ln(), hi.ln());
    (0..n.max(2))
        .map(|i| {
            let l = (a + (b - a) * i as f64 / (n.max(2) - 1) as f64).exp();
            CurvePoint {
                load_kpa: l * design_load_kpa,
                broken_fraction: broken_fraction(risks, m, l),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn material(m: f64) -> Material {
        Material {
            weibull_modulus: m,
            sigma0_mpa: 100.0,
            v0_mm3: 10.0,
            youngs_modulus_mpa: 380e3,
            poissons_ratio: 0.23,
            density_kg_per_m3: 3800.0,
            powder_bed: false,
        }
    }

    #[test]
    fn a_specimen_like_the_test_fails_with_63_percent_at_sigma0() {
        // Definition of the characteristic strength: P_f(σ_0, V_0) = 1 − 1/e.
        let m = material(10.0);
        let p = failure_probability(risk_of_rupture(&m, 100.0, 10.0));
        assert!((p - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
        // Size effect: 10× the volume at the same failure probability needs 10^(−1/m) × σ.
        let r = risk_of_rupture(&m, 100.0 * 10f64.powf(-0.1), 100.0);
        assert!((r - 1.0).abs() < 1e-12);
        assert_eq!(risk_of_rupture(&m, -5.0, 10.0), 0.0);
    }

    #[test]
    fn the_load_at_a_broken_share_inverts_the_curve() {
        let risks = [1e-3, 2e-4, 0.0, 5e-2, 1e-6];
        for q in [1e-3, 1e-2, 0.3] {
            let l = load_factor_at(&risks, 10.0, q).unwrap();
            assert!((broken_fraction(&risks, 10.0, l) / q - 1.0).abs() < 1e-9);
        }
        // 4 of 5 carry tension: 80 % is never reached.
        assert!(load_factor_at(&risks, 10.0, 0.8).is_none());
        // Identical particles: λ^m R = −ln(1 − q) in closed form.
        let same = [1e-4; 3];
        let l = load_factor_at(&same, 8.0, 0.01).unwrap();
        let want = (-(0.99f64).ln() / 1e-4).powf(1.0 / 8.0);
        assert!((l / want - 1.0).abs() < 1e-9, "{l} vs {want}");
    }
}
