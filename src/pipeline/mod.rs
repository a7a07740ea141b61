//! `aggfab run`: a scene's goals → the stages they need → cached, resumable execution.

pub mod cache;
pub mod plan;
pub mod presets;
pub mod report;
pub mod run;
pub mod scene;
pub mod stages;

pub use plan::{StageId, plan};
pub use run::{Observer, RunOptions, RunSummary, run_scene};
pub use scene::{Fidelity, Goal, Scene};
