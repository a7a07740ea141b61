//! The study's correlations and the fluid (SPEC §4, §4b): one home for each formula.

/// Water as the study ran it: density, kg/m³ (SPEC §4b).
pub const WATER_DENSITY_KG_M3: f64 = 1000.0;

/// Water's kinematic viscosity, m²/s (SPEC §4b).
pub const WATER_VISCOSITY_M2_S: f64 = 1e-6;

/// The study's mean inlet velocity, m/s (SPEC §4b: 0.05 mm/s, Re ≈ 5 on the 100 mm cylinder):
/// the operating point at which aggfab quotes pressure drops and Reynolds numbers.
pub const STUDY_VELOCITY_M_S: f64 = 0.05e-3;

/// One darcy in m² (9.869233e-13, the permeability passing 1 cm³/s of a 1 cP fluid through
/// 1 cm² under 1 atm/cm).
pub const DARCY_M2: f64 = 9.869_233e-13;

/// Carman–Kozeny permeability (SPEC §4), m²: `k = Ψ² dp² ε³ / (150 (1 − ε)²)` with `dp` the
/// volume-equivalent diameter. An estimate: the correlation is for random packings of
/// near-spheres.
pub fn carman_kozeny_m2(sphericity: f64, equivalent_diameter_m: f64, porosity: f64) -> f64 {
    sphericity * sphericity * equivalent_diameter_m * equivalent_diameter_m * porosity.powi(3)
        / (150.0 * (1.0 - porosity).powi(2))
}

/// Geometric tortuosity correlation of SPEC §4: `τ = 1 − 1.5 ln ε`.
pub fn tortuosity_correlation(porosity: f64) -> f64 {
    1.0 - 1.5 * porosity.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carman_kozeny_matches_the_formula_for_spheres() {
        // ε = 0.4, dp = 1 mm, Ψ = 1: k = 1e-6 · 0.064 / (150 · 0.36) = 1.185e-9 m².
        let k = carman_kozeny_m2(1.0, 1e-3, 0.4);
        assert!((k / 1.185_185e-9 - 1.0).abs() < 1e-5, "{k}");
        assert!((tortuosity_correlation(0.4) - (1.0 - 1.5 * 0.4f64.ln())).abs() < 1e-15);
        assert!(tortuosity_correlation(1.0) == 1.0);
    }
}
