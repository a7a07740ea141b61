//! The pair pass: every listed capsule pair's contact force, merged into one force per
//! physical contact ([`super::merge`]).
//!
//! The list is sorted by body pair, so the capsule pairs of one body pair are contiguous, and
//! its parallel work items are cut only between body pairs (about [`PAIR_CHUNK`] pairs each,
//! boundaries fixed by the list, never by the thread count). A body pair with one listed
//! capsule pair (every sphere pair) takes the plain kernel; one with several is resolved as a
//! group: the geometry of each member, the merge rule, the weighted forces of its members.
//! Each item writes only its own slots, so the pass is bit-identical for any thread count.
//!
//! In scenes of several capsules per body a pair found apart is skipped until its two bodies
//! have travelled its gap (`NeighborList::gap_until`, [`Kin::travel_m`]): it cannot touch
//! earlier, and its force and spring stay the zeros its last evaluation left. With sleeping
//! off, only touching pairs' slots are written, and flagged (`Sim::filled`).

use super::merge::{
    Candidate, MergeScratch, Touch, adopt_springs, resolve, skipped, skipped_take_leaders_springs,
    soft_weights, soft_weights_and_touch,
};
use super::{Kin, Sim};
use crate::dem::Vec3;
use crate::dem::body::{BodyCapsule, BodyTemplate};
use crate::dem::law::{LawCoefficients, tangential_force};
use crate::dem::neighbor::CapsuleWorld;
#[cfg(test)]
use crate::dem::segment::segment_contact;
use crate::dem::segment::{SegmentContact, segment_contact_or_gap};
use serde::{Deserialize, Serialize};

/// Pairs per parallel work item, about (cut at the next body-pair boundary). Small enough
/// that 2 threads get ~40 items on a 2,500-sphere bed (1,024 gave 10 and a 1.7× speed-up;
/// 256 gives 1.9×, docs/dem.md).
pub const PAIR_CHUNK: usize = 256;

/// What one capsule pair puts on its two bodies.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct PairOut {
    /// Force on capsule j (−this on i), N.
    pub f: Vec3,
    pub ti: Vec3,
    pub tj: Vec3,
}

/// Figures of one work item, reduced in item order.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PairChunkStats {
    pub elastic: f64,
    pub max_ratio: f64,
    pub max_pair: u32,
    /// Physical contacts.
    pub contacts: u32,
    /// Σ |contact force| over the physical contacts counted at both bodies, N, and that
    /// count (the unbalanced-force ratio's denominator, [`super::StepReport`]).
    pub contact_force: f64,
    pub contact_ends: u32,
    /// Listed pairs skipped as apart by more than their bodies travelled.
    pub skipped: u32,
}

thread_local! {
    /// Each pair-pass thread's group buffers ([`GroupScratch`]).
    static GROUP_SCRATCH: std::cell::RefCell<GroupScratch> =
        std::cell::RefCell::new(GroupScratch::default());
}

/// Reused buffers of a group.
#[derive(Default)]
pub(crate) struct GroupScratch {
    /// The geometry of each candidate (indexed like `cands`).
    geometry: Vec<SegmentContact>,
    cands: Vec<Candidate>,
    member_of: Vec<usize>,
    winner_of: Vec<usize>,
    /// Each candidate's soft weight ([`soft_weights`]).
    weight: Vec<f64>,
    /// Each candidate's touch overlap, m ([`Touch`]): what caps its friction.
    touch: Touch,
    /// Per group leader (indexed like `cands`): Σ w·normal, Σ w·point, Σ w, Σ w·elastic, and
    /// the leader's overlap / dp.
    sums: Vec<(Vec3, Vec3, f64, f64, f64)>,
    merge: MergeScratch,
}

/// One physical contact found by [`eval_pairs`]: the list index of the pair carrying it, its
/// geometry, overlap / dp and spring energy.
pub(crate) struct PhysicalContact {
    pub pair: usize,
    pub geometry: SegmentContact,
    pub ratio: f64,
    pub elastic: f64,
    /// Force on j, N.
    pub force: Vec3,
}

