//! One physical contact, one spring (issue 12).
//!
//! A body is a union of capsules, and where several of them meet at a shared cap centre (the
//! tetrapod's centre: 4 capsules; a tetrahedron's vertex: 3; the dolos' joints) or overlap (a
//! near-sphere of four short capsules), one touch of the union's surface is seen by 2–16
//! capsule pairs at nearly the same point with nearly the same normal. Summing them would
//! multiply the local stiffness and the force, and count the touch 2–16 times in P(f), k and
//! the coordination number, with a bias that differs from shape to shape.
//!
//! The rule: the capsule-level contacts of one body pair (or one body and one wall) are
//! grouped into physical contacts, deepest overlap first: a contact joins the first deeper one
//! whose point is within [`MERGE_DISTANCE_RADII`] capsule radii of its own and whose normal is
//! within [`MERGE_ANGLE_DEG`] of its own; otherwise it starts a physical contact of its own.
//! Each physical contact is carried by its deepest capsule contact alone ("deepest overlap
//! wins": the deepest pair is the one whose surfaces interpenetrate where the union's surface
//! is, the others are buried caps of the same joint), with one tangential spring that every
//! member of the group keeps a copy of, so the spring survives when another member becomes
//! the deepest. Between two bodies, members nearly as deep as the deepest (within
//! [`MERGE_BLEND_FRACTION`]) lend it their normal and point, weighted, so that the force turns
//! smoothly across the crease where two capsules of a body overlap ([`blended`]); a wall
//! contact keeps its deepest cap's geometry. Contacts that are far apart or face different
//! ways (an arm resting in the crotch between two arms of another body touches both arms:
//! normals ~70° apart) stay separate physical contacts.
//!
//! The order is deterministic (depth, then the members' order in the list), so the result does
//! not depend on threads or on when the neighbour list was built.

use crate::dem::Vec3;

/// Capsule contacts of one body pair whose points are closer than this many (smaller) capsule
/// radii, and whose normals agree within [`MERGE_ANGLE_DEG`], are one physical contact.
pub const MERGE_DISTANCE_RADII: f64 = 1.0;
/// Largest angle between the normals of capsule contacts that are one physical contact, °.
pub const MERGE_ANGLE_DEG: f64 = 45.0;

/// Members of a physical contact at least this close to the deepest one's overlap (as a
/// fraction of it) share the contact's normal and point: the weight of a member rises
/// smoothly from 0 at `1 − MERGE_BLEND_FRACTION` of the deepest overlap to 1 at a tie.
///
/// Why: where two capsules of a body overlap, the union's surface has a crease, and the
/// deepest-wins normal jumps across it (10° and more between the members of a near-sphere of
/// four short capsules). A body pressed into the crease then sees its force turn every step
/// as the lead passes back and forth: a step-to-step oscillation that no time step resolves
/// (the jump is a kink in the force field), that the kinetic energy of the mean velocity
/// hides, and that kept the unbalanced force of a loaded bed of AR 1.1 tetrapods at 3–5 %
/// for as long as it ran (docs/dem.md, "The crease"). Blending makes the force continuous
/// across the crease; the overlap (and so the force magnitude) stays the deepest member's.
pub const MERGE_BLEND_FRACTION: f64 = 0.25;

/// The weight of a member of overlap `overlap` in a physical contact whose deepest member
/// overlaps `deepest` (0 below the blend band, 1 at a tie, smoothstep between).
#[inline]
pub fn blend_weight(overlap: f64, deepest: f64) -> f64 {
    if deepest <= 0.0 {
        return 0.0;
    }
    let u =
        ((overlap / deepest - (1.0 - MERGE_BLEND_FRACTION)) / MERGE_BLEND_FRACTION).clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// The normal and point of the physical contact carried by candidate `w`: the weighted mean
/// of its members' ([`blend_weight`]), or `None` when no other member is in the blend band
/// (then the deepest member's own geometry is exact and is kept as it is).
#[inline]
pub fn blended(cands: &[Candidate], winner_of: &[usize], w: usize) -> Option<(Vec3, Vec3)> {
    let deepest = cands[w].overlap;
    // Below the band's edge a member weighs nothing: skip it before any division.
    let edge = (1.0 - MERGE_BLEND_FRACTION) * deepest;
    let mut any = false;
    let (mut n, mut p, mut sum) = (cands[w].normal, cands[w].point, 1.0);
    for (c, cand) in cands.iter().enumerate() {
        if c == w || winner_of[c] != w || cand.overlap <= edge {
            continue;
        }
        let k = blend_weight(cand.overlap, deepest);
        if k > 0.0 {
            any = true;
            n += cand.normal * k;
            p += cand.point * k;
            sum += k;
        }
    }
    if !any {
        return None;
    }
    let nn = n.norm();
    // Opposed normals cannot share a contact (the merge angle is 45°), so nn > 0.
    Some((if nn > 0.0 { n / nn } else { cands[w].normal }, p / sum))
}

/// A capsule-level contact as the merge rule sees it.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    /// Overlap, m (> 0).
    pub overlap: f64,
    /// Unit normal.
    pub normal: Vec3,
    /// Contact point, m.
    pub point: Vec3,
    /// The smaller capsule radius of the contact, m.
    pub radius: f64,
}

/// Scratch space of [`resolve`], reused across calls.
#[derive(Default, Debug, Clone)]
pub struct MergeScratch {
    order: Vec<usize>,
    winners: Vec<usize>,
}

