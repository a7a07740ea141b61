//! What `--fidelity fast|standard|paper` means for the flow: the cell size, in cells per
//! smallest capsule diameter, and the flux tolerance. The measured trade (k and wall time
//! against dx, with a Richardson estimate of the converged k) is in docs/flow.md.

use crate::dem::Fidelity;
use serde::Serialize;

/// One preset.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FlowPreset {
    pub fidelity: Fidelity,
    /// Cells across the smallest capsule diameter.
    pub cells_per_dp: f64,
    /// Flux tolerance of the convergence test.
    pub tolerance: f64,
    /// Iteration cap.
    pub max_iterations: u64,
    /// One sentence on what the preset trades.
    pub trade: &'static str,
}

impl FlowPreset {
    pub fn of(f: Fidelity) -> FlowPreset {
        match f {
            Fidelity::Fast => FlowPreset {
                fidelity: f,
                cells_per_dp: 4.0,
                tolerance: 1e-3,
                max_iterations: 20_000,
                trade: "fast: 4 cells per smallest capsule diameter, flux tolerance 1e-3",
            },
            Fidelity::Standard => FlowPreset {
                fidelity: f,
                cells_per_dp: 8.0,
                tolerance: 1e-4,
                max_iterations: 100_000,
                trade: "standard: 8 cells per smallest capsule diameter, flux tolerance 1e-4",
            },
            Fidelity::Paper => FlowPreset {
                fidelity: f,
                cells_per_dp: 30.0,
                tolerance: 1e-5,
                max_iterations: 1_000_000,
                trade: "paper: 30 cells per smallest capsule diameter (the study's 133 µm on its 4 mm tetrapod arms), flux tolerance 1e-5",
            },
        }
    }
}