impl Sim {
    /// The pair pass; returns the largest overlap / dp, its pair, the physical contacts and
    /// the elastic energy of their springs.
    pub(super) fn pair_pass(&mut self) -> PairPassReport {
        let caps = &self.caps;
        let half = &self.cap_half_m;
        let kin = &self.kin;
        let coef = self.coef;
        let dt = self.params.dt_s;
        let rot = self.features.rotation;
        let fric = self.features.pair_tangential_history;
        let balance = self.measure_balance;
        let lanes = self.lanes;
        // Every body one capsule: each body pair is one capsule pair.
        let one = self.k_slots == 1;
        let pairs = &self.nl.pairs;
        let bounds = &self.nl.chunks;
        let work = |_item: usize,
                    start: usize,
                    oc: &mut [PairOut],
                    hc: &mut [Vec3],
                    lc: &mut [u8],
                    gc: &mut [f64],
                    fc: &mut [u8],
                    st: &mut PairChunkStats| {
            *st = PairChunkStats::default();
            let pc = &pairs[start..start + oc.len()];
            let mut on = |p: PhysicalContact| {
                st.contacts += 1;
                st.elastic += p.elastic;
                if balance {
                    let fm = p.force.norm();
                    if fm > 0.0 {
                        st.contact_force += 2.0 * fm;
                        st.contact_ends += 2;
                    }
                }
                if p.ratio > st.max_ratio {
                    st.max_ratio = p.ratio;
                    st.max_pair = (start + p.pair) as u32;
                }
            };
            // The model's branches are taken once per item, not per pair.
            macro_rules! run {
                ($scratch:ident, $fric:literal, $rot:literal, $one:literal) => {
                    eval_pairs::<$fric, $rot, $one>(
                        pc, oc, hc, lc, gc, fc, caps, half, kin, &coef, dt, $scratch, balance,
                        lanes, &mut on,
                    )
                };
            }
            // The group buffers are the thread's, kept across items and steps: ~40 items a
            // step each allocating seven small vectors cost the pour's allocator every step.
            // (No item runs inside another on one thread, so the borrow never nests.)
            let (frozen, frozen_force, skipped) =
                GROUP_SCRATCH.with_borrow_mut(|s| match (fric, rot, one) {
                    (true, _, false) => run!(s, true, true, false),
                    (true, _, true) => run!(s, true, true, true),
                    (false, true, false) => run!(s, false, true, false),
                    (false, true, true) => run!(s, false, true, true),
                    (false, false, false) => run!(s, false, false, false),
                    (false, false, true) => run!(s, false, false, true),
                });
            st.skipped = skipped;
            st.contacts += frozen;
            st.contact_force += 2.0 * frozen_force;
            st.contact_ends += 2 * frozen;
        };
        let hist: &mut [Vec3] = if fric { &mut self.nl.history } else { &mut [] };
        let live: &mut [u8] = if self.sleep.is_some() {
            &mut self.live
        } else {
            &mut []
        };
        let slots = Slots {
            out: &mut self.out,
            hist,
            live,
            gap: &mut self.nl.gap_until,
            filled: &mut self.filled,
        };
        for_chunks(bounds, slots, &mut self.pstats, 0, &work);
        let mut r = PairPassReport::default();
        for s in &self.pstats {
            r.contacts += s.contacts;
            r.skipped += s.skipped as u64;
            r.elastic_j += s.elastic;
            r.contact_force_n += s.contact_force;
            r.contact_ends += s.contact_ends as u64;
            if s.max_ratio > r.max_ratio {
                r.max_ratio = s.max_ratio;
                r.max_pair = s.max_pair;
            }
        }
        r
    }
}

/// What the pair pass reports: the largest overlap / dp and its pair, the physical contacts,
/// the elastic energy of their springs, and Σ |contact force| over the contacts counted at
/// both bodies with that count.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PairPassReport {
    pub max_ratio: f64,
    pub max_pair: u32,
    pub contacts: u32,
    pub elastic_j: f64,
    pub contact_force_n: f64,
    pub contact_ends: u64,
    /// Listed pairs skipped as apart ([`crate::dem::neighbor::NeighborList::gap_until`]).
    pub skipped: u64,
}

/// The per-pair slots a work item writes: forces, springs (empty when the scene has no
/// tangential springs) and live flags (empty when sleeping is off).
struct Slots<'a> {
    out: &'a mut [PairOut],
    hist: &'a mut [Vec3],
    live: &'a mut [u8],
    gap: &'a mut [f64],
    filled: &'a mut [u8],
}

impl<'a> Slots<'a> {
    /// The slots of the first `at` pairs and of the rest.
    fn split_at(self, at: usize) -> (Slots<'a>, Slots<'a>) {
        fn cut<T>(v: &mut [T], at: usize) -> (&mut [T], &mut [T]) {
            if v.is_empty() {
                (&mut [], &mut [])
            } else {
                v.split_at_mut(at)
            }
        }
        let (o1, o2) = self.out.split_at_mut(at);
        let (h1, h2) = cut(self.hist, at);
        let (l1, l2) = cut(self.live, at);
        let (g1, g2) = cut(self.gap, at);
        let (f1, f2) = cut(self.filled, at);
        (
            Slots {
                out: o1,
                hist: h1,
                live: l1,
                gap: g1,
                filled: f1,
            },
            Slots {
                out: o2,
                hist: h2,
                live: l2,
                gap: g2,
                filled: f2,
            },
        )
    }
}

