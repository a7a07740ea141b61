//! From sintered shapes to DEM bodies, packing analysis and the strength verdict (SPEC §4, §5).

pub mod analysis;
pub mod export;
pub mod forces;
pub mod lammps;
pub mod plots;
pub mod sintered;
pub mod strength;
pub mod stress;
pub mod structure;
pub mod validate;
pub mod verdict;
