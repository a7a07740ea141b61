//! The simulation state and the time step: forces (pairs, walls, gravity), integration, the
//! skin check, and blow-up detection.
//!
//! One step is two parallel passes:
//! 1. **pairs** ([`pairs`]): each listed capsule pair's contact, merged into one force per
//!    physical contact ([`merge`]), written into the pair's own slot (with its tangential
//!    spring);
//! 2. **bodies** ([`integrate`]): each body sums its pair slots in list order, adds its wall
//!    contacts and gravity, integrates, places its capsules, and measures how far they moved
//!    since the list was built.
//!
//! No pass writes anything another item reads in the same pass, and every sum runs in a fixed
//! order (pairs sorted by body pair, reductions over work items fixed by the list, in item
//! order). The result is therefore bit-identical for any thread count, and independent of when
//! the neighbour list was rebuilt (non-touching listed pairs add exact zeros). Tests check both.
//! [`sleep`] lets resting bodies skip both passes until their load changes. [`records`] gives
//! the contacts of the current state, [`state`] the checkpoint form.

pub mod integrate;
pub mod merge;
pub mod pairs;
mod pairs_x4;
pub mod records;
pub mod sleep;
pub mod state;

pub use integrate::{DashpotVelocity, Integrator};
pub use pairs::PairOut;
pub use sleep::SleepParams;

use super::Vec3;
use super::body::BodyTemplate;
use super::law::{ContactLaw, LawCoefficients};
use super::neighbor::{CapsuleWorld, NeighborList, carry_by_pair};
use super::rotation::Quat;
use super::walls::Wall;
use crate::error::{Error, Result};
use integrate::{BODY_CHUNK, BodyChunkStats, place_capsules};
use pairs::{PAIR_CHUNK, PairChunkStats};
use serde::{Deserialize, Serialize};

/// Most walls a scene may have.
pub const MAX_WALLS: usize = 4;

/// Everything the engine needs besides the bodies and walls. SI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    pub law: ContactLaw,
    pub dt_s: f64,
    pub gravity_m_per_s2: Vec3,
    pub integrator: Integrator,
    /// Verlet-list skin, m.
    pub skin_m: f64,
    /// A contact overlapping more than this fraction of the smaller capsule diameter is a
    /// blow-up (the run stops with an error).
    pub blowup_overlap_fraction: f64,
    /// Merge the capsule contacts of a body pair (a body and a wall) into physical contacts
    /// ([`merge`], issue 12: the model). False gives every capsule contact its own spring, as
    /// LAMMPS's glued spheres have: only to compare with such engines (`[contact] merge`).
    #[serde(default = "merge_on")]
    pub merge_contacts: bool,
    /// Which velocity the forces of a Verlet step see ([`DashpotVelocity`]).
    #[serde(default)]
    pub dashpot_velocity: DashpotVelocity,
}

fn merge_on() -> bool {
    true
}

/// The kernels' coefficients of `p`'s law and merge rule.
fn coefficients(p: &SimParams) -> LawCoefficients {
    LawCoefficients {
        merge: p.merge_contacts,
        ..LawCoefficients::new(&p.law)
    }
}

/// Principal moments equal to this relative tolerance make a spherical top.
pub const ISOTROPIC_TOLERANCE: f64 = 1e-3;

/// Default blow-up threshold: overlap > 30 % of the smaller capsule diameter.
pub const BLOWUP_OVERLAP_FRACTION: f64 = 0.3;

/// What a run models (it models only what its scene requires).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Features {
    /// Angular velocity and torques: off for frictionless spheres (no torque can arise).
    pub rotation: bool,
    /// Orientations: off when every body is a sphere.
    pub orientation: bool,
    /// Tangential springs between particles: off when μ = 0 or kt = 0.
    pub pair_tangential_history: bool,
    /// Tangential springs at walls: off when the wall μ = 0 or kt = 0.
    pub wall_tangential_history: bool,
}

