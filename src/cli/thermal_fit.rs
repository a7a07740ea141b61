//! `aggfab thermal --fit`: the calibration routine. Prints the fitted material profile — the
//! profile it started from with the fitted keys replaced, comments kept — preceded by the SPEC
//! facts as TOML comments, so that `aggfab thermal --fit > new.toml` is a profile.

use aggfab::thermal::{self, DebindSettings, FurnaceProgram, ThermalMaterial};
use aggfab::{Error, Result};
use std::path::Path;

#[derive(serde::Serialize)]
struct FitOutput {
    debinding: thermal::fit::DebindFit,
    sintering: thermal::fit::SinterFit,
    /// The fitted material profile (TOML).
    profile_toml: String,
    /// The lines of the profile the fit changed.
    changed_lines: String,
}

pub fn run_fit(
    material: &ThermalMaterial,
    material_path: Option<&Path>,
    settings: &DebindSettings,
    json: bool,
) -> Result<()> {
    let original = match material_path {
        Some(p) => std::fs::read_to_string(p).map_err(|e| Error::unreadable(p, &e))?,
        None => thermal::material::STUDY_MATERIAL_TOML.to_string(),
    };
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message("fitting [debinding] on SPEC §3");
    let deb = thermal::fit::fit_debinding(material, settings, 3000, &mut |e, f| {
        bar.set_message(format!(
            "fitting [debinding]: {e} evaluations, objective {f:.4}"
        ));
        bar.tick();
    })?;
    bar.set_message("fitting [sintering]");
    let mut fitted = material.clone();
    fitted.debinding = deb.params.clone();
    let sin = thermal::fit::fit_sintering(&fitted, &FurnaceProgram::study())?;
    bar.finish_and_clear();
    let profile = thermal::fit::updated_profile(&original, &deb.params, Some(&sin))?;
    let changed = thermal::fit::changed_lines(&original, &profile);
    if json {
        return super::print_json(&FitOutput {
            debinding: deb,
            sintering: sin,
            profile_toml: profile,
            changed_lines: changed,
        });
    }
    outln!(
        "# aggfab thermal --fit: debinding objective {:.4} after {} evaluations (Σ squared residuals / tolerance)",
        deb.objective,
        deb.evaluations
    );
    outln!(
        "# {:<38} {:>9} {:>9} {:>7}  {:<9} ok",
        "fact",
        "SPEC",
        "model",
        "tol",
        "role"
    );
    for f in deb.facts.iter().chain(&sin.facts) {
        outln!(
            "# {:<38} {:>9.3} {:>9.3} {:>7.3}  {:<9} {}",
            f.key,
            f.spec,
            f.model,
            f.tolerance,
            format!("{:?}", f.role).to_lowercase(),
            if f.ok { "yes" } else { "NO" }
        );
    }
    let c = &deb.defect;
    outln!(
        "# defect threshold: optimised/hollow {:.2} %, optimised/100 % infill {:.2} %, 5 °C/min/hollow {:.2} % → c_crit {:.2} %",
        c.optimised_hollow_pct,
        c.optimised_full_pct,
        c.tga_hollow_pct,
        c.critical_pct
    );
    outln!("# changed:");
    for l in changed.lines() {
        outln!("#   {l}");
    }
    outln!("# The fitted material profile follows (save this output as the new profile).\n");
    outln!("{profile}");
    Ok(())
}
