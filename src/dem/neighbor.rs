//! Broad phase: a uniform cell grid over capsule bounding spheres, building a Verlet list of
//! capsule pairs within `r_i + r_j + skin` of each other (SPEC §4: cells, a contact tolerance,
//! re-boxing only after a body has moved far enough).
//!
//! The list is rebuilt only when some capsule end point has moved more than `skin/2` since the
//! last build: then no pair outside the list can have come into contact. Building is O(N):
//! counting sort of capsules into cells of size ≥ the largest bounding diameter plus the skin,
//! and a 27-cell search per capsule. Pairs are kept sorted by body pair, then capsule pair
//! `(i, j)`, which makes the force sums independent of when the list was built, of its skin,
//! and of the thread count, and puts the capsule pairs of one body pair side by side for the
//! merge into physical contacts.

use super::Vec3;
use super::segment::closest_parameters;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// World data of one capsule slot, SI. `radius == 0` marks an unused slot (bodies of a scene
/// with mixed templates are padded to the largest capsule count).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct CapsuleWorld {
    pub a: Vec3,
    pub b: Vec3,
    pub radius: f64,
    pub body: u32,
    /// `a == b`: a sphere (fast path).
    pub point: bool,
}

fn centre(c: &CapsuleWorld) -> Vec3 {
    (c.a + c.b) * 0.5
}

/// Radius of a capsule's bounding sphere about its centre, m.
fn bound(c: &CapsuleWorld) -> f64 {
    0.5 * (c.b - c.a).norm() + c.radius
}

/// A uniform cell grid of capsule centres; cells are at least the largest bounding diameter
/// plus the largest reach asked of [`Grid::walk`], so the 27 cells around a capsule hold
/// every capsule it can be listed with.
struct Grid<'a> {
    lo: Vec3,
    h: f64,
    dims: [usize; 3],
    cell_start: &'a [u32],
    /// Per capsule in cell order: centre, bounding radius, index, body.
    cell_sph: Vec<(Vec3, f64, u32, u32)>,
}

impl Grid<'_> {
    fn cell_index(&self, p: &Vec3) -> [usize; 3] {
        let mut ix = [0usize; 3];
        for k in 0..3 {
            ix[k] = (((p[k] - self.lo[k]) / self.h) as usize).min(self.dims[k] - 1);
        }
        ix
    }

    fn flat(&self, ix: [usize; 3]) -> usize {
        (ix[2] * self.dims[1] + ix[1]) * self.dims[0] + ix[0]
    }

    /// Pushes onto `js` every capsule `j` of another body whose axis comes within
    /// `r_i + r_j + extra` of capsule `i`'s, where `reach(j)` gives `extra` (`None`: skip j).
    fn walk(
        &self,
        caps: &[CapsuleWorld],
        i: usize,
        reach: impl Fn(u32) -> Option<f64>,
        js: &mut Vec<u32>,
    ) {
        let ci = &caps[i];
        let mi = centre(ci);
        let ri = bound(ci);
        let di = ci.b - ci.a;
        let ix = self.cell_index(&mi);
        let dims = self.dims;
        for z in ix[2].saturating_sub(1)..(ix[2] + 2).min(dims[2]) {
            for y in ix[1].saturating_sub(1)..(ix[1] + 2).min(dims[1]) {
                let row = (z * dims[1] + y) * dims[0];
                let x0 = ix[0].saturating_sub(1);
                let x1 = (ix[0] + 2).min(dims[0]);
                // Cells x0..x1 of a row are contiguous in cell order.
                let (s, e) = (
                    self.cell_start[row + x0] as usize,
                    self.cell_start[row + x1] as usize,
                );
                for &(mj, rj, j, bj) in &self.cell_sph[s..e] {
                    if bj == ci.body {
                        continue;
                    }
                    let Some(extra) = reach(j) else {
                        continue;
                    };
                    let reach_b = ri + rj + extra;
                    if (mj - mi).norm_squared() >= reach_b * reach_b {
                        continue;
                    }
                    let cj = &caps[j as usize];
                    let dj = cj.b - cj.a;
                    let (s, t) = closest_parameters(&ci.a, &di, &cj.a, &dj);
                    let g = (cj.a + dj * t) - (ci.a + di * s);
                    let reach = ci.radius + cj.radius + extra;
                    if g.norm_squared() < reach * reach {
                        js.push(j);
                    }
                }
            }
        }
    }
}