/// Translational state of a body (read by the pair pass).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Kin {
    /// Centre of mass, m.
    pub x: Vec3,
    /// Velocity at t, m/s (Verlet: predicted from the half step and the last acceleration).
    pub v: Vec3,
    /// World angular velocity, rad/s.
    pub w: Vec3,
    /// Mass, kg.
    pub m: f64,
    /// How far its capsules' axis ends have gone since insertion or resume, summed step by
    /// step (the farthest end each step), m: the pair pass skips a body pair that was
    /// farther apart than the two bodies have travelled since.
    #[serde(skip)]
    pub travel_m: f64,
    /// Sleeping ([`sleep`]): not integrated; its pairs with other sleeping bodies are frozen.
    #[serde(default)]
    pub asleep: bool,
}

/// Adams–Bashforth history (previous two values of each derivative).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Ab3History {
    /// Steps taken so far by this body (0: Euler start, 1: AB2, ≥ 2: AB3).
    pub order: u8,
    pub v: [Vec3; 2],
    pub a: [Vec3; 2],
    pub torque: [Vec3; 2],
    pub qdot: [Quat; 2],
}

/// Rotational state and identity of a body.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BodyState {
    pub q: Quat,
    /// World angular momentum, kg·m²/s.
    pub l: Vec3,
    /// Inverse principal moments (body frame), 1/(kg·m²).
    pub inv_inertia: Vec3,
    pub template: u32,
    /// Size scale relative to the template (polydispersity).
    pub scale: f64,
    pub sphere: bool,
    /// Equal principal moments (tetrapod, star, tetrahedron): ω ∥ L, the free rotation is a
    /// fixed-axis turn.
    pub isotropic: bool,
    /// Verlet: velocity at the half step t − dt/2, m/s (the body's `Kin::v` is the velocity
    /// predicted at t that the forces see).
    pub v_half: Vec3,
    pub ab3: Ab3History,
    #[serde(default)]
    pub rest: sleep::Rest,
}

/// Per-step figures.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct StepReport {
    /// Kinetic energy (translation + rotation), J.
    pub kinetic_j: f64,
    /// Gravitational potential energy, J (zero at z = 0 for gravity along −z).
    pub potential_j: f64,
    /// Elastic energy in the normal and tangential springs, J.
    /// With sleeping on, the pairs of two sleeping bodies are left out (they are not
    /// evaluated); their walls are in.
    pub elastic_j: f64,
    /// Largest overlap / smaller capsule diameter, this step (of the evaluated contacts).
    pub max_overlap_dp: f64,
    pub pair_contacts: u32,
    pub wall_contacts: u32,
    /// Force of the particles on each wall, N.
    pub wall_force_n: [Vec3; MAX_WALLS],
    /// Mean |net force| on a body over the mean |contact force| (0 without contacts): the
    /// quasi-static criterion of granular mechanics (a bed in equilibrium has ≈ 0). 0 when
    /// not measured ([`Sim::set_measure_balance`]).
    #[serde(default)]
    pub unbalanced_force_ratio: f64,
}

