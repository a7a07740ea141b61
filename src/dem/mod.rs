//! The DEM core: rigid clusters of spherocylinders, contacts, forces, integrators, walls and
//! scenes (SPEC §4).
//!
//! - [`body`]: templates (capsules about the COM in the principal frame, union mass and inertia
//!   from [`crate::geometry`]), any `Vec<Capsule>` plus a density;
//! - [`segment`]: closest points of capsule axes, the < 2° parallel rule;
//! - [`law`]: SPEC's spring-dashpot + Coulomb law, restitution and collision time;
//! - [`walls`]: planes (floor, moving piston) and the inside of a cylinder;
//! - [`neighbor`]: uniform-grid Verlet list with a skin;
//! - [`sim`]: the state, the step, the integrators (AB3 and velocity Verlet), blow-up checks;
//! - [`scene`]: the pouring and compression scenes of SPEC §4, scene profiles, the fidelity
//!   knob, checkpoints, progress;
//! - [`packing`]: the plain-data result ([`Packing`]) that the analysis stage reads;
//! - [`vtk`]: legacy VTK output for ParaView.
//!
//! Units: SI inside (m, kg, s); the geometry stage's millimetres are converted at the boundary
//! ([`body::BodyTemplate::from_capsules`]) and user-facing profiles say their units in key names.

pub mod body;
pub mod checkpoint;
pub mod law;
pub mod neighbor;
pub mod packing;
pub mod rotation;
pub mod scene;
pub mod segment;
pub mod sim;
pub mod vtk;
pub mod walls;

pub use crate::fidelity::Fidelity;
pub use crate::geometry::Vec3;
pub use body::{BodyCapsule, BodyTemplate};
pub use law::ContactLaw;
pub use packing::{ContactRecord, Packing, RunStats};
pub use rotation::Quat;
pub use scene::{RunOptions, SceneConfig, SceneKind, run_scene};
pub use sim::{Features, Integrator, Sim, SimParams};
pub use walls::Wall;
