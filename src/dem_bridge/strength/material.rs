//! The `[strength]` section of a material profile: Weibull statistics of the sintered, printed
//! material, its elastic constants and density, the powder-bed factor and the allowed share of
//! broken particles (SPEC §5, issue 12).
//!
//! The strength of a brittle ceramic is statistical (SPEC §5):
//! `P_f = 1 − exp(−∫ (σ_t/σ_0)^m dV / V_0)`. A profile gives the Weibull modulus `m` and a
//! characteristic strength (63.2 % failure) measured in a stated test, whose effective volume
//! `V_0` follows from the test geometry and `m` ([`StrengthTest::effective_volume_mm3`]): the
//! characteristic strength of a test *is* σ_0 at that test's effective volume.
//!
//! Migration from the averaged-stress verdict: `strength_mpa`, `strength_source`,
//! `powder_bed_factor` and `sintered_density_kg_per_m3` keep their names and meaning;
//! `required_safety_factor` is replaced by `allowed_broken_fraction`, and a profile without
//! Weibull data is refused with a message that says what to add.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The flexural or tensile test the characteristic strength was measured in.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StrengthTest {
    /// `3-point`, `4-point` (loads at the inner span), or `effective-volume` (give
    /// `effective_volume_mm3` directly, e.g. from a uniaxial test's gauge volume).
    pub kind: String,
    /// Flexure: outer (support) span, mm.
    #[serde(default)]
    pub outer_span_mm: Option<f64>,
    /// 4-point flexure: inner (loading) span, mm.
    #[serde(default)]
    pub inner_span_mm: Option<f64>,
    /// Flexure: bar width and height (in the load direction), mm.
    #[serde(default)]
    pub width_mm: Option<f64>,
    #[serde(default)]
    pub height_mm: Option<f64>,
    /// `effective-volume`: the test's effective volume, mm³.
    #[serde(default)]
    pub effective_volume_mm3: Option<f64>,
    /// Where the test geometry comes from.
    pub source: String,
}

impl StrengthTest {
    /// Weibull effective volume of the test at modulus `m`, mm³.
    ///
    /// Rectangular bars in flexure (Quinn, J. Am. Ceram. Soc. 86 (2003) 508, eq. 4–5):
    /// 3-point `V_eff = b h L / (2 (m+1)²)`; 4-point `V_eff = b h L (m L_i/L + 1) / (2 (m+1)²)`.
    pub fn effective_volume_mm3(&self, m: f64, origin: &str) -> Result<f64> {
        let key = |k: &str| format!("{origin}: [strength.test] {k}");
        let need = |v: Option<f64>, k: &str| -> Result<f64> {
            let v = v.ok_or_else(|| {
                Error::input(
                    key(k),
                    format!("missing for a {} test", self.kind),
                    format!("give {k}"),
                )
            })?;
            crate::error::require_positive(&key(k), v, "mm")
        };
        match self.kind.as_str() {
            "3-point" => {
                let (l, b, h) = (
                    need(self.outer_span_mm, "outer_span_mm")?,
                    need(self.width_mm, "width_mm")?,
                    need(self.height_mm, "height_mm")?,
                );
                Ok(b * h * l / (2.0 * (m + 1.0).powi(2)))
            }
            "4-point" => {
                let (l, li, b, h) = (
                    need(self.outer_span_mm, "outer_span_mm")?,
                    need(self.inner_span_mm, "inner_span_mm")?,
                    need(self.width_mm, "width_mm")?,
                    need(self.height_mm, "height_mm")?,
                );
                if li >= l {
                    return Err(Error::input(
                        key("inner_span_mm"),
                        format!("{li} mm is not shorter than the outer span {l} mm"),
                        "give the loading span inside the support span",
                    ));
                }
                Ok(b * h * l * (m * li / l + 1.0) / (2.0 * (m + 1.0).powi(2)))
            }
            "effective-volume" => {
                let v = self.effective_volume_mm3.ok_or_else(|| {
                    Error::input(
                        key("effective_volume_mm3"),
                        "missing for an effective-volume test",
                        "give effective_volume_mm3",
                    )
                })?;
                crate::error::require_positive(&key("effective_volume_mm3"), v, "mm³")
            }
            other => Err(Error::input(
                key("kind"),
                format!("unknown test kind '{other}'"),
                "use 3-point, 4-point or effective-volume",
            )),
        }
    }
}

