//! The simulation state and the time step: forces (pairs, walls, gravity), integration, the
//! skin check, and blow-up detection.
//!
//! One step is two parallel passes:
//! 1. **pairs**: each listed capsule pair computes its contact force and torques from the
//!    current state into its own slot (and updates its own tangential spring);
//! 2. **bodies**: each body sums its pair slots in list order, adds wall contacts and gravity,
//!    integrates, places its capsules, and measures how far they moved since the list was built.
//!
//! No pass writes anything another item reads in the same pass, and every sum runs in a fixed
//! order (pairs sorted by key, reductions over fixed-size chunks in chunk order). The result is
//! therefore bit-identical for any thread count, and independent of when the neighbour list was
//! rebuilt (non-touching listed pairs add exact zeros). Tests check both.

use super::body::BodyTemplate;
use super::law::{ContactLaw, LawCoefficients};
use super::neighbor::{CapsuleWorld, NeighborList};
use super::rotation::{Quat, free_rotation, omega_from_l};
use super::segment::segment_contact;
use super::walls::Wall;
use super::{ContactRecord, Vec3};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Pairs per parallel work item (fixed: reductions must not depend on the thread count).
/// Small enough that 2 threads get ~40 items on a 2,500-sphere bed (1,024 gave 10 and a 1.7×
/// speed-up; 256 gives 1.9×, docs/dem.md).
const PAIR_CHUNK: usize = 256;
/// Bodies per parallel work item.
const BODY_CHUNK: usize = 64;
/// Most walls a scene may have.
pub const MAX_WALLS: usize = 4;

/// Time integrators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Symplectic: velocity Verlet (leapfrog form) for x, v; kick–rotate–kick for the angular
    /// momentum with the exact-sub-rotation free-rotor splitting for q.
    Verlet,
    /// Third-order Adams–Bashforth for x, v, J and q as in the study (SPEC §4), q renormalised.
    Ab3,
}

impl Integrator {
    /// Largest `dt / tcol` aggfab accepts (tcol of SPEC's formula for the lightest pair).
    /// From the method's stability on the imaginary axis (Verlet `ωdt < 2`, AB3 `ωdt < 0.72`)
    /// with the pair spring `kn/2` and up to 4× lighter effective masses at the tip of a long
    /// arm, then checked by `cargo bench --bench dem_integrators` (a rod hitting a rod tip-first
    /// blows up above dt = 0.25 tcol with Verlet and above 0.2 tcol with AB3): limits
    /// tcol/5 (Verlet) and tcol/8 (AB3) keep a margin.
    pub fn stable_tcol_fraction(self) -> f64 {
        match self {
            Integrator::Verlet => 1.0 / 5.0,
            Integrator::Ab3 => 1.0 / 8.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Integrator::Verlet => "verlet",
            Integrator::Ab3 => "ab3",
        }
    }
}

impl std::str::FromStr for Integrator {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "verlet" | "velocity-verlet" => Ok(Integrator::Verlet),
            "ab3" | "adams-bashforth" => Ok(Integrator::Ab3),
            _ => Err(Error::input(
                "integrator",
                format!("unknown integrator '{s}'"),
                "use verlet or ab3",
            )),
        }
    }
}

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
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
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
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct PairOut {
    /// Force on capsule j (−this on i), N.
    pub f: Vec3,
    pub ti: Vec3,
    pub tj: Vec3,
}

#[derive(Clone, Copy, Debug, Default)]
struct PairChunkStats {
    elastic: f64,
    max_ratio: f64,
    max_pair: u32,
    contacts: u32,
}

#[derive(Clone, Copy, Debug, Default)]
struct BodyChunkStats {
    elastic: f64,
    ke: f64,
    pe: f64,
    disp2: f64,
    /// 1 + index of a body whose state went non-finite, 0 if none.
    bad: u32,
    wall_force: [Vec3; MAX_WALLS],
    wall_work: f64,
    wall_ratio: f64,
    wall_body: u32,
    wall_contacts: u32,
    /// Σ |net force| over the chunk's bodies, N.
    net_force: f64,
    /// Σ |contact force| over the chunk's contacts (a pair at both bodies), N, and their count.
    contact_force: f64,
    contact_count: u32,
}

