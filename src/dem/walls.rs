//! Walls: infinite planes (the floor, the moving piston) and the inside of a vertical cylinder.
//!
//! A wall is a body of infinite mass. A capsule touches a wall through its cap spheres: each
//! cap centre within `r` of the wall makes one contact (so a capsule has at most two per wall).
//! SPEC's parallel rule (one contact at the middle of the overlapping section) is kept for
//! capsule pairs, where SPEC states it; for walls it would leave a rod lying flat with its only
//! contact under its centre of mass, i.e. with no restoring torque — it rocks within ±2°
//! forever. Two end contacts give the flat rod its statics (tested: a rod at rest carries m·g).
//! For a capsule whose axis is not parallel to the wall only the lower cap touches, which is
//! the closest-point contact of the pair rule. Cap contacts of one body that are one touch (the
//! caps of a joint shared by several capsules, the two ends of a short capsule) are merged into
//! one physical contact ([`crate::dem::sim::merge`]).

use super::Vec3;
use super::law::{LawCoefficients, tangential_force};
use super::neighbor::CapsuleWorld;
use super::sim::Kin;
use super::sim::merge::{
    Candidate, MergeScratch, Touch, adopt_springs, resolve, skipped, skipped_take_leaders_springs,
    soft_weights, soft_weights_and_touch,
};
use serde::{Deserialize, Serialize};

/// Slack of [`Wall::clear_of`], m: far above the rounding of a body's placed cap centres
/// (~1e-15 m in a scene of metres) and far below any contact's overlap.
pub const WALL_CLEAR_MARGIN_M: f64 = 1e-9;

/// A wall. Units: m, m/s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Wall {
    /// The half-space boundary through `point`; particles stay on the side `normal` (unit)
    /// points to. `velocity_m_per_s` moves it (the piston).
    Plane {
        point_m: Vec3,
        normal: Vec3,
        velocity_m_per_s: Vec3,
    },
    /// The inside of a vertical cylinder (axis ∥ z through `(center_x, center_y)`).
    Cylinder {
        center_x_m: f64,
        center_y_m: f64,
        radius_m: f64,
    },
}

/// A capsule touching a wall.
#[derive(Clone, Copy, Debug)]
pub struct WallHit {
    /// Point of the capsule axis the contact belongs to.
    pub axis_point: Vec3,
    /// Unit vector from the capsule into the wall (the force on the capsule is along −this).
    pub into_wall: Vec3,
    /// Overlap, m (> 0).
    pub overlap: f64,
}

impl WallHit {
    /// The contact point: the middle of the overlap, on the line from the axis into the wall.
    pub fn point(&self, radius: f64) -> Vec3 {
        self.axis_point + self.into_wall * (radius - 0.5 * self.overlap)
    }
}

impl Wall {
    pub fn velocity(&self) -> Vec3 {
        match self {
            Wall::Plane {
                velocity_m_per_s, ..
            } => *velocity_m_per_s,
            Wall::Cylinder { .. } => Vec3::zeros(),
        }
    }

    /// True when no sphere of radius `r` centred within `reach_m − r` of `center` can touch
    /// this wall, i.e. when a body whose bounding radius is `reach_m` has no hit: its every cap
    /// centre `p` has `|p − center| + r ≤ reach_m`. [`WALL_CLEAR_MARGIN_M`] absorbs rounding, so
    /// the answer is conservative: true only where [`Wall::hits`] would find nothing.
    #[inline]
    pub fn clear_of(&self, center: &Vec3, reach_m: f64) -> bool {
        match *self {
            Wall::Plane {
                point_m, normal, ..
            } => (center - point_m).dot(&normal) >= reach_m + WALL_CLEAR_MARGIN_M,
            Wall::Cylinder {
                center_x_m,
                center_y_m,
                radius_m,
            } => {
                let (x, y) = (center.x - center_x_m, center.y - center_y_m);
                let inner = radius_m - reach_m - WALL_CLEAR_MARGIN_M;
                inner > 0.0 && x * x + y * y <= inner * inner
            }
        }
    }