/// The `[strength]` section. Every number carries its source; assumed values say so.
///
/// Invariants after [`StrengthProfile::validate`]: all numbers finite and positive,
/// `weibull_modulus > 0`, `0 < poissons_ratio < 0.5`, `0 < allowed_broken_fraction < 1`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StrengthProfile {
    /// Characteristic strength σ_θ (63.2 % failure) of the sintered printed material, air-debound,
    /// in the test [`StrengthProfile::test`], MPa.
    pub strength_mpa: f64,
    pub strength_source: String,
    /// Weibull modulus m, dimensionless. `None` only in an old profile (refused with a migration
    /// message).
    #[serde(default)]
    pub weibull_modulus: Option<f64>,
    #[serde(default)]
    pub weibull_modulus_source: Option<String>,
    /// The test that measured `strength_mpa` (gives V_0).
    #[serde(default)]
    pub test: Option<StrengthTest>,
    /// Strength multiplier for parts debound in a powder bed (SPEC §5: 2): σ_0 × factor.
    pub powder_bed_factor: f64,
    #[serde(default)]
    pub powder_bed_source: Option<String>,
    /// Density of the sintered material, kg/m³ (mass of the DEM bodies).
    pub sintered_density_kg_per_m3: f64,
    /// Young's modulus, GPa, and Poisson's ratio of the sintered material (the FE and frame
    /// models; Hertz contact).
    #[serde(default)]
    pub youngs_modulus_gpa: Option<f64>,
    #[serde(default)]
    pub poissons_ratio: Option<f64>,
    /// Source of the elastic constants and the density.
    #[serde(default)]
    pub elastic_source: Option<String>,
    /// The verdict passes when the expected share of broken particles at the design load is
    /// below this.
    #[serde(default)]
    pub allowed_broken_fraction: Option<f64>,
    #[serde(default)]
    pub allowed_broken_fraction_source: Option<String>,
    /// Removed (the averaged-stress verdict's criterion): present only in old profiles, refused.
    #[serde(default, skip_serializing)]
    pub required_safety_factor: Option<f64>,
}

/// The Weibull and elastic numbers a strength computation needs, resolved from a profile.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Material {
    pub weibull_modulus: f64,
    /// σ_0 (the powder-bed factor applied where the parts were debound in a bed), MPa.
    pub sigma0_mpa: f64,
    /// V_0: the effective volume of the test at `weibull_modulus`, mm³.
    pub v0_mm3: f64,
    pub youngs_modulus_mpa: f64,
    pub poissons_ratio: f64,
    pub density_kg_per_m3: f64,
    pub powder_bed: bool,
}

const MIGRATION_FIX: &str = "the verdict is now a Weibull failure probability of each particle's local stress (issue 12): add weibull_modulus, weibull_modulus_source, a [strength.test] table (kind, spans and bar size, source), youngs_modulus_gpa, poissons_ratio, elastic_source, powder_bed_source, allowed_broken_fraction and allowed_broken_fraction_source (see profiles/material/alumina-eva-50.toml and docs/strength.md)";

impl StrengthProfile {
    /// Reads and checks the `[strength]` section of a material profile file.
    pub fn from_file(path: &std::path::Path) -> Result<StrengthProfile> {
        let origin = path.display().to_string();
        let table = crate::profile::load_table(path)?;
        crate::profile::check_sections(&table, &crate::profile::MATERIAL_SECTIONS, &origin)?;
        let s: StrengthProfile = crate::profile::section(&table, "strength", &origin)?
            .ok_or_else(|| Error::input(&origin, "no [strength] section", MIGRATION_FIX))?;
        s.validate(&origin)?;
        Ok(s)
    }