/// Per-step figures.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct StepReport {
    /// Kinetic energy (translation + rotation), J.
    pub kinetic_j: f64,
    /// Gravitational potential energy, J (zero at z = 0 for gravity along −z).
    pub potential_j: f64,
    /// Elastic energy in the normal and tangential springs, J.
    pub elastic_j: f64,
    /// Largest overlap / smaller capsule diameter, this step.
    pub max_overlap_dp: f64,
    pub pair_contacts: u32,
    pub wall_contacts: u32,
    /// Force of the particles on each wall, N.
    pub wall_force_n: [Vec3; MAX_WALLS],
    /// Mean |net force| on a body over the mean |contact force| (0 without contacts): the
    /// quasi-static criterion of granular mechanics (a bed in equilibrium has ≈ 0).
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
    cap_ref: Vec<[Vec3; 2]>,
    pub(crate) k_slots: usize,
    pub(crate) nl: NeighborList,
    out: Vec<PairOut>,
    pstats: Vec<PairChunkStats>,
    bstats: Vec<BodyChunkStats>,
    pub(crate) wall_hist: Vec<Vec3>,
    need_rebuild: bool,
    pub features: Features,
    pub(crate) time_s: f64,
    pub(crate) steps: u64,
    /// Energy put in: kinetic + potential of inserted bodies + work of moving walls, J.
    pub(crate) energy_in_j: f64,
    pub(crate) max_overlap_run: f64,
    pub last: StepReport,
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
            coef: LawCoefficients::new(&law),
            params,
            templates,
            walls,
            kin: Vec::new(),
            bodies: Vec::new(),
            caps: Vec::new(),
            cap_ref: Vec::new(),
            k_slots,
            nl: NeighborList::default(),
            out: Vec::new(),
            pstats: Vec::new(),
            bstats: Vec::new(),
            wall_hist: Vec::new(),
            need_rebuild: true,
            features,
            time_s: 0.0,
            steps: 0,
            energy_in_j: 0.0,
            max_overlap_run: 0.0,
            last: StepReport::default(),
        })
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

    /// Moves a wall (the piston); its velocity is what the contacts see.
    pub fn set_wall(&mut self, i: usize, wall: Wall) {
        self.walls[i] = wall;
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
        let old = self.params.law.kt_n_per_m;
        if old > 0.0 && kt_n_per_m > 0.0 {
            let s = old / kt_n_per_m;
            for h in self.nl.history.iter_mut().chain(self.wall_hist.iter_mut()) {
                *h *= s;
            }
        }
        self.params.law.kn_n_per_m = kn_n_per_m;
        self.params.law.kt_n_per_m = kt_n_per_m;
        self.coef = LawCoefficients::new(&self.params.law);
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
        let lb = super::rotation::mat_t_vec(&r, &w);
        let l = super::rotation::mat_vec(&r, &lb.component_mul(&inertia));
        let g = self.params.gravity_m_per_s2;
        let ke = 0.5 * m * v.norm_squared() + 0.5 * w.dot(&l);
        self.energy_in_j += ke - m * g.dot(&x);
        // Leapfrog carries v at t − dt/2: the first kick (free body) then lands on v + g dt/2.
        let v_half = v - g * (0.5 * self.params.dt_s);
        let idx = self.kin.len();
        self.kin.push(Kin { x, v, w, m });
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
        });
        let k = self.k_slots;
        self.caps
            .resize(self.caps.len() + k, CapsuleWorld::default());
        self.cap_ref.resize(self.caps.len(), [Vec3::zeros(); 2]);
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
        let (max_ratio, max_pair, pair_contacts, elastic) = self.pair_pass();
        let report = self.body_pass();
        self.time_s += self.params.dt_s;
        self.steps += 1;
        let mut rep = report?;
        rep.pair_contacts = pair_contacts;
        rep.elastic_j += elastic;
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
        self.nl.rebuild(&self.caps, self.kin.len(), skin, keep);
        for (r, c) in self.cap_ref.iter_mut().zip(&self.caps) {
            *r = [c.a, c.b];
        }
        let p = self.nl.pairs.len();
        self.out.resize(p, PairOut::default());
        self.pstats
            .resize(p.div_ceil(PAIR_CHUNK), PairChunkStats::default());
        self.bstats.resize(
            self.kin.len().div_ceil(BODY_CHUNK),
            BodyChunkStats::default(),
        );
        self.need_rebuild = false;
    }

    /// Forces a neighbour-list rebuild before the next step.
    pub fn request_rebuild(&mut self) {
        self.need_rebuild = true;
    }

    fn pair_pass(&mut self) -> (f64, u32, u32, f64) {
        let caps = &self.caps;
        let kin = &self.kin;
        let coef = self.coef;
        let dt = self.params.dt_s;
        let rot = self.features.rotation;
        let fric = self.features.pair_tangential_history;
        let pairs = &self.nl.pairs;
        let work = |c: usize,
                    pc: &[(u32, u32)],
                    oc: &mut [PairOut],
                    hc: &mut [Vec3],
                    st: &mut PairChunkStats| {
            *st = PairChunkStats::default();
            // The model's branches are taken once per chunk, not per pair.
            match (fric, rot) {
                (true, _) => pair_chunk::<true, true>(c, pc, oc, hc, st, caps, kin, &coef, dt),
                (false, true) => pair_chunk::<false, true>(c, pc, oc, hc, st, caps, kin, &coef, dt),
                (false, false) => {
                    pair_chunk::<false, false>(c, pc, oc, hc, st, caps, kin, &coef, dt)
                }
            }
        };
        if fric {
            pairs
                .par_chunks(PAIR_CHUNK)
                .zip(self.out.par_chunks_mut(PAIR_CHUNK))
                .zip(self.nl.history.par_chunks_mut(PAIR_CHUNK))
                .zip(self.pstats.par_iter_mut())
                .enumerate()
                .for_each(|(c, (((p, o), h), s))| work(c, p, o, h, s));
        } else {
            pairs
                .par_chunks(PAIR_CHUNK)
                .zip(self.out.par_chunks_mut(PAIR_CHUNK))
                .zip(self.pstats.par_iter_mut())
                .enumerate()
                .for_each(|(c, ((p, o), s))| work(c, p, o, &mut [], s));
        }
        let mut best = (0.0f64, 0u32, 0u32, 0.0f64);
        for s in &self.pstats {
            best.2 += s.contacts;
            best.3 += s.elastic;
            if s.max_ratio > best.0 {
                best.0 = s.max_ratio;
                best.1 = s.max_pair;
            }
        }
        best
    }

    fn body_pass(&mut self) -> Result<StepReport> {
        let p = &self.params;
        let ctx = BodyCtx {
            dt: p.dt_s,
            g: p.gravity_m_per_s2,
            coef: self.coef,
            integrator: p.integrator,
            rot: self.features.rotation,
            wall_fric: self.features.wall_tangential_history,
            walls: &self.walls,
            templates: &self.templates,
            nl_start: &self.nl.start,
            nl_entries: &self.nl.entries,
            out: &self.out,
            k: self.k_slots,
        };
        let k = self.k_slots;
        let nw = self.walls.len();
        if ctx.wall_fric {
            self.kin
                .par_chunks_mut(BODY_CHUNK)
                .zip(self.bodies.par_chunks_mut(BODY_CHUNK))
                .zip(self.caps.par_chunks_mut(BODY_CHUNK * k))
                .zip(self.cap_ref.par_chunks(BODY_CHUNK * k))
                .zip(self.wall_hist.par_chunks_mut(2 * BODY_CHUNK * k * nw))
                .zip(self.bstats.par_iter_mut())
                .enumerate()
                .for_each(|(c, (((((kn, bd), cp), rf), wh), st))| {
                    ctx.chunk(c * BODY_CHUNK, kn, bd, cp, rf, wh, st)
                });
        } else {
            self.kin
                .par_chunks_mut(BODY_CHUNK)
                .zip(self.bodies.par_chunks_mut(BODY_CHUNK))
                .zip(self.caps.par_chunks_mut(BODY_CHUNK * k))
                .zip(self.cap_ref.par_chunks(BODY_CHUNK * k))
                .zip(self.bstats.par_iter_mut())
                .enumerate()
                .for_each(|(c, ((((kn, bd), cp), rf), st))| {
                    ctx.chunk(c * BODY_CHUNK, kn, bd, cp, rf, &mut [], st)
                });
        }
        let mut rep = StepReport::default();
        let mut disp2: f64 = 0.0;
        let mut bad = 0u32;
        let mut wall_body = 0u32;
        let (mut net, mut contact, mut contact_n) = (0.0f64, 0.0f64, 0u64);
        for s in &self.bstats {
            rep.kinetic_j += s.ke;
            rep.potential_j += s.pe;
            rep.elastic_j += s.elastic;
            disp2 = disp2.max(s.disp2);
            if bad == 0 {
                bad = s.bad;
            }
            for w in 0..MAX_WALLS {
                rep.wall_force_n[w] += s.wall_force[w];
            }
            self.energy_in_j += s.wall_work;
            if s.wall_ratio > rep.max_overlap_dp {
                rep.max_overlap_dp = s.wall_ratio;
                wall_body = s.wall_body;
            }
            rep.wall_contacts += s.wall_contacts;
            net += s.net_force;
            contact += s.contact_force;
            contact_n += s.contact_count as u64;
        }
        if contact_n > 0 && contact > 0.0 {
            rep.unbalanced_force_ratio =
                (net / self.kin.len().max(1) as f64) / (contact / contact_n as f64);
        }
        if bad != 0 {
            return Err(self.blowup(format!(
                "body {} has a non-finite position or velocity (NaN)",
                bad - 1
            )));
        }
        if rep.max_overlap_dp > self.params.blowup_overlap_fraction {
            return Err(self.blowup(format!(
                "body {wall_body} overlaps a wall by {:.0} % of its capsule diameter (limit {:.0} %)",
                100.0 * rep.max_overlap_dp,
                100.0 * self.params.blowup_overlap_fraction
            )));
        }
        let half_skin = 0.5 * self.params.skin_m;
        if disp2 > half_skin * half_skin {
            self.need_rebuild = true;
        }
        Ok(rep)
    }

    /// Every contact at the current state (pairs and walls), evaluated without advancing the
    /// springs: the forces the next step would apply.
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let mut out = Vec::new();
        let dt = 0.0;
        for (p, &(i, j)) in self.nl.pairs.iter().enumerate() {
            let (ci, cj) = (&self.caps[i as usize], &self.caps[j as usize]);
            let (ki, kj) = (&self.kin[ci.body as usize], &self.kin[cj.body as usize]);
            let mut h = if self.features.pair_tangential_history {
                self.nl.history[p]
            } else {
                Vec3::zeros()
            };
            let mut o = PairOut::default();
            let (ratio, _) = if self.features.pair_tangential_history {
                pair_kernel::<true, true>(ci, cj, ki, kj, &self.coef, dt, &mut h, &mut o)
            } else {
                pair_kernel::<false, true>(ci, cj, ki, kj, &self.coef, dt, &mut h, &mut o)
            };
            if ratio <= 0.0 {
                continue;
            }
            let reach = ci.radius + cj.radius;
            let c = contact_geometry(ci, cj, ki, kj, reach).expect("touching pair has geometry");
            let fnorm = o.f.dot(&c.normal);
            out.push(ContactRecord {
                body_i: ci.body,
                body_j: Some(cj.body),
                wall: None,
                point_m: c.point,
                normal: c.normal,
                fn_n: fnorm,
                ft_n: o.f - c.normal * fnorm,
                overlap_m: reach - c.distance,
            });
        }
        let nw = self.walls.len();
        for (s, cap) in self.caps.iter().enumerate() {
            if cap.radius <= 0.0 {
                continue;
            }
            let kb = &self.kin[cap.body as usize];
            for (w, wall) in self.walls.iter().enumerate() {
                for (end, hit) in wall.hits(&cap.a, &cap.b, cap.radius).iter().enumerate() {
                    let Some(hit) = hit else {
                        continue;
                    };
                    let mut h = if self.features.wall_tangential_history {
                        self.wall_hist[(s * nw + w) * 2 + end]
                    } else {
                        Vec3::zeros()
                    };
                    let (f, cpt) =
                        wall_force(hit, cap, kb, wall, &self.coef, self.features, 0.0, &mut h);
                    let n = -hit.into_wall;
                    let fnorm = f.dot(&n);
                    out.push(ContactRecord {
                        body_i: cap.body,
                        body_j: None,
                        wall: Some(w as u32),
                        point_m: cpt,
                        normal: n,
                        fn_n: fnorm,
                        ft_n: f - n * fnorm,
                        overlap_m: hit.overlap,
                    });
                }
            }
        }
        out
    }

    /// Bytes held by the simulation's arrays (capacity), for the memory report.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.kin.capacity() * size_of::<Kin>()
            + self.bodies.capacity() * size_of::<BodyState>()
            + self.caps.capacity() * size_of::<CapsuleWorld>()
            + self.cap_ref.capacity() * size_of::<[Vec3; 2]>()
            + self.out.capacity() * size_of::<PairOut>()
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
        Ok(sim)
    }
}