    /// Contacts of the capsule `a–b` of radius `r` with this wall: one per cap centre that is
    /// within `r` of the wall (slot 0: `a`, slot 1: `b`; a sphere uses slot 0 only).
    #[inline]
    pub fn hits(&self, a: &Vec3, b: &Vec3, r: f64) -> [Option<WallHit>; 2] {
        let one = |p: &Vec3| self.point_hit(p, r);
        if a == b {
            [one(a), None]
        } else {
            [one(a), one(b)]
        }
    }

    /// Contact of a sphere of radius `r` centred at `p`.
    #[inline]
    pub fn point_hit(&self, p: &Vec3, r: f64) -> Option<WallHit> {
        match *self {
            Wall::Plane {
                point_m, normal, ..
            } => {
                let s = (p - point_m).dot(&normal);
                (s < r).then(|| WallHit {
                    axis_point: *p,
                    into_wall: -normal,
                    overlap: r - s,
                })
            }
            Wall::Cylinder {
                center_x_m,
                center_y_m,
                radius_m,
            } => {
                let (x, y) = (p.x - center_x_m, p.y - center_y_m);
                let rho2 = x * x + y * y;
                let limit = radius_m - r;
                if limit > 0.0 && rho2 <= limit * limit {
                    return None;
                }
                let rho = rho2.sqrt();
                let into_wall = if rho > 0.0 {
                    Vec3::new(x / rho, y / rho, 0.0)
                } else {
                    Vec3::x()
                };
                let overlap = rho + r - radius_m;
                (overlap > 0.0).then_some(WallHit {
                    axis_point: *p,
                    into_wall,
                    overlap,
                })
            }
        }
    }
}

/// Force on the capsule's body from a wall contact (SPEC §4's law with the wall as a body of
/// infinite mass, `m_ij = m_i`, and the wall friction), and the contact point. `h` is the
/// contact's tangential spring (advanced by `dt`; untouched without friction).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn wall_force(
    hit: &WallHit,
    cap: &CapsuleWorld,
    kb: &Kin,
    wall: &Wall,
    coef: &LawCoefficients,
    rotation: bool,
    friction: bool,
    dt: f64,
    h: &mut Vec3,
    cap_overlap: Option<f64>,
) -> (Vec3, Vec3) {
    let cpt = hit.point(cap.radius);
    let n = -hit.into_wall;
    let vp = if rotation {
        kb.v + kb.w.cross(&(cpt - kb.x))
    } else {
        kb.v
    } - wall.velocity();
    let vn = vp.dot(&n);
    let sqm = kb.m.sqrt();
    let fnorm = (coef.kn_half * hit.overlap - coef.cn * sqm * vn).max(0.0);
    let mut f = n * fnorm;
    if friction {
        let vt = vp - n * vn;
        f += tangential_force(
            h,
            &n,
            &vt,
            coef.kt_half,
            coef.ct * sqm,
            coef.mu_wall * coef.kn_half * cap_overlap.unwrap_or(hit.overlap),
            dt,
        );
    }
    (f, cpt)
}

/// One physical contact of a body with a wall (see [`crate::dem::sim::merge`]).
pub(crate) struct WallContact {
    /// The leading (deepest) member's hit, its normal replaced by the members' weighted mean.
    pub hit: WallHit,
    /// Radius of the capsule carrying it, m.
    pub radius: f64,
    /// Force on the body, N, and the contact point (the members' weighted mean), m.
    pub force: Vec3,
    pub point: Vec3,
    /// Moment of the force about the body's centre, N·m (the sum of the members' moments;
    /// zero without rotation).
    pub moment: Vec3,
    /// Elastic energy of the contact's springs (weighted like the force), J.
    pub elastic: f64,
}

/// Reused buffers of [`body_wall_contacts`].
#[derive(Default)]
pub(crate) struct WallScratch {
    hits: Vec<(usize, usize, WallHit)>,
    cands: Vec<Candidate>,
    winner_of: Vec<usize>,
    weight: Vec<f64>,
    /// Each hit's touch overlap, m ([`Touch`]): what caps its friction.
    touch: Touch,
    /// Per group leader (indexed like `hits`): force, moment, Σ w·normal, Σ w·point, Σ w,
    /// Σ w·elastic.
    sums: Vec<(Vec3, Vec3, Vec3, Vec3, f64, f64)>,
    merge: MergeScratch,
}

