//! One physical contact, one spring (issue 12).
//!
//! A body is a union of capsules, and where several of them meet at a shared cap centre (the
//! tetrapod's centre: 4 capsules; a tetrahedron's vertex: 3; the dolos' joints) or overlap (a
//! near-sphere of four short capsules), one touch of the union's surface is seen by 2–16
//! capsule pairs at nearly the same point with nearly the same normal. Summing them would
//! multiply the local stiffness and the force, and count the touch 2–16 times in P(f), k and
//! the coordination number, with a bias that differs from shape to shape.
//!
//! The rule has two parts, one for the forces and one for the count.
//!
//! **Forces: soft weights.** Every capsule-level contact `c` of one body pair (or one body and
//! one wall) computes its own force `F_c` (its own overlap, normal, point and tangential
//! spring) and applies `w_c · F_c`, with
//!
//! `w_c = 1 / (1 + Σ_{d ≠ c} m·R / (1 + (1 − m)·R))`, `R = (δ_d / δ_c)^p`, `m = m(c, d)`,
//!
//! with `p` = [`MERGE_DEPTH_EXPONENT`], where `δ` is the overlap and `m(c, d) ∈ [0, 1]` says
//! how much `c` and `d` are one touch: 1 when their points are close and their normals agree,
//! 0 when they are far apart or face different ways, smooth in between ([`membership`]). For
//! two members this is `w_c = 1 − m·(1 − s_c)` with `s_c = 1 / (1 + R)` the share `c` would
//! have in a full merge: the membership interpolates between two contacts (`m` = 0) and one
//! (`m` = 1), and never takes more than `m` of a member's force however much deeper the other
//! is (a plain `1 / (1 + Σ m·R)` would: at 50° to a member 1.25× deeper, `m` = 0.19 left a
//! weight of 0.02 where the hard rule gave 1, and cost the AR 1.1 near-sphere bed 0.4 of its
//! coordination number). So a touch seen by `n` equal capsule
//! pairs (a tetrapod's centre joint on a plane: 4 caps at one point) applies its force once
//! (`n` weights of `1/n`), a buried cap (overlap 0.7 of the deepest) weighs 2·10⁻⁴ ("deepest
//! overlap wins", but never by a switch), a contact far from every other weighs 1, and two
//! contacts half-way between one touch and two weigh between. Each weight is a continuous
//! function of the geometry, with no threshold and no order: the force field has no jump when
//! a member crosses an angle or a distance limit, nor when two members swap depth. The
//! earlier rule (the deepest member of a group alone, groups by a hard 45° and one-radius
//! limit) switched a member's whole force on and off at a limit: a body pressed onto a
//! contact whose normal sat at 45.001° from a deeper one chattered forever, as the 22 N member
//! joined and left every few steps (docs/dem.md, "session 14"). Where two capsules of
//! a body overlap (a crease in the union's surface), the weights hand the force from one to
//! the other across a band of about ±10 % in overlap, smoothly.
//!
//! **Count: hard groups.** What a user counts (the physical contacts of P(f), k and the
//! coordination number, and the contact records) are groups ([`resolve`]): deepest first, a
//! contact joins the first deeper group leader whose point is within [`MERGE_DISTANCE_RADII`]
//! capsule radii of its own and whose normal is within [`MERGE_ANGLE_DEG`] of its own;
//! otherwise it leads a group of its own. A group's force is the sum of its members' weighted
//! forces, its point and normal their weighted means, its overlap its leader's. The count
//! jumps by one where a member crosses a limit; the forces do not.
//!
//! **Springs.** Each member keeps its own tangential spring (its own slot), advanced by its own
//! motion and capped by its touch's normal force ([`Touch`]: the members' weighted overlap,
//! not its own, so a shallow member's spring is not cut back to its sliver of the touch's
//! friction); one that has just started touching takes its group's (the leader's, or for a
//! new leader the first member that has one). So a touch keeps its friction when the
//! deepest member changes.
//!
//! Contacts that are far apart or face different ways (an arm resting in the crotch between
//! two arms of another body touches both arms: normals ~70° apart) stay separate.
//!
//! Everything is in the members' list order: the result does not depend on threads or on
//! when the neighbour list was built.

use crate::dem::Vec3;