/// Runs `f(chunk, first_pair, out, history, live, stats)` on every work item of `bounds` (pair
/// indices, one more than items) in parallel; the slices are disjoint.
fn for_chunks<F>(
    bounds: &[u32],
    slots: Slots<'_>,
    stats: &mut [PairChunkStats],
    first_chunk: usize,
    f: &F,
) where
    F: Fn(
            usize,
            usize,
            &mut [PairOut],
            &mut [Vec3],
            &mut [u8],
            &mut [f64],
            &mut [u8],
            &mut PairChunkStats,
        ) + Sync,
{
    match stats.len() {
        0 => {}
        1 => f(
            first_chunk,
            bounds[0] as usize,
            slots.out,
            slots.hist,
            slots.live,
            slots.gap,
            slots.filled,
            &mut stats[0],
        ),
        n => {
            let mid = n / 2;
            let (a, b) = slots.split_at((bounds[mid] - bounds[0]) as usize);
            let (s1, s2) = stats.split_at_mut(mid);
            rayon::join(
                || for_chunks(&bounds[..=mid], a, s1, first_chunk, f),
                || for_chunks(&bounds[mid..], b, s2, first_chunk + mid, f),
            );
        }
    }
}

/// Evaluates a run of listed pairs (whole body-pair groups): writes every evaluated pair's
/// output (with `fc`, its flags: only touching pairs' slots, flagged 1) and spring, skips the
/// pairs `gc` says are still apart, and reports each physical contact to `on` (in list order of the carrying pair).
/// The groups of two sleeping bodies keep their slots and springs (frozen, [`super::sleep`]);
/// returns how many physical contacts they hold (their non-zero slots: a group writes each
/// contact's force into one member) and, when `balance`, the sum of those forces'
/// magnitudes, N (0 otherwise), and how many pairs it skipped as apart (`gc`, the pairs'
/// `NeighborList::gap_until`, empty: none). `lc` (empty when sleeping is off) gets 0 for every frozen
/// pair and 1 for every evaluated one: a sleeping body whose pairs are all frozen has the
/// load it had, and the body pass reuses its sum. `ONE`: every body has one capsule (spheres),
/// so every body pair is one capsule pair and the group scan is skipped; false is right for
/// any scene. `lanes`: sphere pairs four at a time ([`super::pairs_x4`], same bits) where the
/// case is covered (springs, rotation, one capsule per body; with sleeping on, groups of four
/// in which nobody sleeps).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn eval_pairs<const FRIC: bool, const ROT: bool, const ONE: bool>(
    pc: &[(u32, u32)],
    oc: &mut [PairOut],
    hc: &mut [Vec3],
    lc: &mut [u8],
    gc: &mut [f64],
    fc: &mut [u8],
    caps: &[CapsuleWorld],
    half: &[f64],
    kin: &[Kin],
    coef: &LawCoefficients,
    dt: f64,
    scratch: &mut GroupScratch,
    balance: bool,
    lanes: bool,
    on: &mut impl FnMut(PhysicalContact),
) -> (u32, f64, u32) {
    let mut frozen = 0u32;
    let mut skipped = 0u32;
    let mut frozen_force = 0.0;
    let mut dummy = Vec3::zeros();
    let body_pair = |&(i, j): &(u32, u32)| (caps[i as usize].body, caps[j as usize].body);
    let lanes = lanes && ONE && FRIC && ROT;
    let mut g0 = 0;
    while g0 < pc.len() {
        if lanes {
            #[cfg(not(target_arch = "x86_64"))]
            let done = 0;
            // SAFETY: the simulation sets its lane flag only where `available()` found AVX.
            #[cfg(target_arch = "x86_64")]
            let done = unsafe {
                super::pairs_x4::sphere_pairs_x4(
                    &pc[g0..],
                    &mut oc[g0..],
                    &mut hc[g0..],
                    caps,
                    kin,
                    coef,
                    dt,
                    g0,
                    on,
                )
            };
            // The kernel takes only groups where nobody sleeps: all evaluated, none frozen.
            if !lc.is_empty() {
                lc[g0..g0 + done].fill(1);
            }
            g0 += done;
            if g0 == pc.len() {
                break;
            }
        }
        let mut g1 = g0 + 1;
        if !ONE {
            let key = body_pair(&pc[g0]);
            while g1 < pc.len() && body_pair(&pc[g1]) == key {
                g1 += 1;
            }
        }
        let (i, j) = pc[g0];
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        let (ki, kj) = (&kin[ci.body as usize], &kin[cj.body as usize]);
        let asleep = ki.asleep && kj.asleep;
        if !lc.is_empty() {
            for l in &mut lc[g0..g1] {
                *l = u8::from(!asleep);
            }
        }
        if asleep {
            for o in oc[g0..g1].iter().filter(|o| o.f != Vec3::zeros()) {
                frozen += 1;
                if balance {
                    frozen_force += o.f.norm();
                }
            }
        } else if g1 == g0 + 1 {
            let travel = ki.travel_m + kj.travel_m;
            if !gc.is_empty() && travel < gc[g0] {
                // Apart by more than the two have gone since ([`eval_group`]).
                skipped += 1;
                g0 = g1;
                continue;
            }
            let h = if FRIC { &mut hc[g0] } else { &mut dummy };
            let reach = ci.radius + cj.radius;
            let hij = || (half[i as usize], half[j as usize]);
            match contact_geometry(ci, cj, hij, ki, kj, reach) {
                Ok(geometry) => {
                    if !gc.is_empty() {
                        gc[g0] = 0.0;
                    }
                    if !fc.is_empty() {
                        fc[g0] = 1;
                    }
                    let (ratio, elastic) = pair_force::<FRIC, ROT>(
                        &geometry,
                        ci,
                        cj,
                        ki,
                        kj,
                        coef,
                        dt,
                        h,
                        &mut oc[g0],
                        None,
                    );
                    on(PhysicalContact {
                        pair: g0,
                        geometry,
                        ratio,
                        elastic,
                        force: oc[g0].f,
                    });
                }
                Err(a) => {
                    if !gc.is_empty() {
                        gc[g0] = travel + a.gap_m(reach);
                    }
                    *h = Vec3::zeros();
                    if fc.is_empty() {
                        oc[g0] = PairOut::default();
                    } else {
                        fc[g0] = 0;
                    }
                }
            }
        } else {
            skipped += eval_group::<FRIC, ROT>(
                g0,
                &pc[g0..g1],
                &mut oc[g0..g1],
                if FRIC { &mut hc[g0..g1] } else { &mut [] },
                if gc.is_empty() {
                    &mut []
                } else {
                    &mut gc[g0..g1]
                },
                if fc.is_empty() {
                    &mut []
                } else {
                    &mut fc[g0..g1]
                },
                caps,
                half,
                ki,
                kj,
                coef,
                dt,
                scratch,
                on,
            );
        }
        g0 = g1;
    }
    (frozen, frozen_force, skipped)
}