/// A wall contact that is a physical contact alone (nothing to merge it with): its force from
/// its own spring (`spring`: the slot, advanced in place; None without friction).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn lone_contact(
    hit: WallHit,
    cap: &CapsuleWorld,
    spring: Option<&mut Vec3>,
    kb: &Kin,
    wall: &Wall,
    coef: &LawCoefficients,
    rotation: bool,
    dt: f64,
) -> WallContact {
    let friction = spring.is_some();
    let mut h = spring.as_deref().copied().unwrap_or_else(Vec3::zeros);
    let (force, point) = wall_force(
        &hit, cap, kb, wall, coef, rotation, friction, dt, &mut h, None,
    );
    if let Some(slot) = spring {
        *slot = h;
    }
    let moment = if rotation {
        (point - kb.x).cross(&force)
    } else {
        Vec3::zeros()
    };
    WallContact {
        hit,
        radius: cap.radius,
        force,
        point,
        moment,
        elastic: wall_elastic(coef, hit.overlap, &h),
    }
}

/// The contact of a one-sphere body (`cap.point`) with wall `w`: what [`body_wall_contacts`]
/// gives for it, bit for bit, without the merge's buffers (a sphere has one cap, so one
/// contact per wall at most). `hist` as there (its slot `(0·nw + w)·2`; the second end's slot
/// is never touched, as a sphere has no second cap).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn sphere_wall_contact(
    cap: &CapsuleWorld,
    wall: &Wall,
    w: usize,
    hist: &mut [Vec3],
    kb: &Kin,
    coef: &LawCoefficients,
    rotation: bool,
    dt: f64,
) -> Option<WallContact> {
    debug_assert!(cap.point);
    let friction = !hist.is_empty();
    let slot = w * 2;
    let Some(hit) = wall.point_hit(&cap.a, cap.radius) else {
        if friction {
            hist[slot] = Vec3::zeros();
        }
        return None;
    };
    let spring = if friction {
        Some(&mut hist[slot])
    } else {
        None
    };
    Some(lone_contact(hit, cap, spring, kb, wall, coef, rotation, dt))
}