/// The whole simulation.
#[derive(Clone, Debug)]
pub struct Sim {
    pub params: SimParams,
    coef: LawCoefficients,
    pub templates: Vec<BodyTemplate>,
    pub walls: Vec<Wall>,
    pub(crate) kin: Vec<Kin>,
    pub(crate) bodies: Vec<BodyState>,
    /// Capsule slots, `k_slots` per body.
    pub(crate) caps: Vec<CapsuleWorld>,
    /// Per capsule slot: half its axis length for a capsule no longer than its diameter, else
    /// `+∞` ([`pairs::short_half_m`]; constant over a run). Kept beside `caps`, not in it:
    /// a capsule record of 64 bytes fills one cache line, and one of 72 cost a pour of long
    /// capsules ~3 %.
    pub(crate) cap_half_m: Vec<f64>,
    cap_ref: Vec<[Vec3; 2]>,
    pub(crate) k_slots: usize,
    pub(crate) nl: NeighborList,
    out: Vec<PairOut>,
    /// Whether `filled` is kept: pairs are skipped as apart and sleeping is off.
    filling: bool,
    /// Per pair, while `filling`: its slot holds this step's force (1), or its force is zero
    /// and the slot an old value (0). The pair pass writes only the slots of touching pairs,
    /// and the body pass reads only those (a near-sphere bed lists ~9 capsule pairs per body
    /// pair, ~0.5 of them touching).
    filled: Vec<u8>,
    /// Per pair: evaluated (1) or frozen between two sleepers (0) by the last pair pass;
    /// written only when sleeping is on.
    live: Vec<u8>,
    pstats: Vec<PairChunkStats>,
    bstats: Vec<BodyChunkStats>,
    /// Bodies asleep after the last step (counted by the body pass; 0 before a step).
    asleep_after_step: usize,
    pub(crate) wall_hist: Vec<Vec3>,
    need_rebuild: bool,
    /// The next rebuild must be whole (bodies added, a state restored, asked for); otherwise
    /// only the capsules that moved past a quarter of the skin are refreshed
    /// ([`NeighborList::refresh`]).
    full_rebuild: bool,
    partial_refresh: bool,
    /// Rebuild scratch, per capsule: to be refreshed; distance gone since listed, m.
    moved: Vec<bool>,
    slack: Vec<f64>,
    pub features: Features,
    pub(crate) time_s: f64,
    pub(crate) steps: u64,
    /// Energy put in: kinetic + potential of inserted bodies + work of moving walls, J.
    pub(crate) energy_in_j: f64,
    pub(crate) max_overlap_run: f64,
    pub last: StepReport,
    /// Sleeping of resting bodies; None: every body is integrated every step.
    pub(crate) sleep: Option<SleepParams>,
    /// Whether steps measure [`StepReport::unbalanced_force_ratio`] (a square root per
    /// contact and per body: only the piston's hold reads it).
    pub(crate) measure_balance: bool,
    /// Sphere pairs go through the four-lane kernel ([`pairs_x4`]) where the CPU has it; the
    /// same bits either way ([`Sim::set_lane_kernel`]).
    lanes: bool,
    /// Listed pair evaluations skipped as apart, since this `Sim` was made or restored (not
    /// checkpointed).
    pairs_skipped: u64,
    /// Listed pair-steps over the same span: the pairs in the list, summed over the steps.
    pair_steps_listed: u64,
}

/// The serialisable part of a [`Sim`] (checkpoints).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SimState {
    pub params: SimParams,
    pub templates: Vec<BodyTemplate>,
    pub walls: Vec<Wall>,
    pub kin: Vec<Kin>,
    pub bodies: Vec<BodyState>,
    pub k_slots: usize,
    pub pairs: Vec<(u32, u32)>,
    pub history: Vec<Vec3>,
    pub wall_hist: Vec<Vec3>,
    pub time_s: f64,
    pub steps: u64,
    pub energy_in_j: f64,
    pub max_overlap_run: f64,
    pub last: StepReport,
    #[serde(default)]
    pub sleep: Option<SleepParams>,
    /// Pair slots (the frozen forces of sleeping pairs), in `pairs` order.
    #[serde(default)]
    pub out: Vec<PairOut>,
}