    /// Range checks, then the migration checks, each naming its key.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let key = |k: &str| format!("{origin}: [strength] {k}");
        crate::error::require_positive(&key("strength_mpa"), self.strength_mpa, "MPa")?;
        crate::error::require_positive(
            &key("powder_bed_factor"),
            self.powder_bed_factor,
            "(a factor)",
        )?;
        crate::error::require_positive(
            &key("sintered_density_kg_per_m3"),
            self.sintered_density_kg_per_m3,
            "kg/m³",
        )?;
        if self.strength_source.trim().is_empty() {
            return Err(Error::input(
                key("strength_source"),
                "is empty",
                "say where the strength comes from",
            ));
        }
        if self.required_safety_factor.is_some() {
            return Err(Error::input(
                key("required_safety_factor"),
                "is no longer read: the verdict passes when the expected share of broken particles is below allowed_broken_fraction",
                MIGRATION_FIX,
            ));
        }
        let m = self.weibull_modulus.ok_or_else(|| {
            Error::input(
                key("weibull_modulus"),
                "missing: the profile has no Weibull data",
                MIGRATION_FIX,
            )
        })?;
        if !m.is_finite() || m <= 0.0 {
            return Err(Error::input(
                key("weibull_modulus"),
                format!("{m} is not a positive number"),
                "give the Weibull modulus m > 0 (technical alumina: 8–12, SPEC §5)",
            ));
        }
        let test = self.test.as_ref().ok_or_else(|| {
            Error::input(
                format!("{origin}: [strength.test]"),
                "missing: the test that measured strength_mpa sets the Weibull reference volume V_0",
                MIGRATION_FIX,
            )
        })?;
        test.effective_volume_mm3(m, origin)?;
        let e = self
            .youngs_modulus_gpa
            .ok_or_else(|| Error::input(key("youngs_modulus_gpa"), "missing", MIGRATION_FIX))?;
        crate::error::require_positive(&key("youngs_modulus_gpa"), e, "GPa")?;
        let nu = self
            .poissons_ratio
            .ok_or_else(|| Error::input(key("poissons_ratio"), "missing", MIGRATION_FIX))?;
        if !(nu > 0.0 && nu < 0.5) {
            return Err(Error::input(
                key("poissons_ratio"),
                format!("{nu} is outside (0, 0.5)"),
                "give Poisson's ratio of the sintered material (alumina: 0.22–0.24)",
            ));
        }
        let f = self.allowed_broken_fraction.ok_or_else(|| {
            Error::input(key("allowed_broken_fraction"), "missing", MIGRATION_FIX)
        })?;
        if !(f > 0.0 && f < 1.0) {
            return Err(Error::input(
                key("allowed_broken_fraction"),
                format!("{f} is outside (0, 1)"),
                "give the share of particles allowed to break at the design load, e.g. 0.001",
            ));
        }
        for (k, v) in [
            ("weibull_modulus_source", &self.weibull_modulus_source),
            ("powder_bed_source", &self.powder_bed_source),
            ("elastic_source", &self.elastic_source),
            (
                "allowed_broken_fraction_source",
                &self.allowed_broken_fraction_source,
            ),
            ("test.source", &Some(test.source.clone())),
        ] {
            if v.as_deref().is_none_or(|s| s.trim().is_empty()) {
                return Err(Error::input(
                    key(k),
                    "missing or empty",
                    "say where the value comes from (mark assumed values as assumed)",
                ));
            }
        }
        Ok(())
    }

    /// The numbers of a validated profile (`validate` first), with the powder-bed factor
    /// applied to σ_0 when the parts were debound in a powder bed.
    pub fn material(&self, powder_bed: bool) -> Result<Material> {
        self.validate("material profile")?;
        let m = self.weibull_modulus.unwrap_or(f64::NAN);
        let v0 = self
            .test
            .as_ref()
            .map(|t| t.effective_volume_mm3(m, "material profile"))
            .transpose()?
            .unwrap_or(f64::NAN);
        Ok(Material {
            weibull_modulus: m,
            sigma0_mpa: self.strength_mpa
                * if powder_bed {
                    self.powder_bed_factor
                } else {
                    1.0
                },
            v0_mm3: v0,
            youngs_modulus_mpa: self.youngs_modulus_gpa.unwrap_or(f64::NAN) * 1e3,
            poissons_ratio: self.poissons_ratio.unwrap_or(f64::NAN),
            density_kg_per_m3: self.sintered_density_kg_per_m3,
            powder_bed,
        })
    }

    /// The allowed broken share of a validated profile.
    pub fn allowed_broken_fraction(&self) -> f64 {
        self.allowed_broken_fraction.unwrap_or(f64::NAN)
    }
}

