//! Pre-compensation: the part to print so that it sinters to the nominal shape.
//!
//! - **affine** ([`affine`]): SPEC §3's scaling by `1/(1 − s_LD)` in the layer plane and
//!   `1/(1 − s_PD)` along the print direction. With a local prediction, `s` are the predicted
//!   changes of the nominal print's bounding box; a uniform scale cannot undo shrinkage that
//!   differs from region to region, and what is left is reported as the residual distortion.
//! - **predistort** ([`predistort`]): the inverse of the predicted displacement field applied to
//!   the mesh (what metal binder-jetting tools do), iterated — re-slice, re-solve, re-invert —
//!   until the predicted sintered surface matches the nominal within a tolerance.
//!
//! The residual distortion is the largest deviation of the predicted sintered surface from the
//! nominal one after a best-fit rigid alignment ([`deviation`]). Vertices move, the topology
//! does not: a watertight input gives a watertight output (checked, with any folded triangle
//! counted).

pub mod affine;
pub mod deviation;
pub mod predistort;

pub use affine::{
    Compensation, anchor, compensate, compensate_totals, extents, parse_pd, pd_unit, scale_map,
    sintered,
};
pub use deviation::{Deviation, deviation, inverted_triangles};
pub use predistort::{LocalCompensation, LocalCompensationRun, PredistortReport, compensate_local};

use serde::{Deserialize, Serialize};

/// Which compensation to make.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum CompensationMode {
    /// One scale factor in the layer plane and one along PD (SPEC §3's pre-compensation).
    Affine,
    /// The inverse of the predicted displacement field, iterated to a tolerance.
    #[default]
    Predistort,
}

impl CompensationMode {
    pub fn name(self) -> &'static str {
        match self {
            CompensationMode::Affine => "affine",
            CompensationMode::Predistort => "predistort",
        }
    }
}

/// Settings of a local compensation.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CompensationSettings {
    pub mode: CompensationMode,
    /// Pre-distortion stops when the predicted sintered surface is within this of the nominal,
    /// mm.
    pub tolerance_mm: f64,
    /// ... or after this many re-slice/re-solve rounds.
    pub max_rounds: usize,
}

/// Default pre-distortion tolerance, mm: a tenth of the 0.2 mm a consumer FDM printer holds on
/// a 20 mm part, and above the field's own resolution (docs/thermal.md, the cell-size table).
pub const DEFAULT_TOLERANCE_MM: f64 = 0.02;
/// Default largest number of pre-distortion rounds.
pub const DEFAULT_MAX_ROUNDS: usize = 4;

impl Default for CompensationSettings {
    fn default() -> Self {
        CompensationSettings {
            mode: CompensationMode::Predistort,
            tolerance_mm: DEFAULT_TOLERANCE_MM,
            max_rounds: DEFAULT_MAX_ROUNDS,
        }
    }
}
