//! A scene being run: the phase machine of SPEC §4's pour and compression (and the design-load
//! piston of issue 12), the step loop with progress, checkpoints and VTK frames, and the
//! finished [`Packing`].
//!
//! Phases: a pour inserts batches, then settles; a compression fills its lattice, then settles
//! for `settle_time_factor · sqrt(2h/g)`. Either may then be pressed by a piston (always for a
//! compression; for a pour when the scene has a `[load]`): the piston is placed half a
//! diameter above the bed and servoed on its force, `v = −v_max · clamp((F* − F)/F*, −1, 1)`,
//! so it approaches at full speed, slows as the bed pushes back and holds the target force
//! `F*` without overshooting it. The run ends when the force is within
//! [`FORCE_TOLERANCE`] of the target and the kinetic energy per body is below the rest
//! threshold: the contact forces are then elastic (the dashpots carry next to nothing) and in
//! equilibrium with the load, which is what a strength check needs.

use super::insertion::{LatticeFill, lattice_fill, pour_batch};
use super::profile::{SceneConfig, SceneKind};
use super::release::ReleaseState;
use super::time_step::{TimeStep, time_step, time_step_with};
use super::{BodySpec, Progress, RunOptions};
use crate::dem::checkpoint::{self, Checkpoint};
use crate::dem::packing::{self, Container, Packing, PhaseCounts, PhaseStats, RunFigures};
use crate::dem::sim::{BLOWUP_OVERLAP_FRACTION, Sim, SimParams};
use crate::dem::walls::Wall;
use crate::dem::{Vec3, vtk};
use crate::error::{Error, Result};
use crate::fidelity::Fidelity;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// The piston holds its target when its force is within this fraction of it.
pub const FORCE_TOLERANCE: f64 = 0.02;

/// Deepest overlap, in capsule diameters, at which the piston stops advancing: two thirds of the
/// blow-up limit, four times the 0.05 dp that SPEC §4 warns at. A thin or sparse bed can put the whole piston force on one column of
/// contacts, whose overlap `F*/kn` the servo would otherwise drive past any physical meaning
/// (one merged wall contact of a tetrahedron's vertex at the SPEC kn and 500 N: 1.7 dp). The
/// piston waits at this depth for the bed to rearrange; if it stays stalled longer than the
/// hold limit the run refuses (see [`SceneRun::advance_phase`]).
pub const PISTON_OVERLAP_GUARD_DP: f64 = BLOWUP_OVERLAP_FRACTION * 2.0 / 3.0;

/// Wall ids of a scene (also [`crate::dem::ContactRecord::wall`]).
pub const FLOOR_WALL: usize = 0;
pub const CYLINDER_WALL: usize = 1;
pub const PISTON_WALL: usize = 2;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    Insert,
    Settle,
    Approach,
    Hold,
    Done,
}

impl Phase {
    /// The phase's word in messages.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Insert => "insertion",
            Phase::Settle => "settle",
            Phase::Approach => "piston approach",
            Phase::Hold => "piston hold",
            Phase::Done => "finished",
        }
    }
}

/// The contact stiffness of a load phase, raised geometrically from the scene's to the load's
/// over `duration_s` (a quasi-static change: the bed relaxes as it stiffens).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stiffening {
    pub kn_from_n_per_m: f64,
    pub kn_to_n_per_m: f64,
    pub start_s: f64,
    pub duration_s: f64,
}

impl Stiffening {
    /// kn at time `t_s`.
    fn kn_at(&self, t_s: f64) -> f64 {
        let u = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        self.kn_from_n_per_m * (self.kn_to_n_per_m / self.kn_from_n_per_m).powf(u)
    }
}

/// The piston of a compression or a loaded bed (wall [`PISTON_WALL`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Piston {
    /// Height of its face above the floor, m.
    pub z_m: f64,
    /// Its velocity this step (negative: down), m/s.
    pub v_m_per_s: f64,
    /// The force it holds, N.
    pub target_force_n: f64,
    /// Fastest it moves, m/s.
    pub speed_max_m_per_s: f64,
    /// At rest below this unbalanced-force ratio.
    pub rest_unbalanced_force: f64,
    pub hold_min_s: f64,
    pub hold_max_s: f64,
    pub stiffening: Option<Stiffening>,
    /// Time the overlap guard ([`PISTON_OVERLAP_GUARD_DP`]) has held it back while it was
    /// short of the target, s.
    pub stalled_s: f64,
}