/// Read-only context of the body pass.
struct BodyCtx<'a> {
    dt: f64,
    g: Vec3,
    coef: LawCoefficients,
    integrator: Integrator,
    rot: bool,
    wall_fric: bool,
    walls: &'a [Wall],
    templates: &'a [BodyTemplate],
    nl_start: &'a [u32],
    nl_entries: &'a [u32],
    out: &'a [PairOut],
    k: usize,
}

impl BodyCtx<'_> {
    #[allow(clippy::too_many_arguments)]
    fn chunk(
        &self,
        first: usize,
        kin: &mut [Kin],
        bodies: &mut [BodyState],
        caps: &mut [CapsuleWorld],
        refs: &[[Vec3; 2]],
        wall_hist: &mut [Vec3],
        st: &mut BodyChunkStats,
    ) {
        *st = BodyChunkStats::default();
        let k = self.k;
        let nw = self.walls.len();
        let dt = self.dt;
        let features = Features {
            rotation: self.rot,
            orientation: true,
            pair_tangential_history: false,
            wall_tangential_history: self.wall_fric,
        };
        for (bl, (kb, bd)) in kin.iter_mut().zip(bodies.iter_mut()).enumerate() {
            let b = first + bl;
            let mut f = Vec3::zeros();
            let mut t = Vec3::zeros();
            let (s0, s1) = (self.nl_start[b] as usize, self.nl_start[b + 1] as usize);
            for &e in &self.nl_entries[s0..s1] {
                let o = &self.out[(e >> 1) as usize];
                if e & 1 == 0 {
                    f -= o.f;
                    t += o.ti;
                } else {
                    f += o.f;
                    t += o.tj;
                }
                let fm = o.f.norm();
                if fm > 0.0 {
                    st.contact_force += fm;
                    st.contact_count += 1;
                }
            }
            let tmpl = &self.templates[bd.template as usize];
            let nc = tmpl.capsules.len();
            for s in 0..nc {
                let cap = &caps[bl * k + s];
                for (w, wall) in self.walls.iter().enumerate() {
                    let hits = wall.hits(&cap.a, &cap.b, cap.radius);
                    for (end, hit) in hits.iter().enumerate() {
                        let hidx = ((bl * k + s) * nw + w) * 2 + end;
                        let Some(hit) = hit else {
                            if self.wall_fric {
                                wall_hist[hidx] = Vec3::zeros();
                            }
                            continue;
                        };
                        let mut dummy = Vec3::zeros();
                        let h = if self.wall_fric {
                            &mut wall_hist[hidx]
                        } else {
                            &mut dummy
                        };
                        let (fp, cpt) = wall_force(hit, cap, kb, wall, &self.coef, features, dt, h);
                        st.elastic += 0.5 * self.coef.kn_half * hit.overlap * hit.overlap
                            + 0.5 * self.coef.kt_half * h.norm_squared();
                        f += fp;
                        if self.rot {
                            t += (cpt - kb.x).cross(&fp);
                        }
                        st.wall_force[w] -= fp;
                        st.wall_work += fp.dot(&wall.velocity()) * dt;
                        st.wall_contacts += 1;
                        st.contact_force += fp.norm();
                        st.contact_count += 1;
                        let ratio = hit.overlap / (2.0 * cap.radius);
                        if ratio > st.wall_ratio {
                            st.wall_ratio = ratio;
                            st.wall_body = b as u32;
                        }
                    }
                }
            }
            let m = kb.m;
            f += self.g * m;
            st.net_force += f.norm();
            st.pe -= m * self.g.dot(&kb.x);
            match self.integrator {
                Integrator::Verlet => {
                    // Kick–drift on the half-step velocity; the forces of the next step see the
                    // velocity predicted at the full step (v½ + a·dt/2), which keeps velocity-
                    // dependent forces (dashpots, tangential springs) second-order.
                    let v_new = bd.v_half + f * (dt / m);
                    let v_mid = (bd.v_half + v_new) * 0.5;
                    st.ke += 0.5 * m * v_mid.norm_squared();
                    bd.v_half = v_new;
                    kb.x += v_new * dt;
                    kb.v = v_new + f * (0.5 * dt / m);
                    if self.rot {
                        let l_old = bd.l;
                        bd.l += t * dt;
                        let l_pred = bd.l + t * (0.5 * dt);
                        let lm = (l_old + bd.l) * 0.5;
                        if bd.sphere {
                            kb.w = l_pred * bd.inv_inertia.x;
                            st.ke += 0.5 * lm.norm_squared() * bd.inv_inertia.x;
                        } else if bd.isotropic {
                            // ω = L/I is constant in free flight: one exact turn about ω.
                            let inv = bd.inv_inertia.x;
                            st.ke += 0.5 * lm.norm_squared() * inv;
                            let w = bd.l * inv;
                            let wn = w.norm();
                            if wn > 0.0 {
                                let turn = Quat::from_axis_angle(&(w / wn), wn * dt);
                                bd.q = turn.mul(&bd.q).normalized();
                            }
                            kb.w = l_pred * inv;
                        } else {
                            st.ke += 0.5 * lm.dot(&omega_from_l(&bd.q, &bd.inv_inertia, &lm));
                            bd.q = free_rotation(&bd.q, &bd.inv_inertia, &bd.l, dt);
                            kb.w = omega_from_l(&bd.q, &bd.inv_inertia, &l_pred);
                        }
                    }
                }
                Integrator::Ab3 => {
                    let a = f / m;
                    st.ke += 0.5 * m * kb.v.norm_squared();
                    let h = &mut bd.ab3;
                    let (c0, c1, c2) = match h.order {
                        0 => (1.0, 0.0, 0.0),
                        1 => (1.5, -0.5, 0.0),
                        _ => (23.0 / 12.0, -16.0 / 12.0, 5.0 / 12.0),
                    };
                    let v = kb.v;
                    kb.x += (v * c0 + h.v[0] * c1 + h.v[1] * c2) * dt;
                    kb.v += (a * c0 + h.a[0] * c1 + h.a[1] * c2) * dt;
                    h.v = [v, h.v[0]];
                    h.a = [a, h.a[0]];
                    if self.rot {
                        st.ke += 0.5 * kb.w.dot(&bd.l);
                        bd.l += (t * c0 + h.torque[0] * c1 + h.torque[1] * c2) * dt;
                        h.torque = [t, h.torque[0]];
                        if bd.sphere {
                            kb.w = bd.l * bd.inv_inertia.x;
                        } else {
                            let qd = bd.q.derivative(&kb.w);
                            let step = Quat {
                                w: qd.w * c0 + h.qdot[0].w * c1 + h.qdot[1].w * c2,
                                x: qd.x * c0 + h.qdot[0].x * c1 + h.qdot[1].x * c2,
                                y: qd.y * c0 + h.qdot[0].y * c1 + h.qdot[1].y * c2,
                                z: qd.z * c0 + h.qdot[0].z * c1 + h.qdot[1].z * c2,
                            };
                            bd.q = bd.q.axpy(dt, &step).normalized();
                            h.qdot = [qd, h.qdot[0]];
                            kb.w = omega_from_l(&bd.q, &bd.inv_inertia, &bd.l);
                        }
                    }
                    h.order = h.order.saturating_add(1).min(2);
                }
            }
            if !(kb.x.iter().all(|v| v.is_finite())
                && kb.v.iter().all(|v| v.is_finite())
                && kb.w.iter().all(|v| v.is_finite())
                && bd.q.w.is_finite())
                && st.bad == 0
            {
                st.bad = b as u32 + 1;
            }
            let slots = &mut caps[bl * k..(bl + 1) * k];
            place_capsules(slots, tmpl, kb, bd, b as u32);
            for s in 0..nc {
                let c = &slots[s];
                let r = &refs[bl * k + s];
                let d2 = (c.a - r[0]).norm_squared().max((c.b - r[1]).norm_squared());
                st.disp2 = st.disp2.max(d2);
            }
        }
    }
}