/// One body pair with several listed capsule pairs (see [`super::merge`]).
#[allow(clippy::too_many_arguments)]
fn eval_group<const FRIC: bool, const ROT: bool>(
    first: usize,
    pc: &[(u32, u32)],
    oc: &mut [PairOut],
    hc: &mut [Vec3],
    gc: &mut [f64],
    fc: &mut [u8],
    caps: &[CapsuleWorld],
    half: &[f64],
    ki: &Kin,
    kj: &Kin,
    coef: &LawCoefficients,
    dt: f64,
    s: &mut GroupScratch,
    on: &mut impl FnMut(PhysicalContact),
) -> u32 {
    s.geometry.clear();
    s.cands.clear();
    s.member_of.clear();
    let track = !gc.is_empty();
    let fills = !fc.is_empty();
    let travel = ki.travel_m + kj.travel_m;
    let mut apart_skips = 0;
    // Most listed members of a group do not touch: they only clear their slots (and drop
    // their spring; touching ones get their group's below), and only candidates keep a
    // geometry, indexed like `cands`.
    for (m, &(i, j)) in pc.iter().enumerate() {
        if track && travel < gc[m] {
            // Apart at its last evaluation by more than the two bodies have gone since: its
            // slot and spring are still the zeros that evaluation wrote.
            apart_skips += 1;
            continue;
        }
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        let reach = ci.radius + cj.radius;
        let hij = || (half[i as usize], half[j as usize]);
        match contact_geometry(ci, cj, hij, ki, kj, reach) {
            Ok(c) => {
                if track {
                    gc[m] = 0.0;
                }
                // Filled below if it leads its group.
                oc[m] = PairOut::default();
                if fills {
                    fc[m] = 0;
                }
                s.cands.push(Candidate {
                    overlap: reach - c.distance,
                    normal: c.normal,
                    point: c.point,
                    radius: ci.radius.min(cj.radius),
                });
                s.member_of.push(m);
                s.geometry.push(c);
            }
            Err(a) => {
                if track {
                    gc[m] = travel + a.gap_m(reach);
                }
                if fills {
                    fc[m] = 0;
                } else {
                    oc[m] = PairOut::default();
                }
                if FRIC {
                    hc[m] = Vec3::zeros();
                }
            }
        }
    }
    if s.cands.is_empty() {
        return apart_skips;
    }
    if s.cands.len() == 1 {
        // One touching member (most groups): its own contact, nothing to weigh.
        let mw = s.member_of[0];
        let (i, j) = pc[mw];
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        let mut h = if FRIC { hc[mw] } else { Vec3::zeros() };
        let g = s.geometry[0];
        let (ratio, elastic) =
            pair_force::<FRIC, ROT>(&g, ci, cj, ki, kj, coef, dt, &mut h, &mut oc[mw], None);
        if FRIC {
            hc[mw] = h;
        }
        if fills {
            fc[mw] = 1;
        }
        on(PhysicalContact {
            pair: first + mw,
            geometry: g,
            ratio,
            elastic,
            force: oc[mw].f,
        });
        return apart_skips;
    }
    let n = s.cands.len();
    s.winner_of.clear();
    s.weight.clear();
    if coef.merge {
        s.winner_of.resize(n, 0);
        resolve(&s.cands, &mut s.winner_of, &mut s.merge);
        if FRIC {
            soft_weights_and_touch(&s.cands, &mut s.weight, &mut s.touch);
        } else {
            soft_weights(&s.cands, &mut s.weight);
        }
    } else {
        s.winner_of.extend(0..n);
        s.weight.resize(n, 1.0);
    }
    if FRIC {
        let member_of = &s.member_of;
        adopt_springs(&s.winner_of, hc, |c| member_of[c]);
    }
    s.sums.clear();
    s.sums
        .resize(n, (Vec3::zeros(), Vec3::zeros(), 0.0, 0.0, 0.0));
    // Every member applies its own force times its weight; a group's sum goes into its
    // leader's slot (one non-zero slot per physical contact, as the sleeping pass counts them).
    let mut any_skipped = false;
    for c in 0..n {
        let (wt, w) = (s.weight[c], s.winner_of[c]);
        if skipped(&s.winner_of, &s.weight, c) {
            any_skipped = true;
            continue;
        }
        let m = s.member_of[c];
        let (i, j) = pc[m];
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        let mut h = if FRIC { hc[m] } else { Vec3::zeros() };
        let mut o = PairOut::default();
        let g = &s.geometry[c];
        let cap_overlap = if FRIC && coef.merge {
            Some(s.touch.overlap[c])
        } else {
            None
        };
        let (ratio, elastic) =
            pair_force::<FRIC, ROT>(g, ci, cj, ki, kj, coef, dt, &mut h, &mut o, cap_overlap);
        if FRIC {
            hc[m] = h;
        }
        let lead = &mut oc[s.member_of[w]];
        lead.f += o.f * wt;
        if ROT {
            lead.ti += o.ti * wt;
            lead.tj += o.tj * wt;
        }
        let sum = &mut s.sums[w];
        sum.0 += g.normal * wt;
        sum.1 += g.point * wt;
        sum.2 += wt;
        sum.3 += elastic * wt;
        if c == w {
            // The leader is its group's deepest member: the group's overlap.
            sum.4 = ratio;
        }
    }
    if FRIC && any_skipped {
        let member_of = &s.member_of;
        skipped_take_leaders_springs(&s.winner_of, &s.weight, hc, |c| member_of[c]);
    }
    for w in 0..n {
        if s.winner_of[w] != w {
            continue;
        }
        let mw = s.member_of[w];
        if fills {
            fc[mw] = 1;
        }
        let (nsum, psum, wsum, elastic, ratio) = s.sums[w];
        let mut geometry = s.geometry[w];
        let nn = nsum.norm();
        // Members of one group face within 45° of their leader, so the mean normal is > 0.
        if nn > 0.0 {
            geometry.normal = nsum / nn;
        }
        geometry.point = psum / wsum;
        on(PhysicalContact {
            pair: first + mw,
            geometry,
            ratio,
            elastic,
            force: oc[mw].f,
        });
    }
    apart_skips
}