/// Where a scene is: everything besides the simulation that a checkpoint must restore.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SceneState {
    pub phase: Phase,
    pub inserted: usize,
    pub batch: u64,
    pub next_batch_s: f64,
    pub phase_start_s: f64,
    pub settle_until_s: f64,
    /// The piston, once placed.
    pub piston: Option<Piston>,
    pub container_radius_m: f64,
    pub body_steps: u64,
    pub wall_s: f64,
    pub next_vtk_s: f64,
    pub vtk_frame: u32,
    pub warnings: Vec<String>,
    pub settled: bool,
    pub stop_reason: String,
    pub seed: u64,
    /// The compression lattice's staged release ([`super::release`]).
    pub release: ReleaseState,
    /// The run's figures at the end of each finished phase, in order (cumulative).
    pub phase_ends: Vec<PhaseMark>,
    /// Body-steps of sleeping bodies ([`crate::dem::sim::sleep`]) so far.
    pub asleep_body_steps: u64,
}

/// Where a run stood when a phase ended (cumulative counters, differenced into
/// [`PhaseStats`] for the report).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseMark {
    pub phase: Phase,
    pub at: PhaseCounts,
}

/// A scene being run.
pub struct SceneRun {
    pub cfg: SceneConfig,
    pub spec: BodySpec,
    pub sim: Sim,
    pub state: SceneState,
    pub fidelity: Fidelity,
    ts: TimeStep,
    /// The compression's lattice (drawn once from the seed; not stored in checkpoints).
    lattice: Option<LatticeFill>,
}

impl SceneRun {
    /// Sets up a scene (walls, time step); bodies come in as the run proceeds.
    pub fn new(
        cfg: &SceneConfig,
        spec: &BodySpec,
        seed: u64,
        fidelity: Fidelity,
    ) -> Result<SceneRun> {
        let cfg = cfg.clone();
        cfg.validate("scene")?;
        if spec.templates.is_empty()
            || spec.templates.len() != spec.weights.len()
            || spec.weights.iter().any(|w| !(w.is_finite() && *w > 0.0))
        {
            return Err(Error::input(
                "bodies",
                "templates and weights do not match",
                "give one positive weight per template",
            ));
        }
        if spec.count == 0 {
            return Err(Error::input(
                "--count",
                "0 bodies",
                "give --count N with N >= 1",
            ));
        }
        let ts = time_step(&cfg, spec)?;
        let law = cfg.law();
        let dp_min = spec.dp_min_m() * (1.0 - cfg.particles.polydispersity);
        let radius = 0.5 * cfg.container.diameter.diameter_m(spec.length_max_m());
        let rb = spec.reach_m(cfg.particles.polydispersity);
        if radius < 1.5 * rb {
            return Err(Error::input(
                "[container]",
                format!(
                    "the cylinder radius {:.1} mm does not hold a particle of bounding radius {:.1} mm",
                    radius * 1e3,
                    rb * 1e3
                ),
                "make the container wider or the particles smaller",
            ));
        }
        let params = SimParams {
            law,
            dt_s: ts.dt_s,
            gravity_m_per_s2: Vec3::new(0.0, 0.0, -cfg.time.gravity_m_per_s2),
            integrator: cfg.time.integrator,
            skin_m: cfg.time.skin_per_dp * dp_min,
            blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
            merge_contacts: cfg.contact.merge,
            dashpot_velocity: cfg.time.dashpot_velocity,
        };
        let walls = vec![
            Wall::Plane {
                point_m: Vec3::zeros(),
                normal: Vec3::z(),
                velocity_m_per_s: Vec3::zeros(),
            },
            Wall::Cylinder {
                center_x_m: 0.0,
                center_y_m: 0.0,
                radius_m: radius,
            },
        ];
        let mut sim = Sim::new(params, spec.templates.clone(), walls)?;
        sim.set_sleep(cfg.sleep.params(fidelity));
        let mut warnings = Vec::new();
        if ts.dt_s > ts.tcol_s / 20.0 * (1.0 + 1e-9) {
            // Measured (docs/dem.md, "Tetrapods are not spheres here"): at tcol/10 a tip's
            // dashpot spans ~3 steps and 500 tetrapods pack 0.02 denser in the core than at
            // tcol/20 or paper, where spheres move by 0.002.
            let clusters = if spec.templates.iter().any(|t| !t.sphere) {
                "; for bodies of several capsules the core porosity can come out ~0.02 low (measured on 500 of the study's tetrapods: trimmed 0.665 at tcol/10, 0.685 at tcol/20, 0.688 at paper): use --fidelity standard or paper for a porosity to quote"
            } else {
                ""
            };
            warnings.push(format!(
                "dt {:.3e} s is above SPEC's tcol/20 = {:.3e} s: stable, but less accurate than the study's setting{clusters}",
                ts.dt_s,
                ts.tcol_s / 20.0
            ));
        }
        let state = SceneState {
            phase: Phase::Insert,
            inserted: 0,
            batch: 0,
            next_batch_s: 0.0,
            phase_start_s: 0.0,
            settle_until_s: 0.0,
            piston: None,
            container_radius_m: radius,
            body_steps: 0,
            wall_s: 0.0,
            next_vtk_s: 0.0,
            vtk_frame: 0,
            warnings,
            settled: false,
            stop_reason: String::new(),
            seed,
            release: ReleaseState::default(),
            phase_ends: Vec::new(),
            asleep_body_steps: 0,
        };
        Ok(SceneRun {
            cfg,
            spec: spec.clone(),
            sim,
            state,
            fidelity,
            ts,
            lattice: None,
        })
    }