/// The order of the list: body pair, then capsule pair.
#[inline]
fn order_key(caps: &[CapsuleWorld], (i, j): (u32, u32)) -> (u32, u32, u32, u32) {
    (caps[i as usize].body, caps[j as usize].body, i, j)
}

/// The values of `old` (one per pair of `old_pairs`) for the pairs of `new_pairs` that were in
/// the old list, the default for the others. Both lists are in list order (body pair, then
/// capsule pair), so one merge walk does it.
pub fn carry_by_pair<T: Copy + Default>(
    caps: &[CapsuleWorld],
    old_pairs: &[(u32, u32)],
    old: &[T],
    new_pairs: &[(u32, u32)],
) -> Vec<T> {
    let mut out = vec![T::default(); new_pairs.len()];
    for_each_kept(caps, old_pairs, new_pairs, |p, k| {
        if k < old.len() {
            out[p] = old[k];
        }
    });
    out
}

/// Calls `f(new index, old index)` for every pair of `new_pairs` that was in `old_pairs`
/// (both in list order: one merge walk).
fn for_each_kept(
    caps: &[CapsuleWorld],
    old_pairs: &[(u32, u32)],
    new_pairs: &[(u32, u32)],
    mut f: impl FnMut(usize, usize),
) {
    let mut k = 0usize;
    let key_of = |k: usize| old_pairs.get(k).map(|&p| order_key(caps, p));
    let mut key_k = key_of(0);
    for (p, key) in new_pairs.iter().enumerate() {
        let key_n = order_key(caps, *key);
        while key_k.is_some_and(|ko| ko < key_n) {
            k += 1;
            key_k = key_of(k);
        }
        if key_k == Some(key_n) {
            f(p, k);
        }
    }
}

/// The list and its per-body index.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    /// Capsule pairs `(i, j)`, `i < j`, sorted.
    pub pairs: Vec<(u32, u32)>,
    /// Tangential spring per pair (empty when the scene has no friction).
    pub history: Vec<Vec3>,
    /// Per pair: the summed travel of its two bodies below which it cannot touch yet, m
    /// (`Kin::travel_m`; 0: unknown, evaluate it), written by the pair pass, carried with
    /// the pairs through every rebuild; empty unless `keep_gaps`.
    pub gap_until: Vec<f64>,
    /// Whether the list keeps `gap_until` (scenes of several capsules per body).
    pub keep_gaps: bool,
    /// Per body: `entries[start[b]..start[b+1]]` are `pair << 1 | side` (side 1 = the body is j).
    pub start: Vec<u32>,
    /// Work items of the pair pass: `pairs[chunks[c]..chunks[c+1]]`, about `chunk_pairs` each,
    /// cut only between body pairs (so a body pair's capsule pairs are in one item).
    pub chunks: Vec<u32>,
    pub entries: Vec<u32>,
    // Grid scratch, kept to avoid reallocation.
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    pub builds: u64,
    /// Builds that were partial ([`NeighborList::refresh`]).
    pub refreshes: u64,
}

impl NeighborList {
    /// An empty list that keeps [`NeighborList::gap_until`] or not.
    pub fn keeping_gaps(keep_gaps: bool) -> NeighborList {
        NeighborList {
            keep_gaps,
            ..Default::default()
        }
    }

