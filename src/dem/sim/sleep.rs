//! Sleeping: bodies at rest stop being integrated, and the pairs of two sleeping bodies stop
//! being evaluated, until the load on them changes.
//!
//! Most of a pour's body-steps are spent on the bodies resting at the bottom of the bed. Rigid-
//! body engines put whole contact islands to sleep, but a pour's bed is one island that a new
//! batch hits every 0.11 s, so an island would never sleep. Here each body sleeps on its own
//! and wakes on a *load change*:
//!
//! - an awake body falls asleep after [`SleepParams::quiet_s`] in which its speed (and the
//!   speed of its surface, `|ω|·r`) stayed below [`SleepParams::speed_m_per_s`] and its net
//!   force (torque) stayed below [`SleepParams::force_ratio`] × its weight (× its bounding
//!   radius): it is then at rest and in equilibrium. Its velocities are zeroed, and its wall
//!   contacts are frozen as they were ([`FrozenWalls`]);
//! - a sleeping body keeps every force it had: the pairs to other sleeping bodies keep their
//!   last force and spring (they are skipped by the pair pass), its wall contacts are frozen.
//!   Pairs to awake bodies are evaluated as usual, so each step the body pass re-sums its net
//!   force; it wakes when that exceeds the same thresholds (a body landing on it, a neighbour
//!   that slid away, a new contact that carries load). It then starts from rest on the next
//!   step;
//! - anything that changes the load of every body wakes them all: a wall moved or added, the
//!   contact stiffness changed ([`super::Sim::wake_all`]).
//!
//! Every decision reads only the body's own state and the pair slots of the previous pass, so
//! sleeping keeps the step bit-identical for any thread count; the frozen pair forces are
//! carried through neighbour-list rebuilds with the springs, so it stays independent of when
//! the list was rebuilt. Sleeping changes the physics slightly (a sleeping body holds up to
//! `force_ratio` of its weight unbalanced, and is stopped at a speed below `speed_m_per_s`):
//! docs/dem.md measures it against the seed-to-seed scatter.

use super::MAX_WALLS;
use crate::dem::Vec3;
use serde::{Deserialize, Serialize};

/// When bodies fall asleep and wake. SI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SleepParams {
    /// Largest speed of the centre and of the surface (`|ω|·r_bound`) of a resting body, m/s.
    pub speed_m_per_s: f64,
    /// Largest net force of a resting body / the load it carries: the larger of its weight
    /// `m|g|` and the sum of its contact force magnitudes (the torque against that × its
    /// bounding radius). Deep in a bed a body carries many times its weight, and a wave that
    /// changes its contact forces by a small fraction of that is not a load change.
    pub force_ratio: f64,
    /// Time a body must stay below both thresholds before it sleeps, s.
    pub quiet_s: f64,
    /// A sleeping body wakes when its net force exceeds `wake_factor × force_ratio` of its
    /// load (≥ 1: a hysteresis, so that the small force changes of a neighbour that has just
    /// woken do not wake the next body in turn, through the whole bed).
    #[serde(default = "one")]
    pub wake_factor: f64,
}

fn one() -> f64 {
    1.0
}

/// A sleeping body's wall contacts as they were when it fell asleep (the walls of a sleeping
/// body have not moved: a moving wall wakes every body).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct FrozenWalls {
    /// Sum of the wall forces on the body, N, and of their torques about its centre, N·m.
    pub force_n: Vec3,
    pub torque_n_m: Vec3,
    /// Force of the body on each wall, N (the step report's wall forces).
    pub on_wall_n: [Vec3; MAX_WALLS],
    /// Elastic energy of the wall springs, J.
    pub elastic_j: f64,
    /// Σ |wall contact force|, N, and the number of wall contacts.
    pub contact_force_n: f64,
    pub contacts: u32,
}

/// The sum of a sleeping body's pair slots. While every one of its pairs is frozen (all its
/// partners sleep) the slots do not change, so neither does the sum: the body pass reuses it
/// instead of reading every slot (the cost that kept sleeping from paying, docs/dem.md). The
/// reused sum is the one the slots would give, bit for bit (the same slots, the same order;
/// a listed pair that does not touch adds an exact zero).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct PairSums {
    /// Net pair force on the body, N, and torque about its centre, N·m.
    pub force_n: Vec3,
    pub torque_n_m: Vec3,
    /// Σ |pair force|, N, and the number of non-zero slots.
    pub contact_force_n: f64,
    pub contacts: u32,
}

/// What a sleeping body holds frozen.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Frozen {
    pub walls: FrozenWalls,
    /// Its pair sum, from the last step that read its slots; None until then.
    pub pairs: Option<PairSums>,
}

/// A body's rest bookkeeping.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Rest {
    /// Consecutive steps below the thresholds.
    pub quiet_steps: u32,
    /// Some while the body sleeps. Boxed: the body pass walks every body's state each step,
    /// and ~250 bytes of frozen record inline made that walk slower for every body, sleeping
    /// or not (a settled 2,470-sphere bed stepped ~20 % slower, docs/dem.md).
    #[serde(default)]
    pub frozen: Option<Box<Frozen>>,
}

impl SleepParams {
    /// Whether a body of weight `weight_n` and bounding radius `r` with net force `f`, torque
    /// `t` and contact forces summing to `contact_n` (magnitudes) is within the force
    /// thresholds.
    #[inline]
    pub fn balanced(&self, f: &Vec3, t: &Vec3, weight_n: f64, contact_n: f64, r: f64) -> bool {
        self.balanced_within(self.force_ratio, f, t, weight_n, contact_n, r)
    }

    /// Whether a sleeping body stays asleep: [`Self::balanced`] with the wake threshold.
    #[inline]
    pub fn holds(&self, f: &Vec3, t: &Vec3, weight_n: f64, contact_n: f64, r: f64) -> bool {
        let ratio = self.force_ratio * self.wake_factor;
        self.balanced_within(ratio, f, t, weight_n, contact_n, r)
    }

    #[inline]
    fn balanced_within(
        &self,
        ratio: f64,
        f: &Vec3,
        t: &Vec3,
        weight_n: f64,
        contact_n: f64,
        r: f64,
    ) -> bool {
        let fmax = ratio * weight_n.max(contact_n);
        f.norm_squared() < fmax * fmax && t.norm_squared() < (fmax * r) * (fmax * r)
    }

    /// Whether velocity `v` and angular velocity `w` are within the speed threshold.
    #[inline]
    pub fn slow(&self, v: &Vec3, w: &Vec3, r: f64) -> bool {
        let s2 = self.speed_m_per_s * self.speed_m_per_s;
        v.norm_squared() < s2 && w.norm_squared() * r * r < s2
    }

    /// Steps of quiet before a body sleeps at time step `dt_s`.
    #[inline]
    pub fn quiet_steps(&self, dt_s: f64) -> u32 {
        (self.quiet_s / dt_s).ceil().clamp(1.0, u32::MAX as f64) as u32
    }
}