    /// Inserts the next pour batch ([`pour_batch`]).
    fn insert_batch(&mut self) -> Result<()> {
        let Some(p) = self.cfg.pour().cloned() else {
            return Err(Error::Internal(
                "a pour batch in a compression scene".into(),
            ));
        };
        let n = (p.batch_grid as usize)
            .pow(2)
            .min(self.spec.count - self.state.inserted);
        let existing: Vec<Vec3> = (0..self.sim.n_bodies())
            .map(|i| self.sim.position(i))
            .collect();
        let draws = pour_batch(
            &self.cfg,
            &self.spec,
            self.state.seed,
            self.state.batch,
            self.state.inserted,
            n,
            self.state.container_radius_m,
            &existing,
        )?;
        for d in draws {
            self.sim.add_body(
                d.template,
                d.scale,
                d.position_m,
                d.orientation,
                d.velocity_m_per_s,
                Vec3::zeros(),
            )?;
        }
        self.state.inserted += n;
        self.state.batch += 1;
        self.state.next_batch_s = self.state.batch as f64 * p.batch_interval_s;
        Ok(())
    }

    /// Compression scene: the bodies of [`lattice_fill`], released layer by layer
    /// ([`super::release`]); once all are in, the settle time from the last layer's height.
    /// Returns true when every layer is released.
    fn fill_lattice(&mut self) -> Result<bool> {
        let Some(c) = self.cfg.compress().cloned() else {
            return Err(Error::Internal("a lattice fill in a pour scene".into()));
        };
        let fill = match self.lattice.take() {
            Some(f) => f,
            None => lattice_fill(
                &self.cfg,
                &self.spec,
                self.state.seed,
                self.state.container_radius_m,
            )?,
        };
        let n = self.spec.count;
        if self.state.release.layers() == 0 {
            let rc = self.state.container_radius_m;
            let diameter = 2.0 * rc;
            let packed_height = n as f64 * self.spec.templates[0].volume_m3
                / (0.6 * std::f64::consts::PI * rc * rc);
            if packed_height < 2.0 * diameter {
                self.state.warnings.push(format!(
                    "the packing will be about {:.0} mm high, less than 2 × the diameter {:.0} mm that SPEC §4 asks for: raise --count",
                    packed_height * 1e3,
                    diameter * 1e3
                ));
            }
        }
        let done = self.release_lattice_layers(&fill);
        let top_m = fill.top_m;
        self.lattice = Some(fill);
        if !done? {
            return Ok(false);
        }
        let g = self.cfg.time.gravity_m_per_s2.max(1e-9);
        let top = top_m - self.state.release.last_lowered_m;
        self.state.settle_until_s =
            self.sim.time_s() + c.settle_time_factor * (2.0 * top / g).sqrt();
        Ok(true)
    }

