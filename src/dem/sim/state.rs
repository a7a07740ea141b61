//! The serialisable state of a simulation (checkpoints) and its restoration.

use super::integrate::place_capsules;
use super::{Sim, SimState};
use crate::dem::Vec3;
use crate::dem::neighbor::CapsuleWorld;
use crate::error::{Error, Result};

impl Sim {
    pub fn state(&self) -> SimState {
        SimState {
            params: self.params,
            templates: self.templates.clone(),
            walls: self.walls.clone(),
            kin: self.kin.clone(),
            bodies: self.bodies.clone(),
            k_slots: self.k_slots,
            pairs: self.nl.pairs.clone(),
            history: self.nl.history.clone(),
            wall_hist: self.wall_hist.clone(),
            time_s: self.time_s,
            steps: self.steps,
            energy_in_j: self.energy_in_j,
            max_overlap_run: self.max_overlap_run,
            last: self.last,
            sleep: self.sleep,
            out: if self.sleep.is_some() {
                self.out.clone()
            } else {
                Vec::new()
            },
        }
    }

    pub fn from_state(s: SimState) -> Result<Sim> {
        let mut sim = Sim::new(s.params, s.templates, s.walls)?;
        if s.k_slots != sim.k_slots
            || s.bodies.len() != s.kin.len()
            || s.history.len()
                != if sim.features.pair_tangential_history {
                    s.pairs.len()
                } else {
                    0
                }
        {
            return Err(Error::input(
                "checkpoint",
                "its arrays do not fit together",
                "resume from a checkpoint written by this version of aggfab",
            ));
        }
        sim.kin = s.kin;
        sim.bodies = s.bodies;
        let n = sim.kin.len();
        sim.caps = vec![CapsuleWorld::default(); n * sim.k_slots];
        sim.cap_ref = vec![[Vec3::zeros(); 2]; sim.caps.len()];
        sim.cap_half_m = Vec::with_capacity(sim.caps.len());
        for b in &sim.bodies {
            let t = &sim.templates[b.template as usize];
            sim.cap_half_m
                .extend(super::pairs::slot_half_lengths(t, b.scale, sim.k_slots));
        }
        for b in 0..n {
            let k = sim.k_slots;
            let t = sim.bodies[b].template as usize;
            place_capsules(
                &mut sim.caps[b * k..(b + 1) * k],
                &sim.templates[t],
                &sim.kin[b],
                &sim.bodies[b],
                b as u32,
            );
        }
        // The frozen forces of sleeping pairs, carried by the rebuild that follows.
        sim.out = if s.out.len() == s.pairs.len() {
            s.out
        } else {
            vec![super::PairOut::default(); s.pairs.len()]
        };
        sim.sleep = s.sleep;
        sim.set_filling();
        sim.nl.pairs = s.pairs;
        sim.nl.history = s.history;
        sim.wall_hist = s.wall_hist;
        if sim.features.wall_tangential_history
            && sim.wall_hist.len() != 2 * sim.caps.len() * sim.walls.len()
        {
            return Err(Error::input(
                "checkpoint",
                "wall history size mismatch",
                "resume from a checkpoint written by this version of aggfab",
            ));
        }
        sim.time_s = s.time_s;
        sim.steps = s.steps;
        sim.energy_in_j = s.energy_in_j;
        sim.max_overlap_run = s.max_overlap_run;
        sim.last = s.last;
        sim.need_rebuild = true;
        sim.full_rebuild = true;
        Ok(sim)
    }
}
