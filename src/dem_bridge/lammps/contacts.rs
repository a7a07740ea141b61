//! LAMMPS's sphere contacts as aggfab's physical contacts: the records of one touch are
//! merged by the DEM's own rule ([`crate::dem::sim::merge`]).

use crate::dem::Vec3;
use crate::dem::packing::ContactRecord;
use std::collections::HashMap;

/// Merges the records of one body pair (or body and wall) that are one touch
/// ([`crate::dem::sim::merge`]): the force is the sum of the members' (LAMMPS applied them
/// all), the point their force-weighted mean, the overlap the deepest. Order: the first
/// member's place in the input.
pub(super) fn merge_physical(
    contacts: Vec<ContactRecord>,
    radius_of: impl Fn(u32) -> f64,
) -> Vec<ContactRecord> {
    use crate::dem::sim::merge::{Candidate, MergeScratch, resolve};
    let key = |c: &ContactRecord| (c.body_i, c.body_j, c.wall);
    let mut groups: HashMap<(u32, Option<u32>, Option<u32>), Vec<usize>> = HashMap::new();
    let mut order = Vec::new();
    for (i, c) in contacts.iter().enumerate() {
        groups
            .entry(key(c))
            .or_insert_with(|| {
                order.push(key(c));
                Vec::new()
            })
            .push(i);
    }
    let mut out = Vec::with_capacity(contacts.len());
    let mut scratch = MergeScratch::default();
    for k in &order {
        let members = &groups[k];
        let cands: Vec<Candidate> = members
            .iter()
            .map(|&i| {
                let c = &contacts[i];
                let r = radius_of(c.body_i).min(c.body_j.map_or(f64::INFINITY, &radius_of));
                Candidate {
                    overlap: c.overlap_m.max(1e-300),
                    normal: c.normal,
                    point: c.point_m,
                    radius: r,
                }
            })
            .collect();
        let mut winner = vec![0; cands.len()];
        resolve(&cands, &mut winner, &mut scratch);
        for w in 0..cands.len() {
            if winner[w] != w {
                continue;
            }
            let (mut f, mut fsum, mut point, mut overlap) =
                (Vec3::zeros(), 0.0, Vec3::zeros(), 0.0f64);
            for (m, &win) in winner.iter().enumerate() {
                if win != w {
                    continue;
                }
                let c = &contacts[members[m]];
                let fm = c.normal * c.fn_n + c.ft_n;
                f += fm;
                fsum += fm.norm();
                point += c.point_m * fm.norm().max(1e-300);
                overlap = overlap.max(c.overlap_m);
            }
            let base = contacts[members[w]];
            let n = base.normal;
            let fn_n = f.dot(&n);
            out.push(ContactRecord {
                point_m: point / fsum.max(1e-300 * cands.len() as f64),
                fn_n,
                ft_n: f - n * fn_n,
                overlap_m: overlap,
                ..base
            });
        }
    }
    out
}
