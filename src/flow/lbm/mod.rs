//! A D3Q19 lattice-Boltzmann solver for creeping flow through voxel geometries.
//!
//! - [`lattice`]: the D3Q19 velocities and weights;
//! - [`nodes`]: fluid-node-only storage and the streaming table (halfway bounce-back built in);
//! - [`collision`]: TRT at the magic Λ = 3/16 (permeability independent of the relaxation
//!   time) and BGK (the study's operator);
//! - [`solver`]: the time loop, open-face boundary conditions, the flux convergence test;
//! - [`measure`]: permeability and the other figures in lattice units;
//! - [`real`]: single or double precision storage.
//!
//! Lattice units throughout: lengths in cells, times in steps, density 1 at rest.

pub mod collision;
pub mod lattice;
pub mod measure;
pub mod nodes;
pub mod real;
pub mod solver;

pub use collision::{Collision, MAGIC_TRT};
pub use measure::{LatticeFigures, Sample, measure};
pub use nodes::{LatticeGeometry, Nodes};
pub use real::Precision;
pub use solver::{Drive, FluxMonitor, LbmRun, LbmSettings, solve};
