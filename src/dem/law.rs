//! The contact law of SPEC §4: linear spring-dashpot normal force, Coulomb-limited tangential
//! spring with history, and the relations between damping, restitution and collision time.
//!
//! Per capsule pair (SPEC §4, as written):
//! - `Fn = max(0, kn/2·δn − ηn·sqrt(2·m_ij·kn)·vn)`, `m_ij = m_i m_j / (m_i + m_j)`, `vn` the
//!   normal relative velocity (positive when separating);
//! - `Ft = −(kt/2·δt + ηt·sqrt(2·m_ij·kt)·vt)`, magnitude capped at `μ·kn/2·δn`, with
//!   `δt = ∫ vt dt` the tangential spring (history) kept while the pair is in contact.
//!
//! `kn/2` is two particle springs `kn` in series, so `ηn·sqrt(2·m_ij·kn) = ηn·2·sqrt(m_ij·kn/2)`:
//! `ηn` is the damping ratio of the pair oscillator and `e = exp(−π ηn / sqrt(1 − ηn²))`
//! ([`ContactLaw::restitution_spec`]). That relation holds for a dashpot that may pull; with
//! SPEC's own `max(0, …)` the contact ends when the force reaches zero, earlier than `δn = 0`,
//! and the bounce is livelier: [`ContactLaw::restitution_effective`] is the exact value for
//! the law as written (ηn 0.35 → 0.404 instead of 0.309; Schwager & Pöschel, Granular Matter
//! 9 (2007) 465). Both are reported; `restitution` in a scene profile is solved with the
//! effective relation so that the bounce really has that `e`.
//!
//! Walls are bodies of infinite mass: the same law with `m_ij = m_i` and the wall friction.

use super::Vec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Contact parameters, SI. Invariants (see [`ContactLaw::validate`]): `kn > 0`, `kt ≥ 0`,
/// `0 ≤ ηn < 1`, `0 ≤ ηt < 1`, `μ ≥ 0`, `μ_wall ≥ 0`, all finite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactLaw {
    /// Particle normal stiffness kn, N/m (the pair spring is kn/2).
    pub kn_n_per_m: f64,
    /// Particle tangential stiffness kt, N/m (the pair spring is kt/2).
    pub kt_n_per_m: f64,
    /// Normal damping ratio ηn (dimensionless).
    pub eta_n: f64,
    /// Tangential damping ratio ηt (dimensionless).
    pub eta_t: f64,
    /// Particle–particle Coulomb friction μ.
    pub mu: f64,
    /// Particle–wall Coulomb friction.
    pub mu_wall: f64,
}

impl ContactLaw {
    /// SPEC §4, pouring scene (porosity study).
    pub const SPEC_POUR: ContactLaw = ContactLaw {
        kn_n_per_m: 1e4,
        kt_n_per_m: 5e3,
        eta_n: 0.35,
        eta_t: 0.3,
        mu: 0.35,
        mu_wall: 0.1,
    };
    /// SPEC §4, compression scene (stress study).
    pub const SPEC_COMPRESS: ContactLaw = ContactLaw {
        kn_n_per_m: 1e5,
        kt_n_per_m: 5e4,
        eta_n: 0.2,
        eta_t: 0.2,
        mu: 0.5,
        mu_wall: 0.0,
    };

    /// Restitution by SPEC's formula `exp(−π ηn / sqrt(1 − ηn²))` (a dashpot that may pull).
    pub fn restitution_spec(&self) -> f64 {
        restitution_linear(self.eta_n)
    }

    /// Restitution of the law as implemented (force floored at zero), exact.
    pub fn restitution_effective(&self) -> f64 {
        restitution_clamped(self.eta_n)
    }

    /// SPEC's collision time `π / sqrt(kn/m_ij · (1 − ηn²))` for a pair of reduced mass `m_ij`, s.
    ///
    /// SPEC writes `kn` here although the pair spring is `kn/2`: the real contact lasts
    /// `sqrt(2)` times longer ([`ContactLaw::contact_duration_s`]). aggfab keeps SPEC's (shorter)
    /// figure as the reference for time steps, which errs on the safe side.
    pub fn tcol_s(&self, m_ij_kg: f64) -> f64 {
        PI / (self.kn_n_per_m / m_ij_kg * (1.0 - self.eta_n * self.eta_n)).sqrt()
    }