/// Capsule contacts of one body pair whose points are closer than this many (smaller) capsule
/// radii, and whose normals agree within [`MERGE_ANGLE_DEG`], are one physical contact (the
/// count; the middle of the soft distance band of the forces).
pub const MERGE_DISTANCE_RADII: f64 = 1.0;
/// Largest angle between the normals of capsule contacts that are one physical contact, °
/// (the count; the middle of the soft angle band of the forces).
pub const MERGE_ANGLE_DEG: f64 = 45.0;
/// Half width of the angle band of [`membership`], °: members are fully one touch below
/// `MERGE_ANGLE_DEG − this` and fully apart above `MERGE_ANGLE_DEG + this`.
pub const MERGE_ANGLE_BAND_DEG: f64 = 10.0;
/// Half width of the distance band of [`membership`], as a fraction of the reach
/// (`MERGE_DISTANCE_RADII` radii): fully one touch within `1 − this` of the reach, fully
/// apart beyond `1 + this`.
pub const MERGE_DISTANCE_BAND: f64 = 0.25;
/// The exponent `p` of the soft weights: how sharply the deeper member of one touch takes the
/// force. A member at 0.75 of the other's overlap weighs 10⁻³ of it, at 0.9 weighs 7 %, at a
/// tie half. Larger makes the hand-over steeper (a stiffer force field across a crease, so a
/// shorter stable step); smaller lets buried caps soften the contact.
pub const MERGE_DEPTH_EXPONENT: i32 = 24;

/// A member that is not its group's leader and weighs less than this applies no force and
/// takes its leader's spring (a buried cap at < 0.56 of a deepest member's overlap): a saving
/// of the force law, at a cost of at most this fraction of the contact's force where a member
/// crosses it (the rule of sessions ≤ 13 switched whole members on and off).
pub const MERGE_SKIP_WEIGHT: f64 = 1e-6;

#[inline]
fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// How much capsule contacts `a` and `b` are one touch: 1 when their points are within
/// `1 − MERGE_DISTANCE_BAND` of the reach and their normals within `MERGE_ANGLE_DEG −
/// MERGE_ANGLE_BAND_DEG`, 0 beyond `1 + MERGE_DISTANCE_BAND` or `MERGE_ANGLE_DEG +
/// MERGE_ANGLE_BAND_DEG`, smoothstep in distance and in the normals' cosine between, the
/// product of the two. Symmetric; C¹ in the geometry.
#[inline]
pub fn membership(a: &Candidate, b: &Candidate) -> f64 {
    membership_in(&Bands::new(), a, b)
}

/// The cosines of the angle band's edges, computed once per group.
struct Bands {
    cos_in: f64,
    cos_out: f64,
}

impl Bands {
    fn new() -> Self {
        Bands {
            cos_in: (MERGE_ANGLE_DEG - MERGE_ANGLE_BAND_DEG).to_radians().cos(),
            cos_out: (MERGE_ANGLE_DEG + MERGE_ANGLE_BAND_DEG).to_radians().cos(),
        }
    }
}

#[inline]
fn membership_in(bands: &Bands, a: &Candidate, b: &Candidate) -> f64 {
    let reach = MERGE_DISTANCE_RADII * a.radius.min(b.radius);
    let (near, far) = (
        (1.0 - MERGE_DISTANCE_BAND) * reach,
        (1.0 + MERGE_DISTANCE_BAND) * reach,
    );
    let d2 = (a.point - b.point).norm_squared();
    if d2 >= far * far {
        return 0.0;
    }
    let cos = a.normal.dot(&b.normal);
    if cos <= bands.cos_out {
        return 0.0;
    }
    let by_angle = if cos >= bands.cos_in {
        1.0
    } else {
        smoothstep((cos - bands.cos_out) / (bands.cos_in - bands.cos_out))
    };
    let by_distance = if d2 <= near * near {
        1.0
    } else {
        smoothstep((far - d2.sqrt()) / (far - near))
    };
    by_angle * by_distance
}

/// The soft weight of every candidate (see the module's rule), in `weight` (cleared first).
/// Each lies in (0, 1]; a candidate with no other near it weighs exactly 1.
pub fn soft_weights(cands: &[Candidate], weight: &mut Vec<f64>) {
    weigh(cands, weight, None);
}

/// [`soft_weights`], and each candidate's touch overlap in `touch` (see [`Touch`]).
pub fn soft_weights_and_touch(cands: &[Candidate], weight: &mut Vec<f64>, touch: &mut Touch) {
    weigh(cands, weight, Some(touch));
}

/// Each candidate's **touch overlap**, m: the overlap whose normal force caps its friction.
///
/// A member's own overlap would cap a shallow member of a deeper touch at its own sliver of
/// the touch's normal force, so its spring is cut back while it is shallow, and when it
/// becomes the deepest (the bodies roll, a near-sphere's lobes take turns) the touch's friction
/// drops to that sliver and the bodies slip. Coulomb's law belongs to the touch: every member
/// is capped by `δ*_c = (w_c·δ_c + Σ_d m(c, d)·w_d·δ_d) / (w_c + Σ_d m(c, d)·w_d)`, the
/// weighted mean overlap of its touch. Members of one touch (m = 1, weights summing to 1)
/// then hold together at most `μ·kn/2·Σ w·δ`, the touch's own Coulomb limit, exactly as much
/// as before; only how it is shared changes, and no member's spring is cut below the touch's.
/// A lone contact (m = 0 to every other) keeps its own overlap; continuous in the geometry
/// like the weights.
#[derive(Default, Debug, Clone)]
pub struct Touch {
    /// The touch overlap of each candidate, m (indexed like the candidates).
    pub overlap: Vec<f64>,
    /// The memberships `m(c, d)`, row-major `n × n` (scratch).
    memberships: Vec<f64>,
}