impl Sim {
    /// A simulation with no bodies yet. `templates` fix the capsule slots per body.
    pub fn new(params: SimParams, templates: Vec<BodyTemplate>, walls: Vec<Wall>) -> Result<Sim> {
        params.law.validate("scene")?;
        if !(params.dt_s.is_finite() && params.dt_s > 0.0) {
            return Err(Error::input(
                "dt_s",
                format!("{} is not a positive time step", params.dt_s),
                "give dt_s > 0 s, or leave it out for tcol/20",
            ));
        }
        if walls.len() > MAX_WALLS {
            return Err(Error::Internal(format!(
                "{} walls, at most {MAX_WALLS}",
                walls.len()
            )));
        }
        if templates.is_empty() {
            return Err(Error::Internal("a simulation needs a body template".into()));
        }
        let k_slots = templates
            .iter()
            .map(|t| t.capsules.len())
            .max()
            .unwrap_or(1);
        let all_spheres = templates.iter().all(|t| t.sphere);
        let law = params.law;
        let features = Features {
            rotation: !all_spheres || law.mu > 0.0 || law.mu_wall > 0.0,
            orientation: !all_spheres,
            pair_tangential_history: law.mu > 0.0 && law.kt_n_per_m > 0.0,
            wall_tangential_history: law.mu_wall > 0.0 && law.kt_n_per_m > 0.0 && !walls.is_empty(),
        };
        Ok(Sim {
            coef: coefficients(&params),
            params,
            templates,
            walls,
            kin: Vec::new(),
            bodies: Vec::new(),
            caps: Vec::new(),
            cap_half_m: Vec::new(),
            cap_ref: Vec::new(),
            k_slots,
            // Spheres keep no gaps: their test is as cheap as the skip's.
            nl: NeighborList::keeping_gaps(k_slots > 1),
            out: Vec::new(),
            filling: k_slots > 1,
            filled: Vec::new(),
            live: Vec::new(),
            pstats: Vec::new(),
            bstats: Vec::new(),
            asleep_after_step: 0,
            wall_hist: Vec::new(),
            need_rebuild: true,
            full_rebuild: true,
            partial_refresh: true,
            moved: Vec::new(),
            slack: Vec::new(),
            features,
            time_s: 0.0,
            steps: 0,
            energy_in_j: 0.0,
            max_overlap_run: 0.0,
            last: StepReport::default(),
            sleep: None,
            measure_balance: true,
            lanes: pairs_x4::available(),
            pairs_skipped: 0,
            pair_steps_listed: 0,
        })
    }

    /// Skip a listed pair of a multi-capsule scene while it is apart by more than its two
    /// bodies have travelled since it was last found apart (default on). The results are
    /// bit-identical; this is for tests and benchmarks.
    pub fn set_gap_skip(&mut self, on: bool) {
        self.nl.keep_gaps = on && self.k_slots > 1;
        self.nl.gap_until.clear();
        self.set_filling();
        self.request_rebuild();
    }

    /// Puts the pair slots in the form the scene now needs: `filled` flags when pairs are
    /// skipped as apart and sleeping is off, every slot true otherwise.
    fn set_filling(&mut self) {
        let want = self.nl.keep_gaps && self.sleep.is_none();
        if want == self.filling {
            return;
        }
        if want {
            // Every slot holds its force: all filled.
            self.filled.clear();
            self.filled.resize(self.out.len(), 1);
        } else {
            // A slot not filled holds an old force: its true one is zero.
            for (o, &f) in self.out.iter_mut().zip(&self.filled) {
                if f == 0 {
                    *o = PairOut::default();
                }
            }
            self.filled.clear();
        }
        self.filling = want;
    }

    /// Listed pair evaluations skipped so far by [`Sim::set_gap_skip`]'s rule.
    pub fn pairs_skipped(&self) -> u64 {
        self.pairs_skipped
    }

    /// The listed pairs summed over the steps, over the span of [`Sim::pairs_skipped`]: the
    /// evaluations the pair pass would do with no skip and no sleeping.
    pub fn pair_steps_listed(&self) -> u64 {
        self.pair_steps_listed
    }

    /// Use the four-lane sphere pair kernel (default: where the CPU has it) or the scalar one.
    /// The results are bit-identical; this is for tests and benchmarks. Returns whether the
    /// lane kernel is now in use (false when asked for on a CPU without it).
    pub fn set_lane_kernel(&mut self, on: bool) -> bool {
        self.lanes = on && pairs_x4::available();
        self.lanes
    }

    pub fn n_bodies(&self) -> usize {
        self.kin.len()
    }

    /// Real capsules (not counting padding slots).
    pub fn n_capsules(&self) -> usize {
        self.bodies
            .iter()
            .map(|b| self.templates[b.template as usize].capsules.len())
            .sum()
    }

    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn neighbor_builds(&self) -> u64 {
        self.nl.builds
    }