    /// Duration of a head-on contact with the `kn/2` spring, to the zero of the floored force, s.
    pub fn contact_duration_s(&self, m_ij_kg: f64) -> f64 {
        let w0 = (self.kn_n_per_m / 2.0 / m_ij_kg).sqrt();
        clamped_contact_phase(self.eta_n) / w0
    }

    pub fn validate(&self, origin: &str) -> crate::Result<()> {
        let checks: [(&str, f64, f64, f64, &str); 6] = [
            (
                "kn_n_per_m",
                self.kn_n_per_m,
                f64::MIN_POSITIVE,
                f64::INFINITY,
                "> 0 N/m",
            ),
            (
                "kt_n_per_m",
                self.kt_n_per_m,
                0.0,
                f64::INFINITY,
                ">= 0 N/m",
            ),
            ("eta_n", self.eta_n, 0.0, ETA_N_MAX, "in [0, 0.999]"),
            ("eta_t", self.eta_t, 0.0, 0.999, "in [0, 0.999]"),
            ("mu", self.mu, 0.0, 100.0, "in [0, 100]"),
            ("mu_wall", self.mu_wall, 0.0, 100.0, "in [0, 100]"),
        ];
        for (key, v, lo, hi, range) in checks {
            if !v.is_finite() || v < lo || v > hi {
                return Err(crate::Error::input(
                    format!("{origin}: [contact] {key}"),
                    format!("{v} is not {range}"),
                    format!(
                        "give {key} {range} (SPEC §4 pour: kn 1e4, kt 5e3, eta_n 0.35, eta_t 0.3, mu 0.35, mu_wall 0.1)"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Largest normal damping ratio accepted (ηn ≥ 1 has no bounce to define a restitution by).
pub const ETA_N_MAX: f64 = 0.999;

/// `e = exp(−π η / sqrt(1 − η²))`: the linear dashpot to `δ = 0` (SPEC §4).
pub fn restitution_linear(eta: f64) -> f64 {
    (-PI * eta / (1.0 - eta * eta).sqrt()).exp()
}

/// Phase `ω0·t` at which the floored force of a damped linear contact reaches zero, for
/// damping ratio `η` (ω0 the undamped angular frequency).
fn clamped_contact_phase(eta: f64) -> f64 {
    if eta <= 0.0 {
        return PI;
    }
    let s = (1.0 - eta * eta).sqrt();
    // F ∝ ω0²δ + 2ηω0δ̇ = 0  ⇔  tan(ωt) = −2ηs / (1 − 2η²),  ω = ω0·s.
    let wt = PI - (2.0 * eta * s).atan2(1.0 - 2.0 * eta * eta);
    wt / s
}

/// Exact restitution of the linear dashpot with the force floored at zero (no pull):
/// `δ(t) = v0/ω e^{−ηω0t} sin ωt`, leaving when `ω0²δ + 2ηω0δ̇ = 0`.
pub fn restitution_clamped(eta: f64) -> f64 {
    if eta <= 0.0 {
        return 1.0;
    }
    let s = (1.0 - eta * eta).sqrt();
    let t0 = clamped_contact_phase(eta); // ω0·t at separation
    let wt = t0 * s;
    -(-eta * t0).exp() * (wt.cos() - eta / s * wt.sin())
}

/// The damping ratio whose floored-force bounce has restitution `e` (bisection; `0 < e ≤ 1`).
/// Below `restitution_clamped(ETA_N_MAX)` ≈ 0.1355 no damping ratio reaches `e`: the answer is
/// then `ETA_N_MAX` (scene profiles refuse such a restitution).
pub fn eta_for_restitution_clamped(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    // restitution_clamped falls monotonically from 1 (η = 0) on [0, 0.999).
    let (mut lo, mut hi) = (0.0f64, ETA_N_MAX);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if restitution_clamped(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The damping ratio of SPEC's formula for restitution `e` (closed form).
pub fn eta_for_restitution_linear(e: f64) -> f64 {
    let l = e.ln();
    -l / (PI * PI + l * l).sqrt()
}

/// Pre-multiplied coefficients of the law, used in the force kernels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LawCoefficients {
    pub kn_half: f64,
    pub kt_half: f64,
    /// `ηn·sqrt(2·kn)`: times `sqrt(m_ij)` gives the normal dashpot, N·s/m.
    pub cn: f64,
    /// `ηt·sqrt(2·kt)`.
    pub ct: f64,
    pub mu: f64,
    pub mu_wall: f64,
    /// Capsule contacts of one body pair (one body and one wall) are merged into physical
    /// contacts ([`crate::dem::sim::merge`]: weighted forces, counted once); false: every
    /// capsule contact is its own, with its full force, as engines of glued spheres have them
    /// ([`crate::dem::SimParams`]).
    pub merge: bool,
}

impl LawCoefficients {
    /// The coefficients of `law`, with contact merging on.
    pub fn new(law: &ContactLaw) -> Self {
        LawCoefficients {
            kn_half: law.kn_n_per_m / 2.0,
            kt_half: law.kt_n_per_m / 2.0,
            cn: law.eta_n * (2.0 * law.kn_n_per_m).sqrt(),
            ct: law.eta_t * (2.0 * law.kt_n_per_m).sqrt(),
            mu: law.mu,
            mu_wall: law.mu_wall,
            merge: true,
        }
    }
}

/// The tangential law: rotates the spring into the tangent plane (keeping its length), adds
/// `vt·dt`, and caps the force at `cap` (Coulomb), resetting the spring to the sliding value.
#[inline(always)]
pub(crate) fn tangential_force(
    h: &mut Vec3,
    n: &Vec3,
    vt: &Vec3,
    kt_half: f64,
    ct_sqm: f64,
    cap: f64,
    dt: f64,
) -> Vec3 {
    let hn = h.dot(n);
    if hn != 0.0 {
        let old = h.norm_squared();
        *h -= n * hn;
        let new = h.norm_squared();
        if new > 0.0 {
            *h *= (old / new).sqrt();
        }
    }
    *h += vt * dt;
    let mut ft = -(*h * kt_half + vt * ct_sqm);
    let fm2 = ft.norm_squared();
    if fm2 > cap * cap {
        let fm = fm2.sqrt();
        ft *= cap / fm;
        if kt_half > 0.0 {
            *h = -(ft + vt * ct_sqm) / kt_half;
        }
    }
    ft
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_pairs_of_eta_and_e() {
        // SPEC §4: e 0.3 (ηn 0.35), e 0.53 (ηn 0.2) by the linear formula.
        assert!((restitution_linear(0.35) - 0.309).abs() < 0.001);
        assert!((restitution_linear(0.2) - 0.527).abs() < 0.001);
        assert!((eta_for_restitution_linear(restitution_linear(0.35)) - 0.35).abs() < 1e-12);
    }

    #[test]
    fn clamped_restitution_matches_a_fine_numerical_bounce() {
        // Integrate δ'' = −ω0²δ − 2ηω0δ' (force ≥ 0) with a tiny step; compare.
        for eta in [0.05, 0.2, 0.35, 0.6] {
            let (mut x, mut v, dt) = (0.0f64, 1.0f64, 1e-6);
            let mut t = 0.0;
            loop {
                let f = x + 2.0 * eta * v;
                if t > 0.0 && (f <= 0.0 || x <= 0.0) {
                    break;
                }
                v -= f * dt;
                x += v * dt;
                t += dt;
            }
            let e = restitution_clamped(eta);
            assert!((-v - e).abs() < 1e-4, "eta {eta}: numeric {} exact {e}", -v);
            assert!((t - clamped_contact_phase(eta)).abs() < 1e-4);
            assert!((eta_for_restitution_clamped(e) - eta).abs() < 1e-9);
        }
        assert!((restitution_clamped(0.35) - 0.404).abs() < 0.001);
    }
}