/// The study feedstock's `[strength]` (profiles/material/alumina-eva-50.toml).
pub fn study_strength() -> StrengthProfile {
    let table = crate::profile::parse_table(
        crate::slicer::settings::DEFAULT_MATERIAL_PROFILE,
        "embedded material profile",
    )
    .expect("embedded profile parses");
    crate::profile::section::<StrengthProfile>(&table, "strength", "embedded material profile")
        .expect("embedded [strength] is valid")
        .expect("embedded material profile has a [strength] section")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_study_profile_is_valid_and_its_reference_volume_is_quinns() {
        let s = study_strength();
        s.validate("embedded").unwrap();
        let m = s.material(false).unwrap();
        // ASTM C1161 configuration B (b 4, h 3, L 40, Li 20 mm) at m = 10:
        // V_eff = 4·3·40·(10·0.5 + 1)/(2·11²) = 2880/242 = 11.90 mm³ (Quinn 2003, eq. 5).
        assert!((m.v0_mm3 - 2880.0 / 242.0).abs() < 1e-9, "{}", m.v0_mm3);
        let bed = s.material(true).unwrap();
        assert!((bed.sigma0_mpa / m.sigma0_mpa - s.powder_bed_factor).abs() < 1e-12);
    }

    #[test]
    fn three_point_effective_volume_is_quinns() {
        // b h L / (2 (m+1)²) with b 4, h 3, L 40, m 10: 480/242.
        let t = StrengthTest {
            kind: "3-point".into(),
            outer_span_mm: Some(40.0),
            inner_span_mm: None,
            width_mm: Some(4.0),
            height_mm: Some(3.0),
            effective_volume_mm3: None,
            source: "test".into(),
        };
        assert!((t.effective_volume_mm3(10.0, "t").unwrap() - 480.0 / 242.0).abs() < 1e-12);
    }

    #[test]
    fn old_profiles_and_bad_weibull_data_are_refused_with_the_key() {
        let mut s = study_strength();
        s.weibull_modulus = None;
        let e = s.validate("p").unwrap_err().to_string();
        assert!(
            e.contains("weibull_modulus") && e.contains("no Weibull data"),
            "{e}"
        );
        for m in [0.0, -3.0, f64::NAN] {
            s.weibull_modulus = Some(m);
            let e = s.validate("p").unwrap_err().to_string();
            assert!(e.contains("weibull_modulus"), "{e}");
        }
        let mut s = study_strength();
        s.required_safety_factor = Some(1.0);
        let e = s.validate("p").unwrap_err().to_string();
        assert!(e.contains("required_safety_factor") && e.contains("allowed_broken_fraction"));
        let mut s = study_strength();
        s.test = None;
        assert!(
            s.validate("p")
                .unwrap_err()
                .to_string()
                .contains("[strength.test]")
        );
        let mut s = study_strength();
        s.allowed_broken_fraction = Some(1.5);
        assert!(
            s.validate("p")
                .unwrap_err()
                .to_string()
                .contains("allowed_broken_fraction")
        );
    }
}
