//! Fidelity presets: one word that sets every stage's speed/accuracy knob coherently.
//!
//! The numbers behind each choice are the measured tables of the stages
//! (docs/geometry-resolution.md, docs/slicer.md, docs/thermal.md, docs/dem.md, docs/flow.md).

use super::scene::Fidelity;
use crate::geometry::Resolution;
use crate::thermal;

/// What a fidelity means for each stage.
#[derive(Clone, Copy, Debug)]
pub struct Preset {
    pub fidelity: Fidelity,
    /// Geometry quadrature and mesh.
    pub geometry: Resolution,
    /// Shrinkage model: auto (the table on the calibrated program, the sintering curve on any
    /// other) or the sintering curve throughout.
    pub thermal: thermal::ShrinkageModel,
    /// DEM and packing size (the bridge's preset).
    pub dem: crate::dem::Fidelity,
    /// Particle stresses of the verdict: frame model, or FE for the worst (issue 12).
    pub strength: crate::dem_bridge::strength::StrengthModel,
    /// Flow: cells per smallest capsule diameter and flux tolerance (`flow::presets`).
    pub flow: crate::dem::Fidelity,
    /// One sentence on what the preset trades.
    pub trade: &'static str,
}

impl Preset {
    pub fn of(f: Fidelity) -> Preset {
        match f {
            Fidelity::Fast => Preset {
                fidelity: f,
                geometry: Resolution::Coarse,
                thermal: thermal::ShrinkageModel::Auto,
                dem: crate::dem::Fidelity::Fast,
                strength: crate::dem_bridge::strength::StrengthModel::Fast,
                flow: crate::dem::Fidelity::Fast,
                trade: "fast: coarse geometry (metrics within 1e-4, mesh volume within ~1 %), shrinkage model auto (the calibration table on its own program, no sintering kinetics; the master sintering curve on any other), DEM fast preset (4 L cylinder filled to 1 D, dt = tcol/10, short settling), frame-model particle stresses, flow at 4 cells per capsule diameter to a flux tolerance of 1e-3",
            },
            Fidelity::Standard => Preset {
                fidelity: f,
                geometry: Resolution::Standard,
                thermal: thermal::ShrinkageModel::Kinetic,
                dem: crate::dem::Fidelity::Standard,
                strength: crate::dem_bridge::strength::StrengthModel::Fast,
                flow: crate::dem::Fidelity::Standard,
                trade: "standard: standard geometry (metrics within 1e-5, mesh volume within ~0.7 %), master-sintering-curve shrinkage over the program, DEM standard preset (6 L cylinder filled to 1.5 D, dt = tcol/20), frame-model particle stresses, flow at 8 cells per capsule diameter to 1e-4",
            },
            Fidelity::Paper => Preset {
                fidelity: f,
                geometry: Resolution::Fine,
                thermal: thermal::ShrinkageModel::Kinetic,
                dem: crate::dem::Fidelity::Paper,
                strength: crate::dem_bridge::strength::StrengthModel::Paper,
                flow: crate::dem::Fidelity::Paper,
                trade: "paper: fine geometry (metrics within 1e-6, mesh volume within ~0.2 %), master-sintering-curve shrinkage, DEM at the study's size and time step (10 L cylinder filled to 2 D, SPEC dt), FE stresses of the 10 worst particles, flow at 30 cells per capsule diameter to 1e-5",
            },
        }
    }
}