    /// How many of [`Sim::neighbor_builds`] refreshed only the capsules that had moved.
    pub fn neighbor_refreshes(&self) -> u64 {
        self.nl.refreshes
    }

    /// Partial list refreshes on (the default) or off (every rebuild whole): the same bits
    /// either way; off is for tests and benchmarks.
    pub fn set_partial_refresh(&mut self, on: bool) {
        self.partial_refresh = on;
    }

    pub fn energy_in_j(&self) -> f64 {
        self.energy_in_j
    }

    /// Largest overlap / dp over every step so far.
    pub fn max_overlap_dp_run(&self) -> f64 {
        self.max_overlap_run
    }

    /// Centre of mass, m.
    pub fn position(&self, i: usize) -> Vec3 {
        self.kin[i].x
    }

    /// Velocity at the current time, m/s (Verlet: v½ + a·dt/2).
    pub fn velocity(&self, i: usize) -> Vec3 {
        self.kin[i].v
    }

    pub fn angular_velocity(&self, i: usize) -> Vec3 {
        self.kin[i].w
    }

    pub fn angular_momentum(&self, i: usize) -> Vec3 {
        self.bodies[i].l
    }

    pub fn orientation(&self, i: usize) -> Quat {
        self.bodies[i].q
    }

    pub fn mass(&self, i: usize) -> f64 {
        self.kin[i].m
    }

    pub fn body_state(&self, i: usize) -> &BodyState {
        &self.bodies[i]
    }

    /// World capsules of body `i`.
    pub fn body_capsules(&self, i: usize) -> &[CapsuleWorld] {
        let n = self.templates[self.bodies[i].template as usize]
            .capsules
            .len();
        &self.caps[i * self.k_slots..i * self.k_slots + n]
    }

    /// Moves a wall (the piston); its velocity is what the contacts see. A changed wall wakes
    /// every body.
    pub fn set_wall(&mut self, i: usize, wall: Wall) {
        if self.walls[i] != wall {
            self.wake_all();
        }
        self.walls[i] = wall;
    }

    /// Turns sleeping of resting bodies on (`Some`) or off; off wakes every body.
    pub fn set_sleep(&mut self, sleep: Option<SleepParams>) {
        if sleep.is_none() {
            self.wake_all();
        }
        self.sleep = sleep;
        self.set_filling();
    }

    /// Whether each step measures the unbalanced-force ratio (on by default; a scene turns it
    /// off where nothing reads it). A diagnostic only: it never changes the motion.
    pub fn set_measure_balance(&mut self, on: bool) {
        self.measure_balance = on;
    }

    pub fn sleep(&self) -> Option<SleepParams> {
        self.sleep
    }

    /// Wakes every body (their next step starts from rest).
    pub fn wake_all(&mut self) {
        for (k, b) in self.kin.iter_mut().zip(&mut self.bodies) {
            k.asleep = false;
            b.rest.quiet_steps = 0;
            b.rest.frozen = None;
        }
    }

    /// Bodies asleep now.
    pub fn n_asleep(&self) -> usize {
        self.kin.iter().filter(|k| k.asleep).count()
    }

    /// Bodies asleep after the last step, as the body pass counted them (no scan; 0 before
    /// the first step of a run or a resume).
    pub fn asleep_after_step(&self) -> usize {
        self.asleep_after_step
    }

    pub fn is_asleep(&self, i: usize) -> bool {
        self.kin[i].asleep
    }

    /// Adds a wall (the piston of a loaded bed) and returns its index; its contacts start
    /// without tangential history.
    pub fn add_wall(&mut self, wall: Wall) -> Result<usize> {
        let nw = self.walls.len();
        if nw >= MAX_WALLS {
            return Err(Error::Internal(format!("more than {MAX_WALLS} walls")));
        }
        if self.features.wall_tangential_history {
            // Re-lay the springs out for one more wall: slot (capsule, wall, end).
            let caps = self.caps.len();
            let mut h = vec![Vec3::zeros(); 2 * caps * (nw + 1)];
            for s in 0..caps {
                for w in 0..nw {
                    for end in 0..2 {
                        h[(s * (nw + 1) + w) * 2 + end] = self.wall_hist[(s * nw + w) * 2 + end];
                    }
                }
            }
            self.wall_hist = h;
        }
        self.wake_all();
        self.walls.push(wall);
        Ok(nw)
    }