/// Half the axis of a template capsule at scale `s`, m, for a capsule no longer than its
/// diameter (L/dp ≤ 2: a near-sphere's arms), whose bounding sphere about its centre is tight
/// enough for the pair pass to skip the closest-point solve of pairs that are apart; `+∞`
/// (no test) for a longer one, whose bounding sphere rejects almost nothing the list has not.
pub(crate) fn short_half_m(c: &BodyCapsule, s: f64) -> f64 {
    let axis2 = (c.b_m - c.a_m).norm_squared();
    if axis2 <= 4.0 * c.radius_m * c.radius_m {
        0.5 * axis2.sqrt() * s
    } else {
        f64::INFINITY
    }
}

/// [`short_half_m`] of each of a body's `k` capsule slots (unused slots `+∞`).
pub(crate) fn slot_half_lengths(
    t: &BodyTemplate,
    scale: f64,
    k: usize,
) -> impl Iterator<Item = f64> + '_ {
    (0..k).map(move |slot| {
        t.capsules
            .get(slot)
            .map_or(f64::INFINITY, |c| short_half_m(c, scale))
    })
}

/// Why a capsule pair does not touch: its axes are at least `√d2 − less_m` apart, m, and
/// that is at least the reach (the sum of the radii).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Apart {
    /// A squared distance, m²: of the axes (`less_m` 0), or of the capsules' centres.
    pub d2: f64,
    /// What the axes may be closer than `√d2`, m: the two half lengths for centres, else 0.
    pub less_m: f64,
}