/// The pair kernel over one chunk of the list.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_chunk<const FRIC: bool, const ROT: bool>(
    c: usize,
    pc: &[(u32, u32)],
    oc: &mut [PairOut],
    hc: &mut [Vec3],
    st: &mut PairChunkStats,
    caps: &[CapsuleWorld],
    kin: &[Kin],
    coef: &LawCoefficients,
    dt: f64,
) {
    let mut dummy = Vec3::zeros();
    for (k, (&(i, j), o)) in pc.iter().zip(oc.iter_mut()).enumerate() {
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        let (ki, kj) = (&kin[ci.body as usize], &kin[cj.body as usize]);
        let h = if FRIC { &mut hc[k] } else { &mut dummy };
        let (ratio, el) = pair_kernel::<FRIC, ROT>(ci, cj, ki, kj, coef, dt, h, o);
        st.elastic += el;
        if ratio > 0.0 {
            st.contacts += 1;
            if ratio > st.max_ratio {
                st.max_ratio = ratio;
                st.max_pair = (c * PAIR_CHUNK + k) as u32;
            }
        }
    }
}

/// Places a body's capsules in the world.
#[inline]
fn place_capsules(
    slots: &mut [CapsuleWorld],
    t: &BodyTemplate,
    kb: &Kin,
    bd: &BodyState,
    body: u32,
) {
    let s = bd.scale;
    if t.sphere {
        slots[0] = CapsuleWorld {
            a: kb.x,
            b: kb.x,
            radius: t.capsules[0].radius_m * s,
            body,
            point: true,
        };
        return;
    }
    let r = bd.q.matrix();
    for (slot, c) in slots.iter_mut().zip(&t.capsules) {
        let a = kb.x + super::rotation::mat_vec(&r, &(c.a_m * s));
        let b = kb.x + super::rotation::mat_vec(&r, &(c.b_m * s));
        *slot = CapsuleWorld {
            a,
            b,
            radius: c.radius_m * s,
            body,
            point: c.a_m == c.b_m,
        };
    }
}