    /// Changes the time step (the load phase stiffens the contacts). Adams–Bashforth
    /// restarts its history (its coefficients assume a constant step); leapfrog carries on.
    pub fn set_time_step(&mut self, dt_s: f64) {
        if dt_s == self.params.dt_s {
            return;
        }
        self.params.dt_s = dt_s;
        for b in &mut self.bodies {
            b.ab3.order = 0;
        }
    }

    /// Changes the contact stiffness (kn, kt), keeping every tangential spring's force: the
    /// spring lengths scale by kt_old/kt_new. The caller keeps the step stable
    /// ([`Sim::set_time_step`]).
    pub fn set_stiffness(&mut self, kn_n_per_m: f64, kt_n_per_m: f64) {
        self.wake_all();
        let old = self.params.law.kt_n_per_m;
        if old > 0.0 && kt_n_per_m > 0.0 {
            let s = old / kt_n_per_m;
            for h in self.nl.history.iter_mut().chain(self.wall_hist.iter_mut()) {
                *h *= s;
            }
        }
        self.params.law.kn_n_per_m = kn_n_per_m;
        self.params.law.kt_n_per_m = kt_n_per_m;
        self.coef = coefficients(&self.params);
    }

    /// Adds a body; `v`, `w` are at the current time. Returns its index. Non-finite inputs or a
    /// non-positive scale are refused.
    pub fn add_body(
        &mut self,
        template: usize,
        scale: f64,
        x: Vec3,
        q: Quat,
        v: Vec3,
        w: Vec3,
    ) -> Result<usize> {
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        if !(finite(&x)
            && finite(&v)
            && finite(&w)
            && [q.w, q.x, q.y, q.z].iter().all(|c| c.is_finite())
            && q.norm() > 0.0
            && scale.is_finite()
            && scale > 0.0
            && template < self.templates.len())
        {
            return Err(Error::input(
                "body",
                format!(
                    "body {} has a non-finite position, velocity or orientation, or a bad scale/template",
                    self.kin.len()
                ),
                "give finite values (orientation a non-zero quaternion, scale > 0)",
            ));
        }
        let t = &self.templates[template];
        let m = t.mass_kg * scale.powi(3);
        let s5 = scale.powi(5);
        let mut inertia = t.inertia_kg_m2 * s5;
        // Tetrahedral and cubic clusters (tetrapod, tetrahedron, star) are spherical tops; the
        // surface quadrature leaves ~1e-5 relative noise between their moments. Within
        // ISOTROPIC_TOLERANCE they are made exactly equal (their mean) and rotate as such.
        let mean = (inertia.x + inertia.y + inertia.z) / 3.0;
        let isotropic = (inertia.x - inertia.z).abs() <= ISOTROPIC_TOLERANCE * mean
            && (inertia.y - inertia.z).abs() <= ISOTROPIC_TOLERANCE * mean
            && (inertia.x - inertia.y).abs() <= ISOTROPIC_TOLERANCE * mean;
        if isotropic {
            inertia = Vec3::repeat(mean);
        }
        let inv_inertia = Vec3::new(1.0 / inertia.x, 1.0 / inertia.y, 1.0 / inertia.z);
        let sphere = t.sphere;
        let q = if sphere {
            Quat::IDENTITY
        } else {
            q.normalized()
        };
        let w = if self.features.rotation {
            w
        } else {
            Vec3::zeros()
        };
        let r = q.matrix();
        let lb = r.tr_mul(&w);
        let l = r * lb.component_mul(&inertia);
        let g = self.params.gravity_m_per_s2;
        let ke = 0.5 * m * v.norm_squared() + 0.5 * w.dot(&l);
        self.energy_in_j += ke - m * g.dot(&x);
        // Leapfrog carries v at t − dt/2: the first kick (free body) then lands on v + g dt/2.
        let v_half = v - g * (0.5 * self.params.dt_s);
        let idx = self.kin.len();
        self.kin.push(Kin {
            x,
            v,
            w,
            m,
            travel_m: 0.0,
            asleep: false,
        });
        self.bodies.push(BodyState {
            q,
            l,
            inv_inertia,
            template: template as u32,
            scale,
            sphere,
            isotropic,
            v_half,
            ab3: Ab3History::default(),
            rest: sleep::Rest::default(),
        });
        let k = self.k_slots;
        self.caps
            .resize(self.caps.len() + k, CapsuleWorld::default());
        self.cap_ref.resize(self.caps.len(), [Vec3::zeros(); 2]);
        self.cap_half_m.extend(pairs::slot_half_lengths(
            &self.templates[template],
            scale,
            k,
        ));
        if self.features.wall_tangential_history {
            self.wall_hist
                .resize(2 * self.caps.len() * self.walls.len(), Vec3::zeros());
        }
        place_capsules(
            &mut self.caps[idx * k..(idx + 1) * k],
            &self.templates[template],
            &self.kin[idx],
            &self.bodies[idx],
            idx as u32,
        );
        self.need_rebuild = true;
        self.full_rebuild = true;
        Ok(idx)
    }