    /// Rebuilds the list for `caps` (slots grouped by body, `k` per body) with `skin`, carrying
    /// the tangential history of pairs that stay in the list.
    pub fn rebuild(
        &mut self,
        caps: &[CapsuleWorld],
        n_bodies: usize,
        skin: f64,
        keep_history: bool,
        chunk_pairs: usize,
    ) {
        self.builds += 1;
        let n = caps.len();
        let mut new_pairs: Vec<(u32, u32)> = Vec::new();
        if let Some(grid) = self.grid(caps, skin) {
            const CH: usize = 256;
            let per: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CH))
                .into_par_iter()
                .map(|chunk| {
                    let mut out = Vec::new();
                    let mut js: Vec<u32> = Vec::new();
                    for i in chunk * CH..((chunk + 1) * CH).min(n) {
                        if caps[i].radius <= 0.0 {
                            continue;
                        }
                        js.clear();
                        grid.walk(caps, i, |j| (j as usize > i).then_some(skin), &mut js);
                        js.sort_unstable();
                        out.extend(js.iter().map(|&j| (i as u32, j)));
                    }
                    out
                })
                .collect();
            new_pairs.reserve(per.iter().map(|v| v.len()).sum());
            for v in per {
                new_pairs.extend(v);
            }
            // By body pair, then capsule pair: the capsule pairs of one body pair (merged
            // into physical contacts) are contiguous. The pairs come out by i, then j, and a
            // body's capsule slots are contiguous, so the list is already by body i: only each
            // body's run needs sorting, and only if it has several capsules i (a sphere's run
            // is in order). The whole-list sort this replaces cost the 2,470-sphere paper pour
            // 13 % of its wall time (835 s → 723 s, docs/dem.md).
            let mut s = 0;
            while s < new_pairs.len() {
                let bi = caps[new_pairs[s].0 as usize].body;
                let mut e = s + 1;
                while e < new_pairs.len() && caps[new_pairs[e].0 as usize].body == bi {
                    e += 1;
                }
                if new_pairs[s].0 != new_pairs[e - 1].0 {
                    new_pairs[s..e].sort_unstable_by_key(|&p| order_key(caps, p));
                }
                s = e;
            }
        }
        self.install(caps, n_bodies, new_pairs, keep_history, chunk_pairs);
    }

    /// Refreshes only the pairs of the capsules marked `moved` (at least every capsule that
    /// went more than `skin/2` since its last listing; the caller adds those past a quarter of
    /// the skin), keeping every other listed pair. `slack[c]` is how far an unmarked capsule
    /// has gone since its own last listing, which must be under `skin/2`. A pair of a
    /// moved capsule `i` with a capsule `j` is listed when its gap is below
    /// `skin + slack[j]`: `j` may go on for up to `skin/2` from its own reference before it
    /// is refreshed in turn, that is up to `skin/2 + slack[j]` from where it is now, and `i`
    /// up to `skin/2` from now, so an unlisted pair cannot close its gap before one of the two
    /// is refreshed again. The list is the one a full rebuild gives up to pairs apart (which
    /// give no force), in the same order: the forces are the same bits.
    #[allow(clippy::too_many_arguments)]
    pub fn refresh(
        &mut self,
        caps: &[CapsuleWorld],
        n_bodies: usize,
        skin: f64,
        keep_history: bool,
        chunk_pairs: usize,
        moved: &[bool],
        slack: &[f64],
    ) {
        self.builds += 1;
        self.refreshes += 1;
        // Only unmarked partners widen a moved capsule's reach, so only their slack sizes the
        // cells (a marked capsule may have gone far: a coarser grid would cost, not help).
        let max_slack = slack
            .iter()
            .zip(moved)
            .filter(|&(_, &m)| !m)
            .fold(0.0f64, |a, (&b, _)| a.max(b));
        let movers: Vec<usize> = (0..caps.len())
            .filter(|&c| moved[c] && caps[c].radius > 0.0)
            .collect();
        let mut fresh: Vec<(u32, u32)> = Vec::new();
        if let Some(grid) = self.grid(caps, skin + max_slack) {
            const CH: usize = 64;
            let per: Vec<Vec<(u32, u32)>> = movers
                .par_chunks(CH)
                .map(|chunk| {
                    let mut out = Vec::new();
                    let mut js: Vec<u32> = Vec::new();
                    for &i in chunk {
                        js.clear();
                        // A pair of two movers is found once, from its lower capsule.
                        let reach = |j: u32| {
                            let j = j as usize;
                            if moved[j] {
                                (j > i).then_some(skin)
                            } else {
                                Some(skin + slack[j])
                            }
                        };
                        grid.walk(caps, i, reach, &mut js);
                        out.extend(js.iter().map(|&j| {
                            let (a, b) = (i.min(j as usize), i.max(j as usize));
                            (a as u32, b as u32)
                        }));
                    }
                    out
                })
                .collect();
            for v in per {
                fresh.extend(v);
            }
        }
        fresh.sort_unstable_by_key(|&p| order_key(caps, p));
        // The kept pairs (neither capsule moved) are in order already: merge the two lists.
        let mut new_pairs = Vec::with_capacity(self.pairs.len() + fresh.len());
        let mut f = fresh.into_iter().peekable();
        for &p in self
            .pairs
            .iter()
            .filter(|&&(i, j)| !moved[i as usize] && !moved[j as usize])
        {
            let key = order_key(caps, p);
            while let Some(&q) = f.peek() {
                if order_key(caps, q) < key {
                    new_pairs.push(q);
                    f.next();
                } else {
                    break;
                }
            }
            new_pairs.push(p);
        }
        new_pairs.extend(f);
        self.install(caps, n_bodies, new_pairs, keep_history, chunk_pairs);
    }

    /// The cell grid of `caps` for pairs within `reach_extra` of touching (`None`: no capsule).
    fn grid(&mut self, caps: &[CapsuleWorld], reach_extra: f64) -> Option<Grid<'_>> {
        let n = caps.len();
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        let mut rmax: f64 = 0.0;
        for c in caps.iter().filter(|c| c.radius > 0.0) {
            let m = centre(c);
            lo = lo.inf(&m);
            hi = hi.sup(&m);
            rmax = rmax.max(bound(c));
        }
        if rmax <= 0.0 {
            return None;
        }
        let mut h = 2.0 * rmax + reach_extra;
        let ext = hi - lo;
        let mut dims = [0usize; 3];
        loop {
            for k in 0..3 {
                dims[k] = ((ext[k] / h).floor() as usize + 1).max(1);
            }
            // Bodies flung far away must not blow the grid up: cap the cell count.
            if dims[0] * dims[1] * dims[2] <= 4 * n + 64 {
                break;
            }
            h *= 1.5;
        }
        let ncell = dims[0] * dims[1] * dims[2];
        let grid = Grid {
            lo,
            h,
            dims,
            cell_start: &[],
            cell_sph: Vec::new(),
        };
        self.cell_of.clear();
        self.cell_of.extend(caps.iter().map(|c| {
            if c.radius > 0.0 {
                grid.flat(grid.cell_index(&centre(c))) as u32
            } else {
                u32::MAX
            }
        }));
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            if c != u32::MAX {
                self.cell_start[c as usize + 1] += 1;
            }
        }
        for i in 0..ncell {
            self.cell_start[i + 1] += self.cell_start[i];
        }
        self.cell_items.clear();
        self.cell_items.resize(self.cell_start[ncell] as usize, 0);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            if c != u32::MAX {
                self.cell_items[fill[c as usize] as usize] = i as u32;
                fill[c as usize] += 1;
            }
        }
        // Bounding spheres in cell order: the inner loop reads contiguous memory.
        let cell_sph = self
            .cell_items
            .iter()
            .map(|&j| {
                let c = &caps[j as usize];
                (centre(c), bound(c), j, c.body)
            })
            .collect();
        Some(Grid {
            cell_start: &self.cell_start,
            cell_sph,
            ..grid
        })
    }

    /// Installs `new_pairs` (in list order) as the list: carries the springs of pairs present
    /// in both lists, cuts the work items and indexes the pairs per body.
    fn install(
        &mut self,
        caps: &[CapsuleWorld],
        n_bodies: usize,
        new_pairs: Vec<(u32, u32)>,
        keep_history: bool,
        chunk_pairs: usize,
    ) {
        debug_assert!(
            new_pairs
                .windows(2)
                .all(|w| order_key(caps, w[0]) < order_key(caps, w[1]))
        );
        // One walk carries the springs and the gaps of the pairs that stay listed.
        let mut history = vec![Vec3::zeros(); if keep_history { new_pairs.len() } else { 0 }];
        let mut gaps = vec![0.0; if self.keep_gaps { new_pairs.len() } else { 0 }];
        for_each_kept(caps, &self.pairs, &new_pairs, |p, k| {
            if let (Some(h), Some(&o)) = (history.get_mut(p), self.history.get(k)) {
                *h = o;
            }
            if let (Some(g), Some(&o)) = (gaps.get_mut(p), self.gap_until.get(k)) {
                *g = o;
            }
        });
        self.history = history;
        self.gap_until = gaps;
        self.pairs = new_pairs;
        self.chunks.clear();
        self.chunks.push(0);
        let body_pair = |&(i, j): &(u32, u32)| (caps[i as usize].body, caps[j as usize].body);
        let mut last = 0usize;
        for p in 1..self.pairs.len() {
            if p - last >= chunk_pairs && body_pair(&self.pairs[p]) != body_pair(&self.pairs[p - 1])
            {
                self.chunks.push(p as u32);
                last = p;
            }
        }
        if !self.pairs.is_empty() {
            self.chunks.push(self.pairs.len() as u32);
        }
        // Per-body entries, in pair order.
        self.start.clear();
        self.start.resize(n_bodies + 1, 0);
        for &(i, j) in &self.pairs {
            self.start[caps[i as usize].body as usize + 1] += 1;
            self.start[caps[j as usize].body as usize + 1] += 1;
        }
        for b in 0..n_bodies {
            self.start[b + 1] += self.start[b];
        }
        self.entries.clear();
        self.entries.resize(self.start[n_bodies] as usize, 0);
        let mut fill = self.start.clone();
        for (p, &(i, j)) in self.pairs.iter().enumerate() {
            let bi = caps[i as usize].body as usize;
            let bj = caps[j as usize].body as usize;
            self.entries[fill[bi] as usize] = (p as u32) << 1;
            fill[bi] += 1;
            self.entries[fill[bj] as usize] = ((p as u32) << 1) | 1;
            fill[bj] += 1;
        }
    }

    /// Number of work items of the pair pass.
    pub fn chunk_count(&self) -> usize {
        self.chunks.len().saturating_sub(1)
    }

    /// Bytes held, for the memory report.
    pub fn bytes(&self) -> usize {
        self.pairs.capacity() * 8
            + self.history.capacity() * 24
            + self.gap_until.capacity() * 8
            + (self.start.capacity() + self.entries.capacity() + self.chunks.capacity()) * 4
            + (self.cell_of.capacity() + self.cell_start.capacity() + self.cell_items.capacity())
                * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(x: f64, y: f64, body: u32) -> CapsuleWorld {
        let p = Vec3::new(x, y, 0.0);
        CapsuleWorld {
            a: p,
            b: p,
            radius: 1.0,
            body,
            point: true,
        }
    }

    #[test]
    fn a_refresh_lists_a_partner_that_can_still_come_back() {
        // Spheres of radius 1, skin 1. Listed at x = 0 and x = 3 (gap 1 = skin: not listed).
        // Sphere 1 drifts 0.24 away (under a quarter of the skin: not refreshed, slack 0.24);
        // sphere 0 moves 0.585 sideways (past half the skin: refreshed); their gap is then 1.089,
        // above the skin. Afterwards each may go just under half the skin from its reference
        // without a rebuild (sphere 1 back to x = 2.51, sphere 0 0.49 towards it), and then they
        // overlap: the refresh must have listed them, which only the slack term does.
        let skin = 1.0;
        let mut caps = vec![sphere(0.0, 0.0, 0), sphere(3.0, 0.0, 1)];
        let mut nl = NeighborList::default();
        nl.rebuild(&caps, 2, skin, false, 64);
        assert!(nl.pairs.is_empty());
        let ref1 = caps[1].a;
        caps[1] = sphere(3.24, 0.0, 1);
        caps[0] = sphere(0.2, 0.55, 0);
        let slack = [0.0, (caps[1].a - ref1).norm()];
        let gap = (caps[1].a - caps[0].a).norm() - 2.0;
        assert!(gap > skin && gap < skin + slack[1], "gap {gap}");
        nl.refresh(&caps, 2, skin, false, 64, &[true, false], &slack);
        // The motion the rebuild rule still allows, and the overlap it reaches.
        let ref0 = caps[0].a;
        let p1 = Vec3::new(2.51, 0.0, 0.0);
        let p0 = ref0 + (p1 - ref0).normalize() * 0.49;
        assert!((p1 - ref1).norm() < 0.5 * skin && (p0 - ref0).norm() < 0.5 * skin);
        assert!((p1 - p0).norm() < 2.0, "the two must come to touch");
        assert_eq!(nl.pairs, vec![(0, 1)]);
    }
}