    fn total_estimate_s(&self) -> f64 {
        let piston_s = 0.05;
        match self.cfg.kind() {
            SceneKind::Pour => {
                let Some(p) = self.cfg.pour() else {
                    return 0.0;
                };
                let g = (p.batch_grid * p.batch_grid) as f64;
                let load = if self.cfg.load.is_some() {
                    piston_s
                } else {
                    0.0
                };
                (self.spec.count as f64 / g).ceil().max(1.0) * p.batch_interval_s
                    - p.batch_interval_s
                    + p.settle_max_s
                    + load
            }
            SceneKind::Compress => self.state.settle_until_s.max(self.sim.time_s()) + piston_s,
        }
    }

    /// The piston a settled bed gets, with the load phase's stiffening (None: no piston).
    fn piston_for(&self) -> Result<Option<(Piston, Option<f64>)>> {
        let rc = self.state.container_radius_m;
        let area = std::f64::consts::PI * rc * rc;
        let bodies = Packing::body_records(&self.sim);
        let top = packing::bed_top_m(&bodies);
        let dp = self.spec.dp_min_m();
        let z_m = top + 0.5 * dp;
        if let Some(l) = &self.cfg.load {
            let target = l.pressure_kpa * 1e3 * area;
            // Expected mean contact force at pressure p (stress–force relation of a granular
            // assembly, σ = (1/V) Σ f ⊗ ℓ, with the branch length ℓ taken as the body's
            // volume-equivalent diameter, which errs towards stiffer): f ≈ 6 p V_p / (z φ ℓ).
            let eps = packing::porosity_between(&self.spec.templates, &bodies, rc, 0.0, top);
            let phi = (1.0 - eps).clamp(0.05, 0.75);
            let contacts = self.sim.contacts();
            let pair = contacts.iter().filter(|c| c.body_j.is_some()).count();
            let z = (2.0 * pair as f64 / self.sim.n_bodies().max(1) as f64).max(4.0);
            let v_p = self
                .spec
                .templates
                .iter()
                .map(|t| t.volume_m3)
                .fold(0.0, f64::max);
            let l_m = (6.0 * v_p / std::f64::consts::PI).cbrt();
            let f_mean = 6.0 * l.pressure_kpa * 1e3 * v_p / (z * phi * l_m);
            let kn_load = 2.0 * f_mean / (l.overlap_dp * dp);
            let kn_now = self.sim.params.law.kn_n_per_m;
            let stiffen = (kn_load > kn_now).then_some(kn_load);
            return Ok(Some((
                Piston {
                    z_m,
                    v_m_per_s: -l.piston_speed_m_per_s,
                    target_force_n: target,
                    speed_max_m_per_s: l.piston_speed_m_per_s,
                    rest_unbalanced_force: l.rest_unbalanced_force,
                    hold_min_s: 0.0,
                    hold_max_s: l.hold_max_s,
                    stiffening: None,
                    stalled_s: 0.0,
                },
                stiffen,
            )));
        }
        Ok(self.cfg.compress().map(|c| {
            (
                Piston {
                    z_m,
                    v_m_per_s: -c.piston_speed_m_per_s,
                    target_force_n: c.target_force_n,
                    speed_max_m_per_s: c.piston_speed_m_per_s,
                    rest_unbalanced_force: c.rest_unbalanced_force,
                    hold_min_s: c.hold_s,
                    hold_max_s: c.hold_max_s,
                    stiffening: None,
                    stalled_s: 0.0,
                },
                None,
            )
        }))
    }