    /// Kinetic energy at the last step, J.
    pub fn kinetic_energy_j(&self) -> f64 {
        self.last.kinetic_j
    }

    /// One time step.
    pub fn step(&mut self) -> Result<()> {
        if self.kin.is_empty() {
            self.time_s += self.params.dt_s;
            self.steps += 1;
            return Ok(());
        }
        if self.need_rebuild {
            self.rebuild();
        }
        let pr = self.pair_pass();
        self.pairs_skipped += pr.skipped;
        self.pair_steps_listed += self.nl.pairs.len() as u64;
        let report = self.body_pass(&pr);
        self.time_s += self.params.dt_s;
        self.steps += 1;
        let mut rep = report?;
        let (max_ratio, max_pair) = (pr.max_ratio, pr.max_pair);
        rep.pair_contacts = pr.contacts;
        rep.elastic_j += pr.elastic_j;
        let ratio = max_ratio.max(rep.max_overlap_dp);
        rep.max_overlap_dp = ratio;
        self.max_overlap_run = self.max_overlap_run.max(ratio);
        self.last = rep;
        if max_ratio > self.params.blowup_overlap_fraction {
            let (i, j) = self.nl.pairs[max_pair as usize];
            let (bi, bj) = (self.caps[i as usize].body, self.caps[j as usize].body);
            return Err(self.blowup(format!(
                "bodies {bi} and {bj} overlap by {:.0} % of the capsule diameter (limit {:.0} %)",
                100.0 * max_ratio,
                100.0 * self.params.blowup_overlap_fraction
            )));
        }
        Ok(())
    }

    fn blowup(&self, what: String) -> Error {
        Error::numerical(
            format!("DEM at t = {:.6} s (step {})", self.time_s, self.steps),
            format!(
                "{what}: the contacts are too soft for the impact speeds, or dt = {:.3e} s is too large",
                self.params.dt_s
            ),
            "lower dt_s (tcol/20 or less), raise kn_n_per_m, or lower the insertion speed/height",
        )
    }

    /// Checks that kinetic + potential energy has not grown beyond what was put in (contacts
    /// and friction only dissipate; elastic energy is never negative).
    pub fn check_energy(&self, tolerance: f64) -> Result<()> {
        let e = self.last.kinetic_j + self.last.potential_j;
        let budget = self.energy_in_j;
        let slack = tolerance * budget.abs().max(1e-12) + 1e-12;
        if !e.is_finite() || e > budget + slack {
            return Err(self.blowup(format!(
                "the mechanical energy {e:.4e} J exceeds the {budget:.4e} J put in (energy rise)"
            )));
        }
        Ok(())
    }