/// The physical contacts of one body (capsule slots `caps`, the real ones) with wall `w` of
/// `nw`: every cap end within reach of the wall is a capsule contact; those of one touch are
/// merged (the deepest carries it, all keep a copy of its spring). `hist` is the body's slice
/// of the wall springs, `(slot·nw + w)·2 + end` (empty without friction); ends not touching
/// drop their spring. `on` receives each physical contact.
#[allow(clippy::too_many_arguments)]
pub(crate) fn body_wall_contacts(
    caps: &[CapsuleWorld],
    wall: &Wall,
    w: usize,
    nw: usize,
    hist: &mut [Vec3],
    kb: &Kin,
    coef: &LawCoefficients,
    rotation: bool,
    dt: f64,
    s: &mut WallScratch,
    mut on: impl FnMut(WallContact),
) {
    let friction = !hist.is_empty();
    let idx = |slot: usize, end: usize| (slot * nw + w) * 2 + end;
    s.hits.clear();
    for (slot, cap) in caps.iter().enumerate() {
        for (end, hit) in wall
            .hits(&cap.a, &cap.b, cap.radius)
            .into_iter()
            .enumerate()
        {
            match hit {
                Some(hit) => s.hits.push((slot, end, hit)),
                None => {
                    if friction {
                        hist[idx(slot, end)] = Vec3::zeros();
                    }
                }
            }
        }
    }
    let force_of = |slot: usize, spring: Vec3, hit: &WallHit, cap_overlap: Option<f64>| {
        let mut h = spring;
        let (force, point) = wall_force(
            hit,
            &caps[slot],
            kb,
            wall,
            coef,
            rotation,
            friction,
            dt,
            &mut h,
            cap_overlap,
        );
        (force, point, h)
    };
    // Most bodies touch no wall: no merge to set up (its buffers and call cost as much as a
    // sphere's whole wall check).
    if s.hits.is_empty() {
        return;
    }
    if s.hits.len() == 1 {
        let (slot, end, hit) = s.hits[0];
        let spring = if friction {
            Some(&mut hist[idx(slot, end)])
        } else {
            None
        };
        on(lone_contact(
            hit,
            &caps[slot],
            spring,
            kb,
            wall,
            coef,
            rotation,
            dt,
        ));
        return;
    }
    s.cands.clear();
    s.cands
        .extend(s.hits.iter().map(|(slot, _, hit)| Candidate {
            overlap: hit.overlap,
            normal: -hit.into_wall,
            point: hit.point(caps[*slot].radius),
            radius: caps[*slot].radius,
        }));
    let n = s.hits.len();
    s.winner_of.clear();
    s.weight.clear();
    if coef.merge {
        s.winner_of.resize(n, 0);
        resolve(&s.cands, &mut s.winner_of, &mut s.merge);
        if friction {
            soft_weights_and_touch(&s.cands, &mut s.weight, &mut s.touch);
        } else {
            soft_weights(&s.cands, &mut s.weight);
        }
    } else {
        s.winner_of.extend(0..n);
        s.weight.resize(n, 1.0);
    }
    if friction {
        let hits = &s.hits;
        adopt_springs(&s.winner_of, hist, |c| idx(hits[c].0, hits[c].1));
    }
    s.sums.clear();
    s.sums.resize(
        n,
        (
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
            0.0,
            0.0,
        ),
    );
    let mut any_skipped = false;
    for c in 0..n {
        let wt = s.weight[c];
        if skipped(&s.winner_of, &s.weight, c) {
            any_skipped = true;
            continue;
        }
        let (slot, end, hit) = s.hits[c];
        let spring = if friction {
            hist[idx(slot, end)]
        } else {
            Vec3::zeros()
        };
        let cap_overlap = (friction && coef.merge).then(|| s.touch.overlap[c]);
        let (force, point, spring) = force_of(slot, spring, &hit, cap_overlap);
        if friction {
            hist[idx(slot, end)] = spring;
        }
        let sum = &mut s.sums[s.winner_of[c]];
        sum.0 += force * wt;
        if rotation {
            sum.1 += (point - kb.x).cross(&force) * wt;
        }
        sum.2 += s.cands[c].normal * wt;
        sum.3 += point * wt;
        sum.4 += wt;
        sum.5 += wall_elastic(coef, hit.overlap, &spring) * wt;
    }
    if friction && any_skipped {
        let hits = &s.hits;
        skipped_take_leaders_springs(&s.winner_of, &s.weight, hist, |c| idx(hits[c].0, hits[c].1));
    }
    for wi in 0..n {
        if s.winner_of[wi] != wi {
            continue;
        }
        let (slot, _, mut hit) = s.hits[wi];
        let (force, moment, nsum, psum, wsum, elastic) = s.sums[wi];
        let nn = nsum.norm();
        // Members of one group face within 45° of their leader, so the mean normal is > 0.
        if nn > 0.0 {
            hit.into_wall = -nsum / nn;
        }
        on(WallContact {
            hit,
            radius: caps[slot].radius,
            force,
            point: psum / wsum,
            moment,
            elastic,
        });
    }
}

