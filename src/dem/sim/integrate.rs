//! The body pass and the integrators: each body sums its pair forces in list order, adds its
//! wall contacts (merged per physical contact) and gravity, integrates (velocity Verlet or the
//! study's third-order Adams–Bashforth), places its capsules and measures how far they moved
//! since the neighbour list was built. Bodies are independent, so the pass is parallel over
//! fixed chunks of bodies and bit-identical for any thread count.

use super::pairs::{PairOut, PairPassReport};
use super::sleep::{Frozen, FrozenWalls, PairSums, SleepParams};
use super::{BodyState, Kin, MAX_WALLS, Sim, StepReport};
use crate::dem::Vec3;
use crate::dem::body::BodyTemplate;
use crate::dem::law::LawCoefficients;
use crate::dem::neighbor::CapsuleWorld;
use crate::dem::rotation::{Quat, free_rotation, omega_from_l};
use crate::dem::walls::{Wall, WallContact, WallScratch, body_wall_contacts, sphere_wall_contact};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Bodies per parallel work item.
pub(super) const BODY_CHUNK: usize = 64;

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

/// Which velocity the forces of a Verlet step see (dashpots, the tangential spring's rate).
///
/// Leapfrog knows the half-step velocity `v½`; the full-step velocity is not known until the
/// forces are. `Predicted` extrapolates it, `v½ + a·dt/2` with the last step's acceleration,
/// which keeps the velocity-dependent forces second-order in dt; `HalfStep` takes `v½` itself
/// (first-order in the dashpots, as LAMMPS's and LIGGGHTS's velocity Verlet does: their
/// forces see the velocity after the first half kick, which is `v½`).
///
/// Why both: a dashpot of rate `γ` (force −γ·m·v) is stable under `Predicted` only while
/// `γ·dt < 1`, under `HalfStep` while `γ·dt < 2` (the two-step recurrences of a pure
/// dashpot: derived in docs/dem.md, "The dashpot's velocity"). Where many contacts damp a
/// light body through long lever arms (a bed of stars under a piston), `γ·dt` of the
/// network passes 1 at `fast`'s dt = tcol/10, and the tangential forces reversed every step
/// without end; the half step damps them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DashpotVelocity {
    /// `v½ + a·dt/2` (and `L½ + τ·dt/2`): second-order, stable for `γ·dt < 1`.
    #[default]
    Predicted,
    /// `v½` (and `L½`): first-order in the dashpots, stable for `γ·dt < 2`.
    HalfStep,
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

/// Figures of one chunk of bodies, reduced in chunk order.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct BodyChunkStats {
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
    /// Σ |contact force| over the chunk's wall contacts (live and frozen), N, and their count
    /// (the pair contacts are summed by the pair pass).
    contact_force: f64,
    contact_count: u32,
    /// Bodies of the chunk asleep after this step.
    asleep: u32,
}

impl Sim {
    /// `pairs`: this step's pair pass (its contact forces join the unbalanced-force ratio).
    pub(super) fn body_pass(&mut self, pairs: &PairPassReport) -> Result<StepReport> {
        let p = &self.params;
        let ctx = BodyCtx {
            dt: p.dt_s,
            g: p.gravity_m_per_s2,
            g_norm: p.gravity_m_per_s2.norm(),
            coef: self.coef,
            integrator: p.integrator,
            predict: p.dashpot_velocity == DashpotVelocity::Predicted,
            rot: self.features.rotation,
            wall_fric: self.features.wall_tangential_history,
            walls: &self.walls,
            templates: &self.templates,
            nl_start: &self.nl.start,
            nl_entries: &self.nl.entries,
            out: &self.out,
            filled: &self.filled,
            live: &self.live,
            k: self.k_slots,
            sleep: self.sleep,
            balance: self.measure_balance,
            quiet_steps: self.sleep.map_or(0, |s| s.quiet_steps(p.dt_s)),
        };
        let k = self.k_slots;
        let nw = self.walls.len();
        let sleep = self.sleep.is_some();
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
                    if sleep {
                        ctx.chunk::<true>(c * BODY_CHUNK, kn, bd, cp, rf, wh, st)
                    } else {
                        ctx.chunk::<false>(c * BODY_CHUNK, kn, bd, cp, rf, wh, st)
                    }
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
                    if sleep {
                        ctx.chunk::<true>(c * BODY_CHUNK, kn, bd, cp, rf, &mut [], st)
                    } else {
                        ctx.chunk::<false>(c * BODY_CHUNK, kn, bd, cp, rf, &mut [], st)
                    }
                });
        }
        let mut rep = StepReport::default();
        let mut disp2: f64 = 0.0;
        let mut bad = 0u32;
        let mut wall_body = 0u32;
        let (mut net, mut contact, mut contact_n) =
            (0.0f64, pairs.contact_force_n, pairs.contact_ends);
        self.asleep_after_step = self.bstats.iter().map(|s| s.asleep as usize).sum();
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
        if self.measure_balance && contact_n > 0 && contact > 0.0 {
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
}

