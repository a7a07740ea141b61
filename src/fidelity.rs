//! The one speed/accuracy word shared by every stage: `fast`, `standard`, `paper`.
//!
//! The same three words mean the same thing on every subcommand and in a scene file:
//! - `paper`: the study's set-up as SPEC gives it (its time steps, bed sizes, resolutions): the
//!   reference the other two are measured against;
//! - `standard`: the default of the single-stage commands that judge a design (`validate`,
//!   `flow`): SPEC's own accuracy rules (dt = tcol/20, a 200 mm bed) at a fraction of the cost;
//! - `fast`: a screening run (the embedded default scene, sweeps): coarser steps and smaller
//!   beds, its deviation from `paper` measured in the docs of each stage.
//! What each word sets in a stage is documented where the stage applies it
//! ([`crate::dem::scene::SceneConfig::apply_preset`], [`crate::pipeline::presets::Preset`],
//! [`crate::dem_bridge::validate::BridgePreset`]).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The speed/accuracy preset (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Fidelity {
    Fast,
    Standard,
    Paper,
}

impl Fidelity {
    pub const ALL: [Fidelity; 3] = [Fidelity::Fast, Fidelity::Standard, Fidelity::Paper];

    pub fn name(self) -> &'static str {
        match self {
            Fidelity::Fast => "fast",
            Fidelity::Standard => "standard",
            Fidelity::Paper => "paper",
        }
    }

    /// Scale for body counts chosen by a caller (the pipeline); explicit counts are kept.
    pub fn count_scale(self) -> f64 {
        match self {
            Fidelity::Fast => 0.5,
            _ => 1.0,
        }
    }
}

impl std::fmt::Display for Fidelity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Fidelity {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "fast" => Ok(Fidelity::Fast),
            "standard" => Ok(Fidelity::Standard),
            "paper" => Ok(Fidelity::Paper),
            _ => Err(Error::input(
                "--fidelity",
                format!("unknown fidelity '{s}'"),
                "use fast, standard or paper",
            )),
        }
    }
}