/// Geometry of a capsule pair (shared by the kernel and the contact records).
#[inline(always)]
fn contact_geometry(
    ci: &CapsuleWorld,
    cj: &CapsuleWorld,
    ki: &Kin,
    kj: &Kin,
    reach: f64,
) -> Option<super::segment::SegmentContact> {
    if ci.point && cj.point {
        let d = cj.a - ci.a;
        let d2 = d.norm_squared();
        if d2 >= reach * reach {
            return None;
        }
        let dist = d2.sqrt();
        let normal = if dist > 0.0 { d / dist } else { Vec3::z() };
        Some(super::segment::SegmentContact {
            distance: dist,
            normal,
            point: (ci.a + cj.a) * 0.5,
            parallel: false,
        })
    } else {
        segment_contact(&ci.a, &ci.b, &cj.a, &cj.b, reach, &(kj.x - ki.x))
    }
}

/// The tangential law: rotates the spring into the tangent plane (keeping its length), adds
/// `vt·dt`, and caps the force at `cap` (Coulomb), resetting the spring to the sliding value.
#[inline(always)]
fn tangential(
    h: &mut Vec3,
    n: &Vec3,
    vt: &Vec3,
    kt_half: f64,
    ct_sqm: f64,
    cap: f64,
    dt: f64,
) -> Vec3 {
    let hn = h.dot(n);
    if hn != 0.0 {
        let old = h.norm_squared();
        *h -= n * hn;
        let new = h.norm_squared();
        if new > 0.0 {
            *h *= (old / new).sqrt();
        }
    }
    *h += vt * dt;
    let mut ft = -(*h * kt_half + vt * ct_sqm);
    let fm2 = ft.norm_squared();
    if fm2 > cap * cap {
        let fm = fm2.sqrt();
        ft *= cap / fm;
        if kt_half > 0.0 {
            *h = -(ft + vt * ct_sqm) / kt_half;
        }
    }
    ft
}