/// Read-only context of the body pass.
pub(super) struct BodyCtx<'a> {
    dt: f64,
    g: Vec3,
    /// |g|, m/s².
    g_norm: f64,
    coef: LawCoefficients,
    integrator: Integrator,
    /// The forces see the predicted full-step velocity ([`DashpotVelocity`]).
    predict: bool,
    rot: bool,
    wall_fric: bool,
    walls: &'a [Wall],
    templates: &'a [BodyTemplate],
    nl_start: &'a [u32],
    nl_entries: &'a [u32],
    out: &'a [PairOut],
    /// Per pair: its slot holds a force (empty: every slot does; `Sim::filled`).
    filled: &'a [u8],
    /// Per pair: evaluated this step (1) or frozen (0); see [`super::pairs::eval_pairs`].
    live: &'a [u8],
    k: usize,
    sleep: Option<SleepParams>,
    /// Measure the unbalanced-force ratio's sums.
    balance: bool,
    quiet_steps: u32,
}

impl BodyCtx<'_> {
    /// The sum of a body's pair slots (`entries`: its list entries, in list order); the force
    /// magnitudes (a square root per slot) only when sleeping needs them.
    #[inline(always)]
    fn sum_slots<const SLEEP: bool>(&self, entries: &[u32]) -> PairSums {
        let mut s = PairSums::default();
        for &e in entries {
            let p = (e >> 1) as usize;
            // A pair whose slot is not filled has no force (an empty `filled`: all are).
            if !self.filled.is_empty() && self.filled[p] == 0 {
                continue;
            }
            let o = &self.out[p];
            if e & 1 == 0 {
                s.force_n -= o.f;
                s.torque_n_m += o.ti;
            } else {
                s.force_n += o.f;
                s.torque_n_m += o.tj;
            }
            if SLEEP {
                let fm = o.f.norm();
                if fm > 0.0 {
                    s.contact_force_n += fm;
                    s.contacts += 1;
                }
            }
        }
        s
    }

    /// `SLEEP`: sleeping is on (`self.sleep` is Some); off, the rest bookkeeping is compiled
    /// out of the loop every body walks.
    #[allow(clippy::too_many_arguments)]
    fn chunk<const SLEEP: bool>(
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
        // The thread's wall buffers, kept across chunks and steps (handed back below).
        let mut wall_scratch = WALL_SCRATCH.take();
        for (bl, (kb, bd)) in kin.iter_mut().zip(bodies.iter_mut()).enumerate() {
            let b = first + bl;
            let (s0, s1) = (self.nl_start[b] as usize, self.nl_start[b + 1] as usize);
            let entries = &self.nl_entries[s0..s1];
            // A sleeper whose pairs were all frozen by this pass has the slots it had.
            let sealed = |e: &[u32]| {
                self.live.len() == self.out.len()
                    && e.iter().all(|&e| self.live[(e >> 1) as usize] == 0)
            };
            if kb.asleep && bd.rest.frozen.is_none() {
                // A checkpoint of an older version kept no frozen record: start from rest.
                kb.asleep = false;
            }
            let ps = if kb.asleep {
                match bd.rest.frozen.as_deref_mut() {
                    Some(fr) => match fr.pairs {
                        Some(ps) if sealed(entries) => ps,
                        _ => {
                            let ps = self.sum_slots::<true>(entries);
                            fr.pairs = Some(ps);
                            ps
                        }
                    },
                    None => unreachable!("a sleeping body has its frozen record"),
                }
            } else {
                self.sum_slots::<SLEEP>(entries)
            };
            let mut f = ps.force_n;
            let mut t = ps.torque_n_m;
            // Σ |contact force| on this body, N (the load that sleeping compares with).
            let mut carried = ps.contact_force_n;
            let tmpl = &self.templates[bd.template as usize];
            let m = kb.m;
            let weight = m * self.g_norm;
            let r_bound = tmpl.bounding_radius_m * bd.scale;
            if kb.asleep {
                // Frozen: its walls as they were, its pairs to sleepers as they were, its pairs
                // to awake bodies live. It wakes (and moves from the next step) when the sum
                // leaves the thresholds.
                let fw = match bd.rest.frozen.as_deref() {
                    Some(fr) => fr.walls,
                    None => unreachable!("a sleeping body has its frozen record"),
                };
                carried += fw.contact_force_n;
                f += fw.force_n + self.g * m;
                t += fw.torque_n_m;
                st.elastic += fw.elastic_j;
                for w in 0..nw {
                    st.wall_force[w] += fw.on_wall_n[w];
                }
                st.wall_contacts += fw.contacts;
                st.contact_force += fw.contact_force_n;
                st.contact_count += fw.contacts;
                if self.balance {
                    st.net_force += f.norm();
                }
                st.pe -= m * self.g.dot(&kb.x);
                let stays = self
                    .sleep
                    .is_some_and(|sp| sp.holds(&f, &t, weight, carried, r_bound));
                if stays {
                    st.asleep += 1;
                } else {
                    kb.asleep = false;
                    bd.rest.quiet_steps = 0;
                    bd.rest.frozen = None;
                }
                continue;
            }
            let mut fw = FrozenWalls::default();
            let nc = tmpl.capsules.len();
            let body_caps = &caps[bl * k..bl * k + nc];
            let body_hist: &mut [Vec3] = if self.wall_fric {
                &mut wall_hist[bl * k * nw * 2..(bl + 1) * k * nw * 2]
            } else {
                &mut []
            };
            // A macro, not a closure: the closure went out of line when the lane pair kernel was
            // added elsewhere in the crate (perf: 4 % of all samples, ~8 % of the body pass).
            macro_rules! add {
                ($w:expr, $wall:expr, $c:expr) => {{
                    let (w, wall, c): (usize, &Wall, WallContact) = ($w, $wall, $c);
                    let fp = c.force;
                    let elastic = c.elastic;
                    st.elastic += elastic;
                    f += fp;
                    let fpn = if self.balance || SLEEP {
                        fp.norm()
                    } else {
                        0.0
                    };
                    // The frozen record is only read when sleeping is on.
                    if SLEEP {
                        fw.force_n += fp;
                        fw.elastic_j += elastic;
                        fw.on_wall_n[w] -= fp;
                        fw.contact_force_n += fpn;
                        fw.contacts += 1;
                    }
                    if self.rot {
                        let tp = c.moment;
                        t += tp;
                        if SLEEP {
                            fw.torque_n_m += tp;
                        }
                    }
                    st.wall_force[w] -= fp;
                    st.wall_work += fp.dot(&wall.velocity()) * dt;
                    st.wall_contacts += 1;
                    st.contact_force += fpn;
                    st.contact_count += 1;
                    let ratio = c.hit.overlap / (2.0 * c.radius);
                    if ratio > st.wall_ratio {
                        st.wall_ratio = ratio;
                        st.wall_body = b as u32;
                    }
                }};
            }
            // A sphere has one cap per wall, so nothing to merge: the direct check.
            let sphere = nc == 1 && body_caps[0].point;
            for (w, wall) in self.walls.iter().enumerate() {
                if sphere {
                    if let Some(c) = sphere_wall_contact(
                        &body_caps[0],
                        wall,
                        w,
                        body_hist,
                        kb,
                        &self.coef,
                        self.rot,
                        dt,
                    ) {
                        add!(w, wall, c);
                    }
                } else if wall.clear_of(&kb.x, r_bound) {
                    // Out of the wall's reach: no cap can touch it (most bodies, most steps).
                    // What the full check would leave: every cap's spring at this wall reset.
                    if self.wall_fric {
                        for slot in 0..nc {
                            let i = (slot * nw + w) * 2;
                            body_hist[i] = Vec3::zeros();
                            body_hist[i + 1] = Vec3::zeros();
                        }
                    }
                } else {
                    body_wall_contacts(
                        body_caps,
                        wall,
                        w,
                        nw,
                        body_hist,
                        kb,
                        &self.coef,
                        self.rot,
                        dt,
                        &mut wall_scratch,
                        |c| add!(w, wall, c),
                    );
                }
            }
            f += self.g * m;
            if self.balance {
                st.net_force += f.norm();
            }
            st.pe -= m * self.g.dot(&kb.x);
            match self.integrator {
                Integrator::Verlet => {
                    // Kick–drift on the half-step velocity; the forces of the next step see the
                    // velocity predicted at the full step (v½ + a·dt/2), which keeps velocity-
                    // dependent forces (dashpots, tangential springs) second-order, or the
                    // half-step velocity itself (stabler, [`DashpotVelocity`]).
                    let v_new = bd.v_half + f * (dt / m);
                    let v_mid = (bd.v_half + v_new) * 0.5;
                    st.ke += 0.5 * m * v_mid.norm_squared();
                    bd.v_half = v_new;
                    kb.x += v_new * dt;
                    kb.v = if self.predict {
                        v_new + f * (0.5 * dt / m)
                    } else {
                        v_new
                    };
                    if self.rot {
                        let l_old = bd.l;
                        bd.l += t * dt;
                        let l_pred = if self.predict {
                            bd.l + t * (0.5 * dt)
                        } else {
                            bd.l
                        };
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
            if let Some(sp) = self.sleep.as_ref().filter(|_| SLEEP) {
                carried += fw.contact_force_n;
                if sp.slow(&kb.v, &kb.w, r_bound) && sp.balanced(&f, &t, weight, carried, r_bound) {
                    bd.rest.quiet_steps = bd.rest.quiet_steps.saturating_add(1);
                    if bd.rest.quiet_steps >= self.quiet_steps {
                        kb.asleep = true;
                        kb.v = Vec3::zeros();
                        kb.w = Vec3::zeros();
                        bd.v_half = Vec3::zeros();
                        bd.l = Vec3::zeros();
                        bd.ab3 = Default::default();
                        bd.rest.frozen = Some(Box::new(Frozen {
                            walls: fw,
                            pairs: None,
                        }));
                    }
                } else {
                    bd.rest.quiet_steps = 0;
                }
            }
            st.asleep += u32::from(kb.asleep);
            let slots = &mut caps[bl * k..(bl + 1) * k];
            kb.travel_m += place_capsules(slots, tmpl, kb, bd, b as u32).sqrt();
            for s in 0..nc {
                let c = &slots[s];
                let r = &refs[bl * k + s];
                let d2 = (c.a - r[0]).norm_squared().max((c.b - r[1]).norm_squared());
                st.disp2 = st.disp2.max(d2);
            }
        }
        WALL_SCRATCH.set(wall_scratch);
    }
}

thread_local! {
    /// Each body-pass thread's wall-merge buffers ([`WallScratch`]).
    static WALL_SCRATCH: std::cell::Cell<WallScratch> = std::cell::Cell::new(WallScratch::default());
}

/// Places a body's capsules in the world; returns the squared distance the farthest-moving
/// axis end went from where the slots had it, m².
#[inline]
pub(super) fn place_capsules(
    slots: &mut [CapsuleWorld],
    t: &BodyTemplate,
    kb: &Kin,
    bd: &BodyState,
    body: u32,
) -> f64 {
    let s = bd.scale;
    if t.sphere {
        let moved2 = (kb.x - slots[0].a).norm_squared();
        slots[0] = CapsuleWorld {
            a: kb.x,
            b: kb.x,
            radius: t.capsules[0].radius_m * s,
            body,
            point: true,
        };
        return moved2;
    }
    let r = bd.q.matrix();
    let mut moved2 = 0.0f64;
    for (slot, c) in slots.iter_mut().zip(&t.capsules) {
        let a = kb.x + r * (c.a_m * s);
        let b = kb.x + r * (c.b_m * s);
        moved2 = moved2
            .max((a - slot.a).norm_squared())
            .max((b - slot.b).norm_squared());
        *slot = CapsuleWorld {
            a,
            b,
            radius: c.radius_m * s,
            body,
            point: c.a_m == c.b_m,
        };
    }
    moved2
}