impl Apart {
    /// How far the pair's axes may close before it touches, m (≥ 0), less 1e-6 of the reach:
    /// the travels it is compared with are sums of ~1e6 steps of < 1 m each, so their
    /// rounding stays under ~1e-10 m, and 1e-6 of a reach of millimetres is ~1e-8 m.
    #[inline(always)]
    fn gap_m(&self, reach: f64) -> f64 {
        (self.d2.sqrt() - self.less_m - reach * (1.0 + 1e-6)).max(0.0)
    }
}

/// Geometry of a capsule pair (shared by the kernel and the contact records). `half`: the two
/// capsules' [`Sim::cap_half_m`] (`+∞`: no bounding test), read only for a pair that is not
/// two spheres (a sphere pair, the hot path of sphere beds, loads nothing more).
#[inline(always)]
pub(crate) fn contact_geometry(
    ci: &CapsuleWorld,
    cj: &CapsuleWorld,
    half: impl FnOnce() -> (f64, f64),
    ki: &Kin,
    kj: &Kin,
    reach: f64,
) -> Result<SegmentContact, Apart> {
    if ci.point && cj.point {
        let d = cj.a - ci.a;
        let d2 = d.norm_squared();
        if d2 >= reach * reach {
            return Err(Apart { d2, less_m: 0.0 });
        }
        let dist = d2.sqrt();
        let normal = if dist > 0.0 { d / dist } else { Vec3::z() };
        Ok(SegmentContact {
            distance: dist,
            normal,
            point: (ci.a + cj.a) * 0.5,
            parallel: false,
        })
    } else {
        // Bounding spheres apart: the axes are at least |Δcentre| − the half lengths apart,
        // so no contact. The margin (1e-6 of the bound, far above rounding) keeps every pair
        // the solve would find, so the result is the solve's, bit for bit.
        // A long capsule's half length is +∞: no test.
        let (hi, hj) = half();
        let bound = (hi + hj + reach) * (1.0 + 1e-6);
        if bound.is_finite() {
            let dc = (cj.a + cj.b - ci.a - ci.b) * 0.5;
            let d2 = dc.norm_squared();
            if d2 >= bound * bound {
                return Err(Apart {
                    d2,
                    less_m: hi + hj,
                });
            }
        }
        segment_contact_or_gap(&ci.a, &ci.b, &cj.a, &cj.b, reach, &(kj.x - ki.x))
            .map_err(|d2| Apart { d2, less_m: 0.0 })
    }
}

