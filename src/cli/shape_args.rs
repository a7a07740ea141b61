//! The shape flags shared by every subcommand that builds an aggregate (`shape`, `pack`,
//! `validate`, `strength`): one definition, one help text, flattened into each.

use aggfab::Result;
use aggfab::geometry::solve::CustomShapeFile;
use aggfab::geometry::{self, ShapeRequest};
use clap::Args;
use std::path::{Path, PathBuf};

/// The parameters of one aggregate besides its kind. Give any two of `--ar`, `--dp`,
/// `--volume`, `--sphericity` (and `--edge` for the tetrahedron); missing ones default to the
/// study's 733 mm³ and the kind's study AR.
#[derive(Args, Clone, Debug, Default)]
pub struct ShapeFlags {
    /// Capsule aspect ratio L/dp, L including both caps (>= 1); default: the kind's study AR
    #[arg(long, value_name = "L/DP")]
    pub ar: Option<f64>,
    /// Capsule diameter, mm; default: follows from the volume
    #[arg(long = "dp", value_name = "MM")]
    pub dp_mm: Option<f64>,
    /// Volume of one aggregate (the union of its capsules), mm³; default 733 (the study's)
    #[arg(long = "volume", value_name = "MM3")]
    pub volume_mm3: Option<f64>,
    /// Target sphericity in (0, 1] (solves for the AR); default: none
    #[arg(long, value_name = "PSI")]
    pub sphericity: Option<f64>,
    /// Tetrahedron only: vertex-to-vertex distance of the capsule axes, mm; default: the
    /// printed part's 20 mm
    #[arg(long = "edge", value_name = "MM")]
    pub edge_mm: Option<f64>,
    /// Custom shape: JSON file with {"capsules": [{"a_mm": [..], "b_mm": [..], "radius_mm": r}],
    /// "pd": [0,0,1]}; default: none
    #[arg(long, value_name = "FILE.json")]
    pub capsules: Option<PathBuf>,
}

impl ShapeFlags {
    /// The request these flags make (missing values stay `None` for the solver to fill).
    pub fn request(&self) -> ShapeRequest {
        ShapeRequest {
            ar: self.ar,
            dp_mm: self.dp_mm,
            volume_mm3: self.volume_mm3,
            sphericity: self.sphericity,
            edge_mm: self.edge_mm,
        }
    }

    /// The custom capsules, read from `--capsules` where given.
    pub fn custom(&self) -> Result<Option<CustomShapeFile>> {
        match &self.capsules {
            Some(path) => Some(geometry::solve::read_custom(path)).transpose(),
            None => Ok(None),
        }
    }

    /// The input files these flags name (never to be overwritten by an output).
    pub fn inputs(&self) -> Vec<&Path> {
        self.capsules.iter().map(|p| p.as_path()).collect()
    }
}
