//! The master sintering curve (Su & Johnson, J. Am. Ceram. Soc. 79, 1996): the work of
//! sintering `Θ(t) = ∫ exp(−Q/RT)/T dt` over a program fixes the densification progress
//! `Ψ = 1/(1 + exp(−(ln Θ − a)/b))` from the brown to full density, `ρ = ρ_b + (1 − ρ_b)·Ψ`,
//! whatever the path (ramp, dwell, peak) that accumulated Θ.

use super::super::debinding::GAS_CONSTANT_J_PER_MOL_K;
use super::super::material::SinteringParams;
use super::super::program::{FurnaceProgram, Timeline};

/// Brown (after pre-sintering) and reference (after the reference sintering) relative densities
/// of the hollow calibration cuboid: the green alumina fraction (SPEC §2) divided by the volume
/// ratios of its measured stage shrinkages.
pub fn reference_densities(s: &SinteringParams) -> (f64, f64) {
    let h = &s.hollow;
    let vol = |ld: f64, pd: f64| (1.0 - ld / 100.0).powi(2) * (1.0 - pd / 100.0);
    let brown = s.green_solid_fraction / vol(h.presinter_ld_pct, h.presinter_pd_pct);
    let reference = brown / vol(h.sinter_ld_pct, h.sinter_pd_pct);
    (brown, reference)
}

/// Densification progress of the reference program, from [`reference_densities`].
pub fn reference_progress(s: &SinteringParams) -> f64 {
    let (b, r) = reference_densities(s);
    (r - b) / (1.0 - b)
}

/// Master-sintering-curve progress at `ln_theta`.
pub fn msc_progress(s: &SinteringParams, ln_theta: f64) -> f64 {
    let z = (ln_theta - s.msc_ln_theta_mid) / s.msc_width;
    1.0 / (1.0 + (-z).exp())
}

/// Densification strain relative to the reference program's, `ln(ρ/ρ_b)/ln(ρ_ref/ρ_b)` (1 on
/// the reference program; the calibration's linear strains are scaled by it).
pub fn densification_scale(s: &SinteringParams, progress: f64) -> f64 {
    let (rho_b, rho_ref) = reference_densities(s);
    let rho = rho_b + (1.0 - rho_b) * progress;
    ((rho / rho_b).ln() / (rho_ref / rho_b).ln()).max(0.0)
}

/// Five-point Gauss–Legendre nodes and weights on [−1, 1].
const GL5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Cumulative work of sintering Θ (s/K) at each of `times` (sorted, piece boundaries among
/// them so that no interval straddles a change of temperature law), and the number of
/// integrand evaluations.
pub fn theta_series(timeline: &Timeline, times: &[f64], q_j_per_mol: f64) -> (Vec<f64>, usize) {
    let q_over_r = q_j_per_mol / GAS_CONSTANT_J_PER_MOL_K;
    let mut theta = Vec::with_capacity(times.len());
    let mut acc = 0.0;
    let mut evals = 0;
    let mut prev = times.first().copied().unwrap_or(0.0);
    for &t in times {
        if t > prev {
            let piece = timeline.piece_at(0.5 * (prev + t));
            let half = 0.5 * (t - prev);
            let mid = 0.5 * (t + prev);
            for (x, w) in GL5 {
                let temp = piece.temp_k(mid + half * x);
                acc += w * half * (-q_over_r / temp).exp() / temp;
            }
            evals += GL5.len();
        }
        theta.push(acc);
        prev = t;
    }
    (theta, evals)
}

/// Intervals per program piece of [`ln_theta_end`].
pub const THETA_INTERVALS_PER_PIECE: usize = 400;

/// ln Θ at the end of a program ([`THETA_INTERVALS_PER_PIECE`] Gauss–Legendre intervals per
/// piece) and the integrand evaluations it took.
pub fn ln_theta_end_counted(program: &FurnaceProgram, q_kj_per_mol: f64) -> (f64, usize) {
    let tl = program.timeline();
    let mut times = Vec::new();
    for p in &tl.pieces {
        for k in 0..=THETA_INTERVALS_PER_PIECE {
            times.push(p.t0_s + (p.t1_s - p.t0_s) * k as f64 / THETA_INTERVALS_PER_PIECE as f64);
        }
    }
    times.dedup();
    let (th, evals) = theta_series(&tl, &times, q_kj_per_mol * 1e3);
    (th.last().copied().unwrap_or(0.0).ln(), evals)
}

/// ln Θ at the end of a program.
pub fn ln_theta_end(program: &FurnaceProgram, q_kj_per_mol: f64) -> f64 {
    ln_theta_end_counted(program, q_kj_per_mol).0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::thermal::ThermalMaterial;
    use crate::thermal::program::KELVIN_OFFSET;

    #[test]
    fn reference_densities_follow_spec_green_fraction_and_hollow_table() {
        let m = ThermalMaterial::study();
        let (b, r) = reference_densities(&m.sintering);
        // 0.50 / ((1 − 0.0131)²(1 − 0.012)) = 0.5196; ÷ ((1 − 0.161)²(1 − 0.185)) = 0.906
        assert!((b - 0.5196).abs() < 5e-4, "{b}");
        assert!((r - 0.9058).abs() < 2e-3, "{r}");
        assert!(
            (densification_scale(&m.sintering, reference_progress(&m.sintering)) - 1.0).abs()
                < 1e-12
        );
    }

    #[test]
    fn theta_of_an_isothermal_hold_is_exact() {
        // A dwell: Θ = t·exp(−Q/RT)/T exactly.
        let p = FurnaceProgram::from_toml_str(
            "name = \"x\"\nroom_temp_c = 25.0\nstart_temp_c = 1500.0\n[[stage]]\nname = \"d\"\n[[stage.segment]]\nkind = \"dwell\"\ntime_min = 60.0\n",
            "t",
        )
        .unwrap();
        let t = 1500.0 + KELVIN_OFFSET;
        let q = 600e3;
        let exact = 3600.0 * (-q / (GAS_CONSTANT_J_PER_MOL_K * t)).exp() / t;
        assert!((ln_theta_end(&p, 600.0) - exact.ln()).abs() < 1e-9);
    }
}