    /// Places the piston above the settled bed (and starts the stiffening of a load phase).
    fn start_piston(&mut self, mut piston: Piston, kn_to: Option<f64>) -> Result<()> {
        let t = self.sim.time_s();
        if let Some(kn_to) = kn_to {
            let law0 = self.sim.params.law;
            let law1 = crate::dem::ContactLaw {
                kn_n_per_m: kn_to,
                kt_n_per_m: law0.kt_n_per_m * kn_to / law0.kn_n_per_m,
                ..law0
            };
            let ts1 = time_step_with(&self.cfg, &self.spec, &law1, None)?;
            let dt = self.sim.params.dt_s.min(ts1.dt_s);
            self.sim.set_time_step(dt);
            self.ts = TimeStep {
                dt_s: dt,
                tcol_s: ts1.tcol_s,
                dt_stable_max_s: ts1.dt_stable_max_s,
            };
            // Twenty collision times of the softer contact: slow enough for the bed to relax
            // as it stiffens (its elastic energy is shed through the dashpots, not the bodies).
            let duration_s = 20.0 * time_step(&self.cfg, &self.spec)?.tcol_s;
            piston.stiffening = Some(Stiffening {
                kn_from_n_per_m: law0.kn_n_per_m,
                kn_to_n_per_m: kn_to,
                start_s: t,
                duration_s,
            });
        }
        self.sim.add_wall(Wall::Plane {
            point_m: Vec3::new(0.0, 0.0, piston.z_m),
            normal: -Vec3::z(),
            velocity_m_per_s: Vec3::new(0.0, 0.0, piston.v_m_per_s),
        })?;
        self.state.piston = Some(piston);
        self.state.phase = Phase::Approach;
        self.state.phase_start_s = t;
        Ok(())
    }

    /// One servo step of the piston: stiffening, force error → velocity, move.
    fn servo_piston(&mut self) {
        let f = self.piston_force();
        let t = self.sim.time_s();
        let dt = self.sim.params.dt_s;
        let Some(p) = self.state.piston.as_mut() else {
            return;
        };
        if let Some(s) = p.stiffening {
            let kn = s.kn_at(t);
            if kn != self.sim.params.law.kn_n_per_m {
                let law = self.sim.params.law;
                self.sim
                    .set_stiffness(kn, law.kt_n_per_m * kn / law.kn_n_per_m);
            }
        }
        let err = ((p.target_force_n - f) / p.target_force_n).clamp(-1.0, 1.0);
        p.v_m_per_s = -p.speed_max_m_per_s * err;
        if p.v_m_per_s < 0.0 && self.sim.last.max_overlap_dp > PISTON_OVERLAP_GUARD_DP {
            p.v_m_per_s = 0.0;
            p.stalled_s += dt;
        }
        p.z_m += p.v_m_per_s * dt;
        let (z, v) = (p.z_m, p.v_m_per_s);
        self.sim.set_wall(
            PISTON_WALL,
            Wall::Plane {
                point_m: Vec3::new(0.0, 0.0, z),
                normal: -Vec3::z(),
                velocity_m_per_s: Vec3::new(0.0, 0.0, v),
            },
        );
    }