    fn rebuild(&mut self) {
        let skin = self.params.skin_m;
        let keep = self.features.pair_tangential_history;
        // The frozen forces of sleeping pairs live in the pair slots: they move with their
        // pairs (every other slot is rewritten by the next pair pass before it is read).
        let old_pairs = self.sleep.is_some().then(|| self.nl.pairs.clone());
        // Who is refreshed: everyone past a quarter of the skin since listed (the one past half
        // that triggered this and those about to, so that refreshes come in batches), and how
        // far the others went (under a quarter of the skin).
        let refresh_from = 0.25 * skin;
        self.moved.clear();
        self.slack.clear();
        let mut movers = 0;
        if !self.full_rebuild && self.partial_refresh {
            for (c, r) in self.caps.iter().zip(&self.cap_ref) {
                let d = (c.a - r[0]).norm().max((c.b - r[1]).norm());
                let live = c.radius > 0.0;
                let m = live && d > refresh_from;
                movers += usize::from(m);
                self.moved.push(m);
                self.slack.push(if live { d } else { 0.0 });
            }
        }
        // A refresh walks the movers only; past a quarter of the capsules a whole rebuild,
        // which also resets everyone's reference, costs no more.
        if self.full_rebuild || !self.partial_refresh || movers * 4 > self.caps.len() {
            self.nl
                .rebuild(&self.caps, self.kin.len(), skin, keep, PAIR_CHUNK);
            for (r, c) in self.cap_ref.iter_mut().zip(&self.caps) {
                *r = [c.a, c.b];
            }
        } else {
            self.nl.refresh(
                &self.caps,
                self.kin.len(),
                skin,
                keep,
                PAIR_CHUNK,
                &self.moved,
                &self.slack,
            );
            for ((r, c), &m) in self.cap_ref.iter_mut().zip(&self.caps).zip(&self.moved) {
                if m {
                    *r = [c.a, c.b];
                }
            }
        }
        // A pair skipped as apart (`NeighborList::gap_until`, carried) is not written by the
        // pair pass: with sleeping on, its slot is the zero its last evaluation wrote, moved
        // with the pair; off, no slot is filled until the pair pass fills it.
        if let Some(old) = old_pairs {
            self.out = carry_by_pair(&self.caps, &old, &self.out, &self.nl.pairs);
        }
        let p = self.nl.pairs.len();
        self.out.resize(p, PairOut::default());
        if self.filling {
            self.filled.clear();
            self.filled.resize(p, 0);
        }
        self.live.clear();
        self.live.resize(p, 1);

        self.pstats.clear();
        self.pstats
            .resize(self.nl.chunk_count(), PairChunkStats::default());
        self.bstats.resize(
            self.kin.len().div_ceil(BODY_CHUNK),
            BodyChunkStats::default(),
        );
        self.need_rebuild = false;
        self.full_rebuild = false;
    }

    /// Forces a neighbour-list rebuild before the next step.
    pub fn request_rebuild(&mut self) {
        self.need_rebuild = true;
        self.full_rebuild = true;
    }

    /// Bytes held by the simulation's arrays (capacity), for the memory report.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.kin.capacity() * size_of::<Kin>()
            + self.bodies.capacity() * size_of::<BodyState>()
            + self.caps.capacity() * size_of::<CapsuleWorld>()
            + self.cap_half_m.capacity() * size_of::<f64>()
            + self.cap_ref.capacity() * size_of::<[Vec3; 2]>()
            + self.moved.capacity()
            + self.slack.capacity() * size_of::<f64>()
            + self.out.capacity() * size_of::<PairOut>()
            + self.filled.capacity()
            + self.live.capacity()
            + self.wall_hist.capacity() * size_of::<Vec3>()
            + self.nl.bytes()
    }

    /// Number of listed pairs.
    pub fn listed_pairs(&self) -> usize {
        self.nl.pairs.len()
    }

    /// Tangential springs held (pairs + walls), 0 when the scene has no friction.
    pub fn history_slots(&self) -> usize {
        self.nl.history.len() + self.wall_hist.len()
    }
}
