//! What the speed/accuracy word ([`Fidelity`]) sets in a DEM scene.
//!
//! `paper` runs the profile as written (the SPEC values); `standard` takes SPEC's own rule
//! dt = tcol/20 instead of the fixed dt; `fast` takes dt = tcol/10 with the half-step velocity
//! in its dashpots (stable to twice the damping rate of the predicted one), stops settling at
//! 10× the kinetic energy and after half the time, and releases a compression's lattice whole (and
//! [`Fidelity::count_scale`] halves the body count for callers that pick counts). The
//! measured trade is in docs/dem.md.

use super::profile::SceneConfig;
use crate::dem::sim::DashpotVelocity;
use crate::fidelity::Fidelity;

/// An impact allowance no lattice reaches: the lattice is released whole (SPEC's protocol).
pub const WHOLE_LATTICE_ALLOWANCE_DP: f64 = 1e9;

impl SceneConfig {
    /// The scene with the preset applied (call it before flags that override single keys).
    pub fn with_preset(&self, f: Fidelity) -> SceneConfig {
        let mut c = self.clone();
        c.apply_preset(f);
        c
    }

    /// Applies the preset to the scene.
    pub fn apply_preset(&mut self, f: Fidelity) {
        match f {
            Fidelity::Paper => {}
            Fidelity::Standard => {
                self.time.dt_s = None;
                self.time.tcol_steps = 20.0;
            }
            Fidelity::Fast => {
                self.time.dt_s = None;
                self.time.tcol_steps = 10.0;
                // At tcol/10 the predicted velocity's dashpots pass their stability limit
                // where many contacts damp a light body (a bed of stars under the piston
                // never came to rest): the half step is stable to twice the rate.
                self.time.dashpot_velocity = DashpotVelocity::HalfStep;
                // Screening keeps SPEC's whole lattice (as before the staged release): the
                // default scene's 9.5 m lattice of sintered tetrahedra runs whole in seconds
                // and staged many times slower; standard and paper stage tall lattices.
                if let Some(c) = self.compress_mut() {
                    c.release_impact_overlap_dp = WHOLE_LATTICE_ALLOWANCE_DP;
                }
                if let Some(p) = self.pour_mut() {
                    p.settle_ke_per_body_j *= 10.0;
                    p.settle_max_s *= 0.5;
                    p.settle_min_s *= 0.5;
                }
            }
        }
    }
}
