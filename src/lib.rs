//! aggfab — a manufacturing-process simulator and slicer for 3D-printed ceramic aggregates.
//!
//! The pipeline, one module per room:
//! - [`geometry`]: capsule clusters, shape builders, union metrics, watertight mesh, STL I/O;
//! - [`slicer`]: mesh → layers → perimeters + infill → G-code;
//! - [`thermal`]: furnace programs, debinding, sintering shrinkage, compensation;
//! - [`dem`]: the discrete element core for clusters of spherocylinders;
//! - [`dem_bridge`]: sintered shapes → DEM bodies, packing analysis, strength verdict;
//! - [`report`]: JSON/CSV records and plots.
//!
//! Every stage takes plain data in and gives plain data out, so stages compose and test alone.
//! Physics and measured values come from `SPEC.md` (the study); constants carry their source.

pub mod dem;
pub mod dem_bridge;
pub mod error;
pub mod fidelity;
pub mod flow;
pub mod geometry;
pub mod output;
pub mod pipeline;
pub mod profile;
pub mod report;
pub mod slicer;
pub mod thermal;

pub use error::{Error, Result};
pub use fidelity::Fidelity;