    /// Advances the scene's phase logic before a step. Returns false when done.
    pub(crate) fn advance_phase(&mut self) -> Result<bool> {
        let t = self.sim.time_s();
        match self.state.phase {
            Phase::Done => return Ok(false),
            Phase::Insert => match self.cfg.kind() {
                SceneKind::Pour => {
                    if t >= self.state.next_batch_s - 1e-12 {
                        self.insert_batch()?;
                        if self.state.inserted >= self.spec.count {
                            self.state.phase = Phase::Settle;
                            self.state.phase_start_s = t;
                        }
                    }
                }
                SceneKind::Compress => {
                    if self.fill_lattice()? {
                        self.state.phase = Phase::Settle;
                        self.state.phase_start_s = t;
                    }
                }
            },
            Phase::Settle => {
                let settled = match self.cfg.pour() {
                    Some(p) => {
                        let since = t - self.state.phase_start_s;
                        let ke_body =
                            self.sim.kinetic_energy_j() / self.sim.n_bodies().max(1) as f64;
                        if since >= p.settle_min_s && ke_body < p.settle_ke_per_body_j {
                            self.state.settled = true;
                            self.state.stop_reason = format!(
                                "settled: kinetic energy per body {ke_body:.2e} J < {:.1e} J",
                                p.settle_ke_per_body_j
                            );
                            true
                        } else if since >= p.settle_max_s {
                            self.state.settled = ke_body < p.settle_ke_per_body_j;
                            self.state.stop_reason = format!(
                                "settle time {:.3} s reached (kinetic energy per body {ke_body:.2e} J)",
                                p.settle_max_s
                            );
                            true
                        } else {
                            false
                        }
                    }
                    None => t >= self.state.settle_until_s,
                };
                if settled {
                    match self.piston_for()? {
                        Some((piston, kn_to)) => {
                            self.state.settled = false;
                            self.start_piston(piston, kn_to)?;
                        }
                        None => self.state.phase = Phase::Done,
                    }
                }
            }
            Phase::Approach | Phase::Hold => {
                let Some(p) = self.state.piston else {
                    return Err(Error::Internal("a piston phase without a piston".into()));
                };
                let f = self.piston_force();
                let within = (f - p.target_force_n).abs() <= FORCE_TOLERANCE * p.target_force_n;
                if self.state.phase == Phase::Approach {
                    if within || f > p.target_force_n {
                        self.state.phase = Phase::Hold;
                        self.state.phase_start_s = t;
                    } else if p.stalled_s > p.hold_max_s {
                        return Err(Error::numerical(
                            "compression",
                            format!(
                                "the piston stalled for {:.3} s at {f:.1} N of its {:.1} N target: the deepest contact overlap reached {:.2} capsule diameters (the piston stops at {PISTON_OVERLAP_GUARD_DP:.2}), so the load rests on a few contacts: the bed is too thin or too sparse for the piston",
                                p.stalled_s, p.target_force_n, self.sim.last.max_overlap_dp
                            ),
                            "raise --count (or the bed height), lower the target force or design load, or raise kn_n_per_m",
                        ));
                    } else if p.z_m <= 0.0 {
                        return Err(Error::numerical(
                            "compression",
                            "the piston reached the floor without the target force",
                            "lower the target force (or the design load) or raise --count",
                        ));
                    }
                } else {
                    let held = t - self.state.phase_start_s;
                    let ke_body = self.sim.kinetic_energy_j() / self.sim.n_bodies().max(1) as f64;
                    let unbalanced = self.sim.last.unbalanced_force_ratio;
                    let stiff_done = p.stiffening.is_none_or(|s| t >= s.start_s + s.duration_s);
                    if held >= p.hold_min_s
                        && within
                        && stiff_done
                        && unbalanced < p.rest_unbalanced_force
                    {
                        self.state.settled = true;
                        self.state.stop_reason = format!(
                            "at rest under the piston: {f:.1} N (target {:.1} N), unbalanced force {unbalanced:.1e} < {:.1e} (kinetic energy per body {ke_body:.2e} J)",
                            p.target_force_n, p.rest_unbalanced_force
                        );
                        self.state.phase = Phase::Done;
                    } else if held >= p.hold_max_s {
                        self.state.settled = false;
                        self.state.stop_reason = format!(
                            "piston held {:.3} s without rest: {f:.1} N (target {:.1} N), unbalanced force {unbalanced:.1e}",
                            p.hold_max_s, p.target_force_n
                        );
                        self.state.warnings.push(format!(
                            "the bed did not come to rest under the piston within {:.2} s (force {f:.1} N against {:.1} N, unbalanced force {unbalanced:.1e} > {:.1e}): its contact forces still carry dynamics; raise hold_max_s",
                            p.hold_max_s, p.target_force_n, p.rest_unbalanced_force
                        ));
                        self.state.phase = Phase::Done;
                    }
                }
                if self.state.phase != Phase::Done {
                    self.servo_piston();
                }
            }
        }
        Ok(self.state.phase != Phase::Done)
    }

    /// Upward force of the packing on the piston, N (0 before it is placed).
    pub fn piston_force(&self) -> f64 {
        if self.state.piston.is_some() && self.sim.walls.len() > PISTON_WALL {
            self.sim.last.wall_force_n[PISTON_WALL].z
        } else {
            0.0
        }
    }

