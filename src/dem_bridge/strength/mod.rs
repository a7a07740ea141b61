//! Local stress in each particle and its Weibull failure probability (SPEC §5, issue 12).
//!
//! The averaged particle stress `(1/V) Σ F ⊗ r` says how a packing shares its load; it is not
//! the stress that breaks a particle. A slender arm bends, and a brittle ceramic fails where its
//! local tension meets a flaw. This module computes, for one particle under its contact forces
//! at rest (a balanced load set; the residual is removed by inertia relief and reported), its
//! peak tensile stress, where it is, its Weibull effective volume and failure probability:
//! - `fast`: a frame of Timoshenko beams on the capsule skeleton ([`frame`], [`frame_field`])
//!   and the diametral-compression estimate for compact bodies ([`sphere`]);
//! - `paper`: linear elasticity on a tetrahedral mesh of the union ([`tetmesh`], [`fe`],
//!   [`fe_field`]);
//! - both: the Hertz check at the contacts ([`hertz`]).
//!
//! Per packing ([`packing`]): each body's contacts, the particles' risks, the expected broken
//! share against load ([`weibull`]), the worst particles and their stress fields ([`vtk`]).
//! The per-particle computation takes a body's contact list (point, force) and does not care how
//! the load was made. Units inside: mm, N, MPa.

pub mod beam;
pub mod fe;
pub mod fe_field;
pub mod frame;
pub mod frame_field;
pub mod hertz;
pub mod loads;
pub mod material;
pub mod packing;
pub mod particle;
pub mod sphere;
pub mod tetmesh;
pub mod vtk;
pub mod weibull;

pub use loads::ContactLoad;
pub use material::{Material, StrengthProfile, study_strength};
pub use particle::{Particle, ParticleStrength, StrengthModel, analyse};
