//! What the speed/accuracy word ([`Fidelity`]) sets in a DEM scene.
//!
//! `paper` runs the profile as written (the SPEC values); `standard` takes SPEC's own rule
//! dt = tcol/20 instead of the fixed dt; `fast` takes dt = tcol/10, stops settling at 10× the
//! kinetic energy and after half the time (and [`Fidelity::count_scale`] halves the body
//! count for callers that pick counts). The measured trade is in docs/dem.md.

use super::profile::SceneConfig;
use crate::fidelity::Fidelity;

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
                if let Some(p) = self.pour_mut() {
                    p.settle_ke_per_body_j *= 10.0;
                    p.settle_max_s *= 0.5;
                    p.settle_min_s *= 0.5;
                }
            }
        }
    }
}