fn weigh(cands: &[Candidate], weight: &mut Vec<f64>, mut touch: Option<&mut Touch>) {
    weight.clear();
    let n = cands.len();
    if let Some(t) = touch.as_deref_mut() {
        t.memberships.clear();
        t.memberships.resize(n * n, 0.0);
    }
    let bands = Bands::new();
    for (c, me) in cands.iter().enumerate() {
        let mut sum = 1.0;
        for (d, other) in cands.iter().enumerate() {
            if d == c {
                continue;
            }
            let m = membership_in(&bands, me, other);
            if m > 0.0 {
                if let Some(t) = touch.as_deref_mut() {
                    t.memberships[c * n + d] = m;
                }
                // Overlaps are > 0, so the ratio is finite; it may be +∞ for a far deeper
                // member, whose term is then its limit m / (1 − m) (or +∞ at m = 1).
                let r = (other.overlap / me.overlap).powi(MERGE_DEPTH_EXPONENT);
                sum += if r.is_finite() {
                    m * r / (1.0 + (1.0 - m) * r)
                } else {
                    m / (1.0 - m)
                };
            }
        }
        weight.push(1.0 / sum);
    }
    if let Some(t) = touch {
        t.overlap.clear();
        for (c, me) in cands.iter().enumerate() {
            let (mut num, mut den) = (weight[c] * me.overlap, weight[c]);
            for (d, other) in cands.iter().enumerate() {
                let m = t.memberships[c * n + d];
                if m > 0.0 {
                    num += m * weight[d] * other.overlap;
                    den += m * weight[d];
                }
            }
            t.overlap.push(num / den);
        }
    }
}

/// Whether member `c` is left out of the force evaluation: not its group's leader and lighter
/// than [`MERGE_SKIP_WEIGHT`].
#[inline]
pub fn skipped(winner_of: &[usize], weight: &[f64], c: usize) -> bool {
    weight[c] < MERGE_SKIP_WEIGHT && winner_of[c] != c
}

/// Before the members' forces: a member that has just started touching holds no spring and
/// takes its group's, so a touch keeps its friction when another member becomes the deepest.
/// Leaders first (from the first member that holds one), then the members (from their
/// leader). `slot(c)`: where candidate `c`'s spring lives in `springs`.
pub fn adopt_springs(winner_of: &[usize], springs: &mut [Vec3], slot: impl Fn(usize) -> usize) {
    let n = winner_of.len();
    for w in 0..n {
        if winner_of[w] == w && springs[slot(w)] == Vec3::zeros() {
            if let Some(c) =
                (0..n).find(|&c| winner_of[c] == w && springs[slot(c)] != Vec3::zeros())
            {
                springs[slot(w)] = springs[slot(c)];
            }
        }
    }
    for c in 0..n {
        let w = winner_of[c];
        if w != c && springs[slot(c)] == Vec3::zeros() {
            springs[slot(c)] = springs[slot(w)];
        }
    }
}