    /// Runs to the end (or until `max_steps` more steps, for tests of interruption).
    pub fn run(&mut self, opts: &mut RunOptions, max_steps: Option<u64>) -> Result<bool> {
        let start = Instant::now();
        let wall_before = self.state.wall_s;
        let mut last_ckpt = Instant::now();
        let mut last_progress = Instant::now();
        let mut steps_at_progress = self.sim.steps();
        let budget_steps = max_steps.map(|m| self.sim.steps() + m);
        const CHECK_EVERY: u64 = 100;
        loop {
            let (phase_before, dt_before) = (self.state.phase, self.sim.params.dt_s);
            let go = self.advance_phase()?;
            if self.state.phase != phase_before {
                self.state.wall_s = wall_before + start.elapsed().as_secs_f64();
                // The step the phase ran at: starting the piston may already have lowered it.
                self.mark_phase_end(phase_before, dt_before);
            }
            if !go {
                break;
            }
            // Only the piston's hold reads the unbalanced-force ratio.
            self.sim
                .set_measure_balance(matches!(self.state.phase, Phase::Approach | Phase::Hold));
            // A blow-up names the scene's phase: a settle's impacts and a piston's push have
            // different cures.
            self.sim.step().map_err(|e| match e {
                Error::Numerical { what, problem, fix } => Error::Numerical {
                    what: format!("{what}, {} phase", self.state.phase.name()),
                    problem,
                    fix,
                },
                e => e,
            })?;
            self.state.body_steps += self.sim.n_bodies() as u64;
            self.state.asleep_body_steps += self.sim.asleep_after_step() as u64;
            self.sim.check_energy(0.02)?;
            if self.sim.steps() % CHECK_EVERY == 0 {
                self.state.wall_s = wall_before + start.elapsed().as_secs_f64();
                if let Some(dir) = &opts.vtk_dir {
                    if self.sim.time_s() >= self.state.next_vtk_s {
                        self.write_vtk_frame(dir)?;
                    }
                }
                if let Some(path) = &opts.checkpoint {
                    if last_ckpt.elapsed().as_secs_f64() >= opts.checkpoint_interval_s {
                        checkpoint::write(path, &self.checkpoint(), &opts.inputs)?;
                        last_ckpt = Instant::now();
                    }
                }
                if let Some(cb) = opts.progress.as_mut() {
                    let el = last_progress.elapsed().as_secs_f64();
                    if el >= 0.2 {
                        let sps = (self.sim.steps() - steps_at_progress) as f64 / el;
                        cb(&Progress {
                            phase: match self.state.phase {
                                Phase::Insert => "insert",
                                Phase::Settle => "settle",
                                Phase::Approach => "load",
                                Phase::Hold => "hold",
                                Phase::Done => "done",
                            },
                            simulated_s: self.sim.time_s(),
                            total_s: self.total_estimate_s(),
                            steps: self.sim.steps(),
                            bodies: self.sim.n_bodies(),
                            steps_per_s: sps,
                            memory_bytes: self.sim.memory_bytes(),
                        });
                        last_progress = Instant::now();
                        steps_at_progress = self.sim.steps();
                    }
                }
            }
            if budget_steps.is_some_and(|b| self.sim.steps() >= b) {
                self.state.wall_s = wall_before + start.elapsed().as_secs_f64();
                return Ok(false);
            }
        }
        self.state.wall_s = wall_before + start.elapsed().as_secs_f64();
        if let Some(dir) = &opts.vtk_dir {
            self.write_vtk_frame(dir)?;
        }
        if let Some(path) = &opts.checkpoint {
            checkpoint::write(path, &self.checkpoint(), &opts.inputs)?;
        }
        Ok(true)
    }

    /// The run's counters as they stand now, with the step `dt_s`.
    fn counts_now(&self, dt_s: f64) -> PhaseCounts {
        PhaseCounts {
            steps: self.sim.steps(),
            simulated_s: self.sim.time_s(),
            wall_s: self.state.wall_s,
            body_steps: self.state.body_steps,
            asleep_body_steps: self.state.asleep_body_steps,
            neighbor_builds: self.sim.neighbor_builds(),
            dt_s,
        }
    }

    /// Records the end of `phase`, which stepped at `dt_s`.
    fn mark_phase_end(&mut self, phase: Phase, dt_s: f64) {
        let at = self.counts_now(dt_s);
        self.state.phase_ends.push(PhaseMark { phase, at });
    }