/// Assigns every candidate to its physical contact: `winner_of[c]` is the index of the deepest
/// candidate of `c`'s group (`c` itself when it carries the contact). Visits candidates
/// deepest first (ties: lower index first).
pub fn resolve(cands: &[Candidate], winner_of: &mut [usize], scratch: &mut MergeScratch) {
    let cos_max = MERGE_ANGLE_DEG.to_radians().cos();
    let order = &mut scratch.order;
    order.clear();
    order.extend(0..cands.len());
    order.sort_by(|&a, &b| {
        cands[b]
            .overlap
            .partial_cmp(&cands[a].overlap)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    let winners = &mut scratch.winners;
    winners.clear();
    for &c in order.iter() {
        let me = &cands[c];
        let joined = winners.iter().copied().find(|&w| {
            let wc = &cands[w];
            let reach = MERGE_DISTANCE_RADII * me.radius.min(wc.radius);
            (me.point - wc.point).norm_squared() <= reach * reach
                && me.normal.dot(&wc.normal) >= cos_max
        });
        match joined {
            Some(w) => winner_of[c] = w,
            None => {
                winners.push(c);
                winner_of[c] = c;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(overlap: f64, normal: Vec3, point: Vec3) -> Candidate {
        Candidate {
            overlap,
            normal: normal.normalize(),
            point,
            radius: 1.0,
        }
    }

    #[test]
    fn a_shared_cap_is_one_contact_carried_by_the_deepest() {
        // Four capsules of a joint touching a plane at the same point.
        let c: Vec<Candidate> = [0.1, 0.3, 0.3, 0.2]
            .iter()
            .map(|&o| cand(o, Vec3::z(), Vec3::zeros()))
            .collect();
        let mut w = vec![0; 4];
        resolve(&c, &mut w, &mut MergeScratch::default());
        // The first of the two equally deep wins (ties by index).
        assert_eq!(w, vec![1, 1, 1, 1]);
    }

    #[test]
    fn the_blend_weight_rises_smoothly_from_the_band_edge_to_a_tie() {
        // Smoothstep over [1 − MERGE_BLEND_FRACTION, 1] of the deepest overlap.
        let edge = 1.0 - MERGE_BLEND_FRACTION;
        assert_eq!(blend_weight(0.5 * edge, 1.0), 0.0);
        assert_eq!(blend_weight(edge, 1.0), 0.0);
        assert_eq!(blend_weight(1.0, 1.0), 1.0);
        assert!((blend_weight(1.0 - 0.5 * MERGE_BLEND_FRACTION, 1.0) - 0.5).abs() < 1e-12);
        // Scale-free and monotone.
        let mut last = 0.0;
        for i in 0..=100 {
            let r = edge + MERGE_BLEND_FRACTION * i as f64 / 100.0;
            let w = blend_weight(r * 3e-5, 3e-5);
            assert!(w >= last && w <= 1.0);
            last = w;
        }
    }

    #[test]
    fn a_lone_deepest_keeps_its_geometry_and_a_tie_takes_the_bisector() {
        let n0 = Vec3::new(0.3f64.sin(), 0.0, 0.3f64.cos());
        let n1 = Vec3::new(-(0.3f64.sin()), 0.0, 0.3f64.cos());
        let (p0, p1) = (Vec3::new(0.2, 0.0, 0.0), Vec3::new(-0.2, 0.0, 0.0));
        // One member far out of the band: no blend.
        let c = vec![cand(0.1, n0, p0), cand(0.05, n1, p1)];
        let mut w = vec![0; 2];
        resolve(&c, &mut w, &mut MergeScratch::default());
        assert_eq!(w, vec![0, 0]);
        assert!(blended(&c, &w, 0).is_none());
        // A tie: the bisector and the midpoint.
        let c = vec![cand(0.1, n0, p0), cand(0.1, n1, p1)];
        resolve(&c, &mut w, &mut MergeScratch::default());
        let (n, p) = blended(&c, &w, 0).expect("a tie blends");
        assert!(
            (n - Vec3::z()).norm() < 1e-12 && p.norm() < 1e-12,
            "{n:?} {p:?}"
        );
        // A member of another physical contact never enters the blend.
        let far = cand(0.1, n1, Vec3::new(5.0, 0.0, 0.0));
        let c = vec![cand(0.1, n0, p0), far];
        resolve(&c, &mut w, &mut MergeScratch::default());
        assert_eq!(w, vec![0, 1]);
        assert!(blended(&c, &w, 0).is_none() && blended(&c, &w, 1).is_none());
    }

    #[test]
    fn far_apart_or_differently_facing_contacts_stay_separate() {
        let c = vec![
            cand(0.1, Vec3::z(), Vec3::zeros()),
            // 3 radii away: another touch (a rod's other end).
            cand(0.1, Vec3::z(), Vec3::new(3.0, 0.0, 0.0)),
            // Same place, normal 70° away: the other arm of a crotch.
            cand(
                0.05,
                Vec3::new(70f64.to_radians().sin(), 0.0, 70f64.to_radians().cos()),
                Vec3::new(0.2, 0.0, 0.0),
            ),
            // Half a radius away, 20° off: the same touch.
            cand(
                0.02,
                Vec3::new(20f64.to_radians().sin(), 0.0, 20f64.to_radians().cos()),
                Vec3::new(0.5, 0.0, 0.0),
            ),
        ];
        let mut w = vec![0; 4];
        resolve(&c, &mut w, &mut MergeScratch::default());
        assert_eq!(w, vec![0, 1, 2, 0]);
    }
}
