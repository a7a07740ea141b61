//! The pair pass: every listed capsule pair's contact force, merged into one force per
//! physical contact ([`super::merge`]).
//!
//! The list is sorted by body pair, so the capsule pairs of one body pair are contiguous, and
//! its parallel work items are cut only between body pairs (about [`PAIR_CHUNK`] pairs each,
//! boundaries fixed by the list, never by the thread count). A body pair with one listed
//! capsule pair (every sphere pair) takes the plain kernel; one with several is resolved as a
//! group: the geometry of each member, the merge rule, the force of each physical contact from
//! its deepest member with the group's shared tangential spring. Each item writes only its own
//! slots, so the pass is bit-identical for any thread count.

use super::merge::{Candidate, MergeScratch, resolve};
use super::{Kin, Sim};
use crate::dem::Vec3;
use crate::dem::law::{LawCoefficients, tangential_force};
use crate::dem::neighbor::CapsuleWorld;
use crate::dem::segment::{SegmentContact, segment_contact};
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
}

/// Reused buffers of a group.
#[derive(Default)]
pub(crate) struct GroupScratch {
    geometry: Vec<Option<SegmentContact>>,
    cands: Vec<Candidate>,
    member_of: Vec<usize>,
    winner_of: Vec<usize>,
    merge: MergeScratch,
}

/// One physical contact found by [`eval_pairs`]: the list index of the pair carrying it, its
/// geometry, overlap / dp and spring energy.
pub(crate) struct PhysicalContact {
    pub pair: usize,
    pub geometry: SegmentContact,
    pub ratio: f64,
    pub elastic: f64,
}

