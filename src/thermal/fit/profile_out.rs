//! The fitted numbers written out as material-profile text.

use super::SinterFit;
use crate::thermal::material::DebindingParams;


/// Renders the fitted numbers as the profile lines to paste (keys of `[debinding]` and
/// `[sintering]` that the fit owns).
pub fn render_profile_lines(d: &DebindingParams, s: Option<&SinterFit>) -> String {
    let mut out = String::from("[debinding]\n");
    out += &format!(
        "diffusivity_mm2_per_min = {:.6e}\n",
        d.diffusivity_mm2_per_min
    );
    out += &format!("skin_depth_mm = {:.6e}\n", d.skin_depth_mm);
    out += &format!(
        "skin_oxidation_ln_a_per_s = {:.6}\n",
        d.skin_oxidation_ln_a_per_s
    );
    out += &format!(
        "skin_oxidation_activation_kj_per_mol = {:.4}\n",
        d.skin_oxidation_activation_kj_per_mol
    );
    out += &format!("pore_opening_ln_gain = {:.6}\n", d.pore_opening_ln_gain);
    out += &format!(
        "powder_bed_wicking_mm2_per_min = {:.6e}\n",
        d.powder_bed_wicking_mm2_per_min
    );
    out += &format!(
        "defect_critical_trapped_gas_pct = {:.6}\n",
        d.defect_critical_trapped_gas_pct
    );
    for c in &d.components {
        out += &format!(
            "# [[debinding.component]] '{}'\nln_a_per_s = {:.6}\nactivation_kj_per_mol = {:.4}\nmobility = {:.4e}\n",
            c.name, c.ln_a_per_s, c.activation_kj_per_mol, c.mobility
        );
    }
    if let Some(s) = s {
        out += "[sintering]\n";
        out += &format!("msc_ln_theta_mid = {:.6}\n", s.msc_ln_theta_mid);
        out += &format!("msc_width = {:.6}\n", s.msc_width);
        out += &format!("msc_ln_theta_reference = {:.6}\n", s.ln_theta_reference);
    }
    out
}
