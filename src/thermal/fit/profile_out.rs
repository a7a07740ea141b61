//! The fitted numbers written into the material profile: the profile's own text with the keys
//! the fit owns replaced (`toml_edit`, so every comment, section and unrelated key stays as it
//! was), ready to be saved as the new profile. The result parses as a material profile (tested).

use super::SinterFit;
use crate::error::{Error, Result};
use crate::thermal::material::{DebindingParams, ThermalMaterial};
use toml_edit::{DocumentMut, Item, TableLike, value};

/// Rounds to `digits` significant digits (the profile's precision; enough for the fit to
/// reproduce itself, `tests/it/thermal_calibration.rs`).
fn sig(v: f64, digits: usize) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    // Through the decimal text, so the value is the double the profile's text parses to.
    format!("{:.*e}", digits - 1, v).parse().unwrap_or(v)
}

fn set(doc: &mut DocumentMut, table: &str, key: &str, v: f64) -> Result<()> {
    let t = doc
        .get_mut(table)
        .and_then(Item::as_table_like_mut)
        .ok_or_else(|| missing(table))?;
    set_in(t, key, v);
    Ok(())
}

/// Sets `key` in `t`, keeping the key's own decoration (the comment lines above it) and the
/// value's by replacing only the value (`insert` would replace the key and drop its comments).
/// A value the text already holds is left as written (toml_edit would reformat `1.2e-5` as
/// `0.000012`), so only what the fit changed moves.
fn set_in(t: &mut dyn TableLike, key: &str, v: f64) {
    match t.get_mut(key) {
        Some(item) if item.as_float() == Some(v) => {}
        Some(item) => {
            let decor = item.as_value().map(|x| x.decor().clone());
            *item = value(v);
            if let (Some(d), Some(x)) = (decor, item.as_value_mut()) {
                *x.decor_mut() = d;
            }
        }
        None => {
            t.insert(key, value(v));
        }
    }
}

fn missing(what: &str) -> Error {
    Error::input(
        what,
        "the material profile has no such section to write the fit into",
        "start the fit from a complete material profile (profiles/material/alumina-eva-50.toml)",
    )
}

/// `profile_text` (the material profile the fit started from) with the fitted `[debinding]`
/// and `[sintering]` keys set.
pub fn updated_profile(
    profile_text: &str,
    d: &DebindingParams,
    s: Option<&SinterFit>,
) -> Result<String> {
    let mut doc: DocumentMut = profile_text.parse().map_err(|e| {
        Error::input(
            "material profile",
            format!("is not TOML ({e})"),
            "fix the profile's syntax",
        )
    })?;
    for (key, v) in [
        ("diffusivity_mm2_per_min", sig(d.diffusivity_mm2_per_min, 7)),
        ("skin_depth_mm", sig(d.skin_depth_mm, 7)),
        (
            "skin_oxidation_ln_a_per_s",
            sig(d.skin_oxidation_ln_a_per_s, 8),
        ),
        (
            "skin_oxidation_activation_kj_per_mol",
            d.skin_oxidation_activation_kj_per_mol,
        ),
        ("pore_opening_ln_gain", d.pore_opening_ln_gain),
        (
            "powder_bed_wicking_mm2_per_min",
            sig(d.powder_bed_wicking_mm2_per_min, 7),
        ),
        (
            "defect_critical_trapped_gas_pct",
            sig(d.defect_critical_trapped_gas_pct, 7),
        ),
    ] {
        set(&mut doc, "debinding", key, v)?;
    }
    let comps = doc
        .get_mut("debinding")
        .and_then(|t| t.get_mut("component"))
        .and_then(Item::as_array_of_tables_mut)
        .ok_or_else(|| missing("[[debinding.component]]"))?;
    if comps.len() != d.components.len() {
        return Err(Error::input(
            "[[debinding.component]]",
            format!(
                "the profile has {} components, the fit {}",
                comps.len(),
                d.components.len()
            ),
            "start the fit from the profile it is written into",
        ));
    }
    for (t, c) in comps.iter_mut().zip(&d.components) {
        for (key, v) in [
            ("ln_a_per_s", sig(c.ln_a_per_s, 8)),
            ("activation_kj_per_mol", c.activation_kj_per_mol),
            ("mobility", sig(c.mobility, 4)),
        ] {
            set_in(t, key, v);
        }
    }
    if let Some(s) = s {
        set(
            &mut doc,
            "sintering",
            "msc_ln_theta_mid",
            sig(s.msc_ln_theta_mid, 8),
        )?;
        set(&mut doc, "sintering", "msc_width", sig(s.msc_width, 7))?;
        set(
            &mut doc,
            "sintering",
            "msc_ln_theta_reference",
            sig(s.ln_theta_reference, 8),
        )?;
    }
    let text = doc.to_string();
    // What we print must load as a material profile.
    ThermalMaterial::from_toml_str(&text, "the fitted profile")?;
    Ok(text)
}

/// The lines of the profile the fit changed, for the terminal (`key = value` under their
/// section headers).
pub fn changed_lines(before: &str, after: &str) -> String {
    let mut section = String::new();
    let mut shown = String::new();
    let mut out = String::new();
    for (a, b) in before.lines().zip(after.lines()) {
        let t = b.trim_start();
        if t.starts_with('[') {
            section = t.to_string();
        }
        if a != b {
            if shown != section {
                out.push_str(&section);
                out.push('\n');
                shown = section.clone();
            }
            out.push_str(b);
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::thermal::material::STUDY_MATERIAL_TOML;

    #[test]
    fn profile_round_trips_with_comments_kept() {
        let m = ThermalMaterial::study();
        let mut d = m.debinding.clone();
        d.diffusivity_mm2_per_min = 2.5e-5;
        d.components[0].mobility = 1.234e5;
        let text = updated_profile(STUDY_MATERIAL_TOML, &d, None).unwrap();
        let back = ThermalMaterial::from_toml_str(&text, "t").unwrap();
        assert_eq!(back.debinding.diffusivity_mm2_per_min, 2.5e-5);
        assert_eq!(back.debinding.components[0].mobility, 1.234e5);
        // Every comment line survives, and nothing but the changed keys moves.
        let comments = |t: &str| {
            t.lines()
                .filter(|l| l.trim_start().starts_with('#'))
                .count()
        };
        assert_eq!(comments(&text), comments(STUDY_MATERIAL_TOML));
        let changed = changed_lines(STUDY_MATERIAL_TOML, &text);
        assert_eq!(
            changed.lines().filter(|l| !l.starts_with('[')).count(),
            2,
            "{changed}"
        );
        // Unchanged parameters write back the same text.
        let same = updated_profile(STUDY_MATERIAL_TOML, &m.debinding, None).unwrap();
        assert_eq!(
            ThermalMaterial::from_toml_str(&same, "t")
                .unwrap()
                .debinding,
            m.debinding
        );
    }
}
