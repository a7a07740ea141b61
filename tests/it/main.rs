//! The integration tests, one test crate (one link instead of one per file). Each module is
//! one area; shared helpers are in `support`.

mod corpus_cli;
mod dem_bridge_cli;
mod dem_bridge_curves;
mod dem_bridge_lammps;
mod dem_cli;
mod dem_contacts;
mod dem_physics;
mod dem_presets;
mod dem_scenes;
mod dem_sleep;
mod flow_cli;
mod flow_lbm;
mod flow_palabos;
mod flow_voxels;
mod fuzz_regressions;
mod geometry_props;
mod pipeline_run;
mod report_chromium;
mod robustness_extremes;
mod robustness_output;
mod shape_cli;
mod slicer_cli;
mod slicer_study;
mod strength_cli;
mod strength_closed_forms;
mod support;
mod thermal_calibration;
mod thermal_cli;
mod thermal_compensation;
mod thermal_extremes;
mod thermal_fidelity;
mod thermal_from_slice;
mod thermal_local;
mod thermal_props;
mod thermal_sweep;