impl Sim {
    /// The pair pass; returns the largest overlap / dp, its pair, the physical contacts and
    /// the elastic energy of their springs.
    pub(super) fn pair_pass(&mut self) -> (f64, u32, u32, f64) {
        let caps = &self.caps;
        let kin = &self.kin;
        let coef = self.coef;
        let dt = self.params.dt_s;
        let rot = self.features.rotation;
        let fric = self.features.pair_tangential_history;
        let pairs = &self.nl.pairs;
        let bounds = &self.nl.chunks;
        let work = |_item: usize,
                    start: usize,
                    oc: &mut [PairOut],
                    hc: &mut [Vec3],
                    st: &mut PairChunkStats| {
            *st = PairChunkStats::default();
            let pc = &pairs[start..start + oc.len()];
            let mut scratch = GroupScratch::default();
            let mut on = |p: PhysicalContact| {
                st.contacts += 1;
                st.elastic += p.elastic;
                if p.ratio > st.max_ratio {
                    st.max_ratio = p.ratio;
                    st.max_pair = (start + p.pair) as u32;
                }
            };
            // The model's branches are taken once per item, not per pair.
            let frozen = match (fric, rot) {
                (true, _) => eval_pairs::<true, true>(
                    pc,
                    oc,
                    hc,
                    caps,
                    kin,
                    &coef,
                    dt,
                    &mut scratch,
                    &mut on,
                ),
                (false, true) => eval_pairs::<false, true>(
                    pc,
                    oc,
                    hc,
                    caps,
                    kin,
                    &coef,
                    dt,
                    &mut scratch,
                    &mut on,
                ),
                (false, false) => eval_pairs::<false, false>(
                    pc,
                    oc,
                    hc,
                    caps,
                    kin,
                    &coef,
                    dt,
                    &mut scratch,
                    &mut on,
                ),
            };
            st.contacts += frozen;
        };
        let hist: &mut [Vec3] = if fric { &mut self.nl.history } else { &mut [] };
        for_chunks(bounds, &mut self.out, hist, &mut self.pstats, 0, &work);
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
}

/// Runs `f(chunk, first_pair, out, history, stats)` on every work item of `bounds` (pair
/// indices, one more than items) in parallel; the slices are disjoint. `hist` is empty when the
/// scene has no tangential springs.
fn for_chunks<F>(
    bounds: &[u32],
    out: &mut [PairOut],
    hist: &mut [Vec3],
    stats: &mut [PairChunkStats],
    first_chunk: usize,
    f: &F,
) where
    F: Fn(usize, usize, &mut [PairOut], &mut [Vec3], &mut PairChunkStats) + Sync,
{
    match stats.len() {
        0 => {}
        1 => f(first_chunk, bounds[0] as usize, out, hist, &mut stats[0]),
        n => {
            let mid = n / 2;
            let split = (bounds[mid] - bounds[0]) as usize;
            let (o1, o2) = out.split_at_mut(split);
            let (h1, h2) = if hist.is_empty() {
                (&mut [][..], &mut [][..])
            } else {
                hist.split_at_mut(split)
            };
            let (s1, s2) = stats.split_at_mut(mid);
            rayon::join(
                || for_chunks(&bounds[..=mid], o1, h1, s1, first_chunk, f),
                || for_chunks(&bounds[mid..], o2, h2, s2, first_chunk + mid, f),
            );
        }
    }
}

/// Evaluates a run of listed pairs (whole body-pair groups): writes every pair's output and
/// spring and reports each physical contact to `on` (in list order of the carrying pair).
/// The groups of two sleeping bodies keep their slots and springs (frozen, [`super::sleep`]);
/// returns how many physical contacts they hold (their non-zero slots: a group writes each
/// contact's force into one member).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn eval_pairs<const FRIC: bool, const ROT: bool>(
    pc: &[(u32, u32)],
    oc: &mut [PairOut],
    hc: &mut [Vec3],
    caps: &[CapsuleWorld],
    kin: &[Kin],
    coef: &LawCoefficients,
    dt: f64,
    scratch: &mut GroupScratch,
    on: &mut impl FnMut(PhysicalContact),
) -> u32 {
    let mut frozen = 0u32;
    let mut dummy = Vec3::zeros();
    let body_pair = |&(i, j): &(u32, u32)| (caps[i as usize].body, caps[j as usize].body);
    let mut g0 = 0;
    while g0 < pc.len() {
        let key = body_pair(&pc[g0]);
        let mut g1 = g0 + 1;
        while g1 < pc.len() && body_pair(&pc[g1]) == key {
            g1 += 1;
        }
        let (i, j) = pc[g0];
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        let (ki, kj) = (&kin[ci.body as usize], &kin[cj.body as usize]);
        if ki.asleep && kj.asleep {
            frozen += oc[g0..g1].iter().filter(|o| o.f != Vec3::zeros()).count() as u32;
        } else if g1 == g0 + 1 {
            let h = if FRIC { &mut hc[g0] } else { &mut dummy };
            let reach = ci.radius + cj.radius;
            match contact_geometry(ci, cj, ki, kj, reach) {
                Some(geometry) => {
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
                    );
                    on(PhysicalContact {
                        pair: g0,
                        geometry,
                        ratio,
                        elastic,
                    });
                }
                None => {
                    *h = Vec3::zeros();
                    oc[g0] = PairOut::default();
                }
            }
        } else {
            eval_group::<FRIC, ROT>(
                g0,
                &pc[g0..g1],
                &mut oc[g0..g1],
                if FRIC { &mut hc[g0..g1] } else { &mut [] },
                caps,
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
    frozen
}

/// One body pair with several listed capsule pairs (see [`super::merge`]).
#[allow(clippy::too_many_arguments)]
fn eval_group<const FRIC: bool, const ROT: bool>(
    first: usize,
    pc: &[(u32, u32)],
    oc: &mut [PairOut],
    hc: &mut [Vec3],
    caps: &[CapsuleWorld],
    ki: &Kin,
    kj: &Kin,
    coef: &LawCoefficients,
    dt: f64,
    s: &mut GroupScratch,
    on: &mut impl FnMut(PhysicalContact),
) {
    s.geometry.clear();
    s.cands.clear();
    s.member_of.clear();
    for (m, &(i, j)) in pc.iter().enumerate() {
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        let reach = ci.radius + cj.radius;
        let g = contact_geometry(ci, cj, ki, kj, reach);
        if let Some(c) = &g {
            s.cands.push(Candidate {
                overlap: reach - c.distance,
                normal: c.normal,
                point: c.point,
                radius: ci.radius.min(cj.radius),
            });
            s.member_of.push(m);
        }
        s.geometry.push(g);
        oc[m] = PairOut::default();
    }
    if FRIC {
        // Members not touching drop their spring; touching ones get their group's below.
        for (m, g) in s.geometry.iter().enumerate() {
            if g.is_none() {
                hc[m] = Vec3::zeros();
            }
        }
    }
    if s.cands.is_empty() {
        return;
    }
    s.winner_of.clear();
    s.winner_of.resize(s.cands.len(), 0);
    resolve(&s.cands, &mut s.winner_of, &mut s.merge);
    for w in 0..s.cands.len() {
        if s.winner_of[w] != w {
            continue;
        }
        let mw = s.member_of[w];
        // The group's spring: every member that touched last step holds a copy; a member that
        // has just started touching holds none, so take the first non-zero copy.
        let mut h = Vec3::zeros();
        if FRIC {
            h = hc[mw];
            if h == Vec3::zeros() {
                for (c, &win) in s.winner_of.iter().enumerate() {
                    let hm = hc[s.member_of[c]];
                    if win == w && hm != Vec3::zeros() {
                        h = hm;
                        break;
                    }
                }
            }
        }
        let (i, j) = pc[mw];
        let (ci, cj) = (&caps[i as usize], &caps[j as usize]);
        let geometry = s.geometry[mw].expect("a candidate has geometry");
        let (ratio, elastic) =
            pair_force::<FRIC, ROT>(&geometry, ci, cj, ki, kj, coef, dt, &mut h, &mut oc[mw]);
        if FRIC {
            for (c, &win) in s.winner_of.iter().enumerate() {
                if win == w {
                    hc[s.member_of[c]] = h;
                }
            }
        }
        on(PhysicalContact {
            pair: first + mw,
            geometry,
            ratio,
            elastic,
        });
    }
}

/// Geometry of a capsule pair (shared by the kernel and the contact records).
#[inline(always)]
pub(crate) fn contact_geometry(
    ci: &CapsuleWorld,
    cj: &CapsuleWorld,
    ki: &Kin,
    kj: &Kin,
    reach: f64,
) -> Option<SegmentContact> {
    if ci.point && cj.point {
        let d = cj.a - ci.a;
        let d2 = d.norm_squared();
        if d2 >= reach * reach {
            return None;
        }
        let dist = d2.sqrt();
        let normal = if dist > 0.0 { d / dist } else { Vec3::z() };
        Some(SegmentContact {
            distance: dist,
            normal,
            point: (ci.a + cj.a) * 0.5,
            parallel: false,
        })
    } else {
        segment_contact(&ci.a, &ci.b, &cj.a, &cj.b, reach, &(kj.x - ki.x))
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
        let cap = coef.mu * coef.kn_half * delta;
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