    /// Per-phase figures: the finished phases, then the current one if the run stopped in it.
    pub fn phase_stats(&self) -> Vec<PhaseStats> {
        let mut marks = self.state.phase_ends.clone();
        if self.state.phase != Phase::Done {
            marks.push(PhaseMark {
                phase: self.state.phase,
                at: self.counts_now(self.sim.params.dt_s),
            });
        }
        let mut before = PhaseCounts::default();
        marks
            .into_iter()
            .map(|m| {
                let counts = m.at.since(&before);
                before = m.at;
                PhaseStats {
                    phase: m.phase.name().to_string(),
                    counts,
                }
            })
            .collect()
    }

    fn write_vtk_frame(&mut self, dir: &Path) -> Result<()> {
        let path = dir.join(format!("bodies_{:05}.vtk", self.state.vtk_frame));
        vtk::write_bodies(&path, &self.sim)?;
        if self.state.vtk_frame == 0 {
            let h = self.cfg.container.height_mm.map_or_else(
                || packing::bed_top_m(&Packing::body_records(&self.sim)),
                |h| h * 1e-3,
            );
            vtk::write_container(&dir.join("container.vtk"), self.state.container_radius_m, h)?;
        }
        self.state.vtk_frame += 1;
        self.state.next_vtk_s = self.sim.time_s() + self.cfg.output.vtk_frame_interval_s;
        Ok(())
    }

    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            cfg: self.cfg.clone(),
            spec: self.spec.clone(),
            fidelity: self.fidelity,
            scene: self.state.clone(),
            sim: self.sim.state(),
        }
    }

    /// A run restored from a checkpoint.
    pub fn from_checkpoint(c: Checkpoint) -> Result<SceneRun> {
        let ts = time_step(&c.cfg, &c.spec)?;
        let mut run = SceneRun {
            sim: Sim::from_state(c.sim)?,
            cfg: c.cfg,
            spec: c.spec,
            state: c.scene,
            fidelity: c.fidelity,
            ts,
            lattice: None,
        };
        run.ts.dt_s = run.sim.params.dt_s;
        Ok(run)
    }

    /// The finished packing.
    pub fn packing(&self, threads: usize) -> Packing {
        let sim = &self.sim;
        let bodies = Packing::body_records(sim);
        let contacts = sim.contacts();
        let radius = self.state.container_radius_m;
        let top = match &self.state.piston {
            Some(p) => p.z_m,
            None => packing::bed_top_m(&bodies),
        };
        let n = sim.n_bodies().max(1);
        let run = RunFigures {
            steps: sim.steps(),
            simulated_s: sim.time_s(),
            wall_s: self.state.wall_s,
            body_steps: self.state.body_steps,
            capsule_steps: self.state.body_steps * sim.n_capsules() as u64 / n as u64,
            threads,
            seed: self.state.seed,
            dt_s: sim.params.dt_s,
            tcol_s: self.ts.tcol_s,
            dt_stable_max_s: self.ts.dt_stable_max_s,
            integrator: sim.params.integrator.name().to_string(),
            fidelity: self.fidelity.name().to_string(),
            kinetic_energy_j: sim.kinetic_energy_j(),
            max_overlap_dp_run: Some(sim.max_overlap_dp_run()),
            neighbor_builds: sim.neighbor_builds(),
            pair_steps_listed: sim.pair_steps_listed(),
            pair_steps_skipped: sim.pairs_skipped(),
            settled: self.state.settled,
            stop_reason: self.state.stop_reason.clone(),
            features: Some(sim.features),
            memory_bytes: sim.memory_bytes(),
            warnings: self.state.warnings.clone(),
            phases: self.phase_stats(),
        };
        let container = Container {
            radius_m: radius,
            floor_z_m: 0.0,
            height_m: self.cfg.container.height_mm.map_or(top, |h| h * 1e-3),
            piston_z_m: self.state.piston.map(|p| p.z_m),
            piston_force_n: self.state.piston.map(|_| self.piston_force()),
            floor_force_n: -sim.last.wall_force_n[FLOOR_WALL].z,
        };
        Packing::assemble(
            self.spec.templates.clone(),
            bodies,
            contacts,
            container,
            self.cfg.clone(),
            top,
            run,
        )
    }
}