/// The force of one touching capsule pair of geometry `c` (SPEC §4's law): writes the force
/// on j and both torques into `o`; returns overlap / dp and the elastic energy of its springs.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn pair_force<const FRIC: bool, const ROT: bool>(
    c: &SegmentContact,
    ci: &CapsuleWorld,
    cj: &CapsuleWorld,
    ki: &Kin,
    kj: &Kin,
    coef: &LawCoefficients,
    dt: f64,
    h: &mut Vec3,
    o: &mut PairOut,
    cap_overlap: Option<f64>,
) -> (f64, f64) {
    let reach = ci.radius + cj.radius;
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
        let cap = coef.mu * coef.kn_half * cap_overlap.unwrap_or(delta);
        f += tangential_force(h, &n, &vt, coef.kt_half, coef.ct * sqm, cap, dt);
        elastic += 0.5 * coef.kt_half * h.norm_squared();
    }
    o.f = f;
    if ROT {
        o.ti = ri.cross(&(-f));
        o.tj = rj.cross(&f);
    }
    (delta / (2.0 * ci.radius.min(cj.radius)), elastic)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn capsule(a: Vec3, b: Vec3, radius: f64, body: u32) -> (CapsuleWorld, f64) {
        let c = crate::dem::body::BodyCapsule {
            a_m: a,
            b_m: b,
            radius_m: radius,
        };
        let world = CapsuleWorld {
            a,
            b,
            radius,
            body,
            point: a == b,
        };
        (world, short_half_m(&c, 1.0))
    }

    /// Uniform numbers in [0, 1) from a xorshift generator seeded with `seed` (not 0).
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn kin(x: Vec3) -> Kin {
        Kin {
            x,
            ..Default::default()
        }
    }

    /// A touch holds its friction when the capsule pair carrying it changes (issue 16 §4):
    /// a body of two spheres of radius r, 0.3 r apart (one touch: same place, normals 1.6°
    /// apart), rests on a sphere of 10 r; a tangential load of 0.9 of the touch's Coulomb
    /// limit is built up while sphere A is the deeper (overlaps 1 and 0.8 of δ0), then held
    /// still while the two swap depth: B is pressed in to A's depth, then A drawn back to 0.8.
    /// The deepest overlap stays δ0, so the touch's limit stays ≥ 0.999 of the start's, and the
    /// touch must keep its tangential force within 1 %. Capped by its own overlap, B's spring
    /// was cut while it was shallow (weight 0.5 %) to 0.8 of the limit less the loading's
    /// dashpot (4 % of the limit: 0.76), and once it carried the touch the force fell to 0.85
    /// of what it was (the rule before 2026-12-25, session 17; this test fails on it): the
    /// bodies slip at every hand-over.
    #[test]
    fn a_touch_keeps_its_friction_when_its_members_swap_depth() {
        let (r, big) = (0.002, 0.02);
        let law = crate::dem::ContactLaw {
            kn_n_per_m: 2e5,
            kt_n_per_m: 1e5,
            eta_n: 0.3,
            eta_t: 0.3,
            mu: 0.5,
            mu_wall: 0.5,
        };
        let coef = LawCoefficients::new(&law);
        let delta0 = 1e-3 * r;
        let ci = Vec3::zeros();
        // The centre of a sphere at offset `x` and overlap `d` with the big sphere.
        let at = |x: f64, d: f64| {
            let dist = big + r - d;
            Vec3::new(x, 0.0, (dist * dist - x * x).sqrt())
        };
        let (xa, xb) = (-0.15 * r, 0.15 * r);
        let caps_at = |da: f64, db: f64| {
            let (c0, h0) = capsule(ci, ci, big, 0);
            let (pa, pb) = (at(xa, da), at(xb, db));
            let (c1, h1) = capsule(pa, pa, r, 1);
            let (c2, h2) = capsule(pb, pb, r, 1);
            (vec![c0, c1, c2], vec![h0, h1, h2], (pa + pb) / 2.0)
        };
        let pc = [(0u32, 1u32), (0u32, 2u32)];
        let dt = 1e-6;
        let mut springs = [Vec3::zeros(); 2];
        let mut scratch = GroupScratch::default();
        let ki = Kin { m: 1e3, ..kin(ci) };
        // The touch's tangential force (its size, off the group's normal) after one step at
        // overlaps (da, db) and velocity vx.
        let mut step = |da: f64, db: f64, vx: f64| {
            let (caps, half, xj) = caps_at(da, db);
            let kj = Kin {
                v: Vec3::new(vx, 0.0, 0.0),
                m: 1e-3,
                ..kin(xj)
            };
            let mut oc = [PairOut::default(); 2];
            let mut fx = 0.0;
            eval_group::<true, false>(
                0,
                &pc,
                &mut oc,
                &mut springs,
                &mut [],
                &mut [],
                &caps,
                &half,
                &ki,
                &kj,
                &coef,
                dt,
                &mut scratch,
                &mut |c: PhysicalContact| {
                    let n = c.geometry.normal;
                    fx += (c.force - n * n.dot(&c.force)).norm();
                },
            );
            fx
        };
        // Load: the spring of 0.9 of the limit (the dashpot adds 4 % of the limit while it
        // slides; `before` and `after` are read at rest, the springs alone).
        let limit = law.mu * coef.kn_half * delta0;
        let steps = 2_000;
        let vx = -0.9 * limit / coef.kt_half / (steps as f64 * dt);
        for _ in 0..steps {
            step(delta0, 0.8 * delta0, vx);
        }
        let before = step(delta0, 0.8 * delta0, 0.0);
        assert!(
            (before / limit - 0.9).abs() < 0.01,
            "loaded to {} of the limit",
            before / limit
        );
        // Swap the depths, held still: B in to A's depth, then A back.
        let n = 200;
        let mut after = before;
        for k in 0..=n {
            let u = k as f64 / n as f64;
            after = step(delta0, (0.8 + 0.2 * u) * delta0, 0.0);
        }
        for k in 0..=n {
            let u = k as f64 / n as f64;
            after = step((1.0 - 0.2 * u) * delta0, delta0, 0.0);
        }
        assert!(
            (after / before - 1.0).abs() < 0.01,
            "the touch's friction went from {before} N to {after} N through the swap"
        );
    }

    /// A pair found apart may be skipped until its bodies have travelled its gap: the gap
    /// must never exceed how far the axes are from touching. Short capsules (rejected by their
    /// centres), long ones (by the solve) and spheres, at random just outside reach; then
    /// each capsule's ends moved by up to half the gap (any direction, each end its own) must
    /// still leave the pair apart, and the gap must be tight where the solve gave it.
    #[test]
    fn the_gap_of_a_pair_apart_is_never_more_than_it_can_close() {
        let mut rnd = uniform(0x9e37_79b9_7f4a_7c15);
        let (mut by_centres, mut by_axes, mut tight) = (0, 0, 0);
        for trial in 0..30_000 {
            let r = 0.004;
            let mut dir = || {
                let v = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5);
                v / v.norm().max(1e-9)
            };
            let (u1, u2, off, m1, m2) = (dir(), dir(), dir(), dir(), dir());
            // Half axes: spheres, short (L/dp ≤ 2) and long (L/dp up to 6) capsules.
            let half = |k: usize, x: f64| match k % 3 {
                0 => 0.0,
                1 => r * x,
                _ => r * (1.0 + 4.0 * x),
            };
            let (h1, h2) = (half(trial, rnd()), half(trial / 3, rnd()));
            let c1 = Vec3::new(-0.05, 0.02, 0.1);
            let c2 = c1 + off * ((h1 + h2 + 2.0 * r) * (0.7 + 0.6 * rnd()));
            let (ci, hi) = capsule(c1 - u1 * h1, c1 + u1 * h1, r, 0);
            let (cj, hj) = capsule(c2 - u2 * h2, c2 + u2 * h2, r, 1);
            let reach = 2.0 * r;
            let Err(apart) = contact_geometry(&ci, &cj, || (hi, hj), &kin(c1), &kin(c2), reach)
            else {
                continue;
            };
            let gap = apart.gap_m(reach);
            let axes = {
                let (d1, d2) = (ci.b - ci.a, cj.b - cj.a);
                let (s, t) = crate::dem::segment::closest_parameters(&ci.a, &d1, &cj.a, &d2);
                ((cj.a + d2 * t) - (ci.a + d1 * s)).norm()
            };
            assert!(
                gap >= 0.0 && gap <= axes - reach,
                "trial {trial}: gap {gap}, axes {axes}"
            );
            if apart.less_m > 0.0 {
                by_centres += 1;
            } else {
                by_axes += 1;
                // The solve's gap is the true one, less 1e-6 of the reach.
                if axes - reach - gap <= 1.01e-6 * reach {
                    tight += 1;
                }
            }
            // Each end moved by up to half the gap: the pair is still apart.
            let (ka, kb) = (0.5 * gap * rnd(), 0.5 * gap * rnd());
            let (mi, _) = capsule(ci.a + m1 * ka, ci.b + m2 * kb, r, 0);
            let (mj, _) = capsule(cj.a - m2 * kb, cj.b - m1 * ka, r, 1);
            let moved = segment_contact(&mi.a, &mi.b, &mj.a, &mj.b, reach, &off);
            assert!(
                moved.is_none(),
                "trial {trial}: touches after closing less than its gap"
            );
        }
        assert!(
            by_centres > 2_000 && by_axes > 2_000 && tight * 10 > by_axes * 9,
            "{by_centres} by centres, {by_axes} by axes ({tight} tight)"
        );
    }

    /// The bounding-sphere test skips only pairs the closest-point solve would not list:
    /// short capsules (AR 1.1 to 2) placed at random around the edge of reach, with the
    /// solve called directly as the reference. Every result must be the solve's, bit for bit.
    #[test]
    fn the_bounding_test_of_short_capsules_changes_no_contact() {
        let mut rnd = uniform(0x2545_f491_4f6c_dd1d);
        let (mut touching, mut skipped) = (0, 0);
        for trial in 0..20_000 {
            let r = 0.005;
            let mut dir = || {
                let v = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5);
                v / v.norm().max(1e-9)
            };
            let (u1, u2, off) = (dir(), dir(), dir());
            // Axis lengths from 0 to the diameter: L/dp from 1 to 2.
            let (h1, h2) = (r * rnd(), r * rnd());
            let c1 = Vec3::new(0.1, -0.2, 0.3);
            // Centre distances spread across the bound h1 + h2 + 2r, where a skip is tight.
            let d = (h1 + h2 + 2.0 * r) * (0.6 + 0.5 * rnd());
            let c2 = c1 + off * d;
            let (ci, hi) = capsule(c1 - u1 * h1, c1 + u1 * h1, r, 0);
            let (cj, hj) = capsule(c2 - u2 * h2, c2 + u2 * h2, r, 1);
            assert!(hi.is_finite() && hj.is_finite());
            let (ki, kj) = (kin(c1), kin(c2));
            let reach = 2.0 * r;
            let got = contact_geometry(&ci, &cj, || (hi, hj), &ki, &kj, reach);
            let want = segment_contact(&ci.a, &ci.b, &cj.a, &cj.b, reach, &(kj.x - ki.x));
            match (got.ok(), want) {
                (None, None) => {
                    let dc = (cj.a + cj.b - ci.a - ci.b) * 0.5;
                    if dc.norm() >= h1 + h2 + reach {
                        skipped += 1;
                    }
                }
                (Some(g), Some(w)) => {
                    touching += 1;
                    assert_eq!(g.distance.to_bits(), w.distance.to_bits(), "trial {trial}");
                    assert_eq!(g.normal, w.normal, "trial {trial}");
                    assert_eq!(g.point, w.point, "trial {trial}");
                }
                (g, w) => panic!("trial {trial}: got {g:?}, the solve gives {w:?}"),
            }
        }
        // Both sides of the bound were sampled.
        assert!(
            touching > 2_000 && skipped > 2_000,
            "{touching} touching, {skipped} skipped"
        );
    }
}