/// After the members' forces: every [`skipped`] member holds its leader's spring (advanced).
pub fn skipped_take_leaders_springs(
    winner_of: &[usize],
    weight: &[f64],
    springs: &mut [Vec3],
    slot: impl Fn(usize) -> usize,
) {
    for c in 0..winner_of.len() {
        if skipped(winner_of, weight, c) {
            springs[slot(c)] = springs[slot(winner_of[c])];
        }
    }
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

    /// The weights' closed forms: `n` equal members weigh `1/n` each (the force applied
    /// once); a lone contact 1; a buried cap at 0.7 of the deepest `1/(1 + (1/0.7)^24)`.
    #[test]
    fn equal_members_share_one_force_and_a_buried_cap_weighs_next_to_nothing() {
        let mut w = Vec::new();
        let c: Vec<Candidate> = (0..4)
            .map(|_| cand(0.3, Vec3::z(), Vec3::zeros()))
            .collect();
        soft_weights(&c, &mut w);
        assert!(w.iter().all(|&x| (x - 0.25).abs() < 1e-15), "{w:?}");
        soft_weights(&c[..1], &mut w);
        assert_eq!(w, vec![1.0]);
        let c = vec![
            cand(1.0, Vec3::z(), Vec3::zeros()),
            cand(0.7, Vec3::z(), Vec3::new(0.1, 0.0, 0.0)),
        ];
        soft_weights(&c, &mut w);
        let buried = 1.0 / (1.0 + (1.0f64 / 0.7).powi(MERGE_DEPTH_EXPONENT));
        let deepest = 1.0 / (1.0 + 0.7f64.powi(MERGE_DEPTH_EXPONENT));
        assert!((w[1] - buried).abs() < 1e-15 && buried < 2e-4, "{w:?}");
        assert!((w[0] - deepest).abs() < 1e-15, "{w:?}");
        // Half one touch: never less than 1 − m of the force, however much deeper the other.
        let t = 50f64.to_radians();
        let c = vec![
            cand(1.0, Vec3::z(), Vec3::zeros()),
            cand(1e-3, Vec3::new(t.sin(), 0.0, t.cos()), Vec3::zeros()),
        ];
        let m = membership(&c[0], &c[1]);
        soft_weights(&c, &mut w);
        assert!(
            m > 0.1 && m < 0.3 && (w[1] - (1.0 - m)).abs() < 1e-12,
            "{m} {w:?}"
        );
        // Far apart or facing away: two contacts of full weight.
        let c = vec![
            cand(1.0, Vec3::z(), Vec3::zeros()),
            cand(0.7, Vec3::z(), Vec3::new(1.3, 0.0, 0.0)),
            cand(0.7, Vec3::x(), Vec3::zeros()),
        ];
        soft_weights(&c, &mut w);
        assert_eq!(w, vec![1.0, 1.0, 1.0]);
    }

    /// What the earlier rule switched at 45°, the weights cross smoothly: a member's weight
    /// as its normal turns from 30° to 60° from the deeper one's (overlaps 1 and 0.9, points
    /// close) rises monotonically from the merged value to 1 over the 20° band, by at most
    /// 3 % of that range per 0.1° (the steepest, near the band's outer edge, is 1.9 %: a
    /// switch would be 100 %); across the distance limit (a band of ±25 % of the reach) by at
    /// most 12 % of the range per 1 % of the reach (the steepest is 8 %, near the band's outer
    /// edge, where the deeper member's (1/0.9)^24 = 12.6 amplifies a small membership).
    #[test]
    fn a_weight_crosses_the_angle_and_distance_limits_without_a_jump() {
        let mut w = Vec::new();
        let at = |deg: f64, x: f64, w: &mut Vec<f64>| {
            let t = deg.to_radians();
            let c = vec![
                cand(1.0, Vec3::z(), Vec3::zeros()),
                cand(
                    0.9,
                    Vec3::new(t.sin(), 0.0, t.cos()),
                    Vec3::new(x, 0.0, 0.0),
                ),
            ];
            soft_weights(&c, w);
            w[1]
        };
        let merged = 1.0 / (1.0 + (1.0f64 / 0.9).powi(MERGE_DEPTH_EXPONENT));
        assert!((at(30.0, 0.0, &mut w) - merged).abs() < 1e-15);
        assert_eq!(at(60.0, 0.0, &mut w), 1.0);
        let mut last = at(30.0, 0.0, &mut w);
        for i in 1..=300 {
            let now = at(30.0 + 0.1 * i as f64, 0.0, &mut w);
            assert!(
                now >= last && now - last < 0.03 * (1.0 - merged),
                "{i}: {last} → {now}"
            );
            last = now;
        }
        let mut last = at(0.0, 0.5, &mut w);
        assert!((last - merged).abs() < 1e-15);
        for i in 1..=100 {
            let now = at(0.0, 0.5 + 0.01 * i as f64, &mut w);
            assert!(
                now >= last && now - last < 0.12 * (1.0 - merged),
                "{i}: {last} → {now}"
            );
            last = now;
        }
        assert_eq!(last, 1.0);
    }

    /// Two members swapping depth change no applied force by a jump: the sum of the weighted
    /// overlaps (the normal force's measure) is continuous through the tie.
    #[test]
    fn two_members_swap_depth_without_a_jump() {
        let mut w = Vec::new();
        let total = |a: f64, w: &mut Vec<f64>| {
            let c = vec![
                cand(a, Vec3::z(), Vec3::zeros()),
                cand(1.0, Vec3::new(0.3, 0.0, 1.0), Vec3::new(0.2, 0.0, 0.0)),
            ];
            soft_weights(&c, w);
            w[0] * a + w[1] * 1.0
        };
        let (below, above) = (total(1.0 - 1e-9, &mut w), total(1.0 + 1e-9, &mut w));
        assert!((above - below).abs() < 1e-8, "{below} {above}");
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
