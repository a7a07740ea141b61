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
//! the deepest. Contacts that are far apart or face different ways (an arm resting in the
//! crotch between two arms of another body touches both arms: normals ~70° apart) stay
//! separate physical contacts.
//!
//! The order is deterministic (depth, then the members' order in the list), so the result does
//! not depend on threads or on when the neighbour list was built.

use crate::dem::Vec3;

/// Capsule contacts of one body pair whose points are closer than this many (smaller) capsule
/// radii, and whose normals agree within [`MERGE_ANGLE_DEG`], are one physical contact.
pub const MERGE_DISTANCE_RADII: f64 = 1.0;
/// Largest angle between the normals of capsule contacts that are one physical contact, °.
pub const MERGE_ANGLE_DEG: f64 = 45.0;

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