/// Elastic energy of a wall contact of overlap `overlap_m` and tangential spring `h`, J.
#[inline(always)]
fn wall_elastic(coef: &LawCoefficients, overlap_m: f64, h: &Vec3) -> f64 {
    0.5 * coef.kn_half * overlap_m * overlap_m + 0.5 * coef.kt_half * h.norm_squared()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_contacts_at_each_penetrating_cap() {
        let floor = Wall::Plane {
            point_m: Vec3::zeros(),
            normal: Vec3::z(),
            velocity_m_per_s: Vec3::zeros(),
        };
        let [h, none] = floor.hits(&Vec3::new(0.0, 0.0, 0.5), &Vec3::new(2.0, 0.0, 3.0), 1.0);
        let h = h.unwrap();
        assert!(none.is_none());
        assert!((h.overlap - 0.5).abs() < 1e-15 && h.axis_point.x == 0.0);
        assert!((h.point(1.0) - Vec3::new(0.0, 0.0, -0.25)).norm() < 1e-15);
        // Lying flat: both ends.
        let [a, b] = floor.hits(&Vec3::new(0.0, 0.0, 0.9), &Vec3::new(4.0, 0.0, 0.9), 1.0);
        assert!(
            (a.unwrap().overlap - 0.1).abs() < 1e-15
                && (b.unwrap().axis_point.x - 4.0).abs() < 1e-15
        );
        let [a, b] = floor.hits(&Vec3::new(0.0, 0.0, 1.0), &Vec3::new(1.0, 0.0, 1.0), 1.0);
        assert!(a.is_none() && b.is_none());
    }

    #[test]
    fn cylinder_inside() {
        let c = Wall::Cylinder {
            center_x_m: 0.0,
            center_y_m: 0.0,
            radius_m: 10.0,
        };
        let h = c.point_hit(&Vec3::new(9.5, 0.0, 0.0), 1.0).unwrap();
        assert!((h.overlap - 0.5).abs() < 1e-14 && (h.into_wall - Vec3::x()).norm() < 1e-15);
        let [a, b] = c.hits(&Vec3::new(8.0, 0.0, 0.0), &Vec3::new(0.0, 8.0, 0.0), 1.0);
        assert!(a.is_none() && b.is_none());
        let [a, b] = c.hits(&Vec3::new(0.0, -9.5, 0.0), &Vec3::new(0.0, -9.5, 4.0), 1.0);
        assert!((a.unwrap().into_wall + Vec3::y()).norm() < 1e-15 && b.is_some());
    }

    fn study_walls() -> [Wall; 3] {
        [
            Wall::Plane {
                point_m: Vec3::zeros(),
                normal: Vec3::z(),
                velocity_m_per_s: Vec3::zeros(),
            },
            // A piston, tilted so no axis is special.
            Wall::Plane {
                point_m: Vec3::new(0.0, 0.0, 0.1),
                normal: Vec3::new(0.1, -0.2, -1.0).normalize(),
                velocity_m_per_s: Vec3::zeros(),
            },
            Wall::Cylinder {
                center_x_m: 0.01,
                center_y_m: -0.02,
                radius_m: 0.05,
            },
        ]
    }

    proptest::proptest! {
        /// `clear_of` may only say "clear" where no cap of the body can touch: any cap centre
        /// within `reach − r` of the body's centre misses the wall.
        #[test]
        fn a_clear_body_has_no_hit(
            cx in -0.06f64..0.06, cy in -0.06f64..0.06, cz in -0.01f64..0.11,
            dx in -1.0f64..1.0, dy in -1.0f64..1.0, dz in -1.0f64..1.0,
            len in 0.0f64..0.02, r in 0.0005f64..0.005, spare in 0.0f64..0.005,
        ) {
            let c = Vec3::new(cx, cy, cz);
            let d = Vec3::new(dx, dy, dz);
            let d = if d.norm() > 1e-6 { d.normalize() * len } else { Vec3::zeros() };
            for wall in study_walls() {
                if wall.clear_of(&c, len + r + spare) {
                    proptest::prop_assert!(wall.point_hit(&(c + d), r).is_none());
                }
            }
        }
    }

    /// The bound is tight: a cap reaching into the wall by a micrometre is never clear, one a
    /// micrometre short of it is.
    #[test]
    fn clear_of_is_tight() {
        let [floor, _, cyl] = study_walls();
        let reach = 0.015;
        assert!(!floor.clear_of(&Vec3::new(0.0, 0.0, reach - 1e-6), reach));
        assert!(floor.clear_of(&Vec3::new(0.0, 0.0, reach + 1e-6), reach));
        // The cylinder's axis is at (0.01, -0.02); its wall 0.05 from it.
        let at = |rho: f64| Vec3::new(0.01 + rho, -0.02, 0.3);
        assert!(!cyl.clear_of(&at(0.05 - reach + 1e-6), reach));
        assert!(cyl.clear_of(&at(0.05 - reach - 1e-6), reach));
        // A body wider than the cylinder is never clear of it.
        assert!(!cyl.clear_of(&at(0.0), 0.06));
    }
}