/// One capsule pair: writes the force on j and both torques into `o`; returns overlap / dp
/// (0 when not touching) and the elastic energy of its springs, J.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_kernel<const FRIC: bool, const ROT: bool>(
    ci: &CapsuleWorld,
    cj: &CapsuleWorld,
    ki: &Kin,
    kj: &Kin,
    coef: &LawCoefficients,
    dt: f64,
    h: &mut Vec3,
    o: &mut PairOut,
) -> (f64, f64) {
    let reach = ci.radius + cj.radius;
    let Some(c) = contact_geometry(ci, cj, ki, kj, reach) else {
        if FRIC {
            *h = Vec3::zeros();
        }
        *o = PairOut::default();
        return (0.0, 0.0);
    };
    let delta = reach - c.distance;
    let n = c.normal;
    let (ri, rj) = (c.point - ki.x, c.point - kj.x);
    let vrel = if ROT {
        (kj.v + kj.w.cross(&rj)) - (ki.v + ki.w.cross(&ri))
    } else {
        kj.v - ki.v
    };
    let vn = vrel.dot(&n);
    let mij = ki.m * kj.m / (ki.m + kj.m);
    let sqm = mij.sqrt();
    let fnorm = (coef.kn_half * delta - coef.cn * sqm * vn).max(0.0);
    let mut f = n * fnorm;
    let mut elastic = 0.5 * coef.kn_half * delta * delta;
    if FRIC {
        let vt = vrel - n * vn;
        let cap = coef.mu * coef.kn_half * delta;
        f += tangential(h, &n, &vt, coef.kt_half, coef.ct * sqm, cap, dt);
        elastic += 0.5 * coef.kt_half * h.norm_squared();
    }
    o.f = f;
    if ROT {
        o.ti = ri.cross(&(-f));
        o.tj = rj.cross(&f);
    }
    (delta / (2.0 * ci.radius.min(cj.radius)), elastic)
}

/// Force on the capsule's body from a wall contact, and the contact point.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_force(
    hit: &super::walls::WallHit,
    cap: &CapsuleWorld,
    kb: &Kin,
    wall: &Wall,
    coef: &LawCoefficients,
    features: Features,
    dt: f64,
    h: &mut Vec3,
) -> (Vec3, Vec3) {
    let cpt = hit.point(cap.radius);
    let n = -hit.into_wall;
    let vp = if features.rotation {
        kb.v + kb.w.cross(&(cpt - kb.x))
    } else {
        kb.v
    } - wall.velocity();
    let vn = vp.dot(&n);
    let sqm = kb.m.sqrt();
    let fnorm = (coef.kn_half * hit.overlap - coef.cn * sqm * vn).max(0.0);
    let mut f = n * fnorm;
    if features.wall_tangential_history {
        let vt = vp - n * vn;
        f += tangential(
            h,
            &n,
            &vt,
            coef.kt_half,
            coef.ct * sqm,
            coef.mu_wall * coef.kn_half * hit.overlap,
            dt,
        );
    }
    (f, cpt)
}
