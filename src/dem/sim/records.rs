//! The contact records of the current state: one per physical contact ([`super::merge`]), with
//! its elastic (spring) force. The dashpots are left out: at rest they carry next to nothing,
//! and the analysis and the strength check want the forces that balance the load; a record
//! taken while bodies still move reports what the springs hold, not the transient.

use super::pairs::{GroupScratch, PairOut, eval_pairs};
use super::{Kin, Sim};
use crate::dem::walls::{WallScratch, body_wall_contacts};
use crate::dem::{ContactRecord, Vec3};

impl Sim {
    /// Every physical contact at the current state (pairs and walls) with its spring force,
    /// evaluated without advancing the springs.
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let mut out = Vec::new();
        // At rest: no relative velocity, so the dashpots vanish and the tangential spring
        // is only rotated into the tangent plane (its Coulomb cap still applies).
        let still: Vec<Kin> = self
            .kin
            .iter()
            .map(|k| Kin {
                v: Vec3::zeros(),
                w: Vec3::zeros(),
                // Every pair is evaluated, sleeping or not.
                asleep: false,
                ..*k
            })
            .collect();
        let fric = self.features.pair_tangential_history;
        let mut hist = if fric {
            self.nl.history.clone()
        } else {
            Vec::new()
        };
        let mut outs = vec![PairOut::default(); self.nl.pairs.len()];
        let mut found = Vec::new();
        let mut scratch = GroupScratch::default();
        let mut on = |p: super::pairs::PhysicalContact| found.push((p.pair, p.geometry));
        if fric {
            let _frozen = eval_pairs::<true, true, false>(
                &self.nl.pairs,
                &mut outs,
                &mut hist,
                &mut [],
                &mut [],
                &mut [],
                &self.caps,
                &self.cap_half_m,
                &still,
                &self.coef,
                0.0,
                &mut scratch,
                false,
                false,
                &mut on,
            );
        } else {
            let _frozen = eval_pairs::<false, true, false>(
                &self.nl.pairs,
                &mut outs,
                &mut hist,
                &mut [],
                &mut [],
                &mut [],
                &self.caps,
                &self.cap_half_m,
                &still,
                &self.coef,
                0.0,
                &mut scratch,
                false,
                false,
                &mut on,
            );
        }
        for (p, c) in found {
            let (i, j) = self.nl.pairs[p];
            let (ci, cj) = (&self.caps[i as usize], &self.caps[j as usize]);
            let f = outs[p].f;
            let fnorm = f.dot(&c.normal);
            out.push(ContactRecord {
                body_i: ci.body,
                body_j: Some(cj.body),
                wall: None,
                point_m: c.point,
                normal: c.normal,
                fn_n: fnorm,
                ft_n: f - c.normal * fnorm,
                overlap_m: ci.radius + cj.radius - c.distance,
            });
        }
        let nw = self.walls.len();
        let k = self.k_slots;
        let wall_fric = self.features.wall_tangential_history;
        let mut wall_hist = if wall_fric {
            self.wall_hist.clone()
        } else {
            Vec::new()
        };
        let mut ws = WallScratch::default();
        for (b, kb) in still.iter().enumerate() {
            let nc = self.templates[self.bodies[b].template as usize]
                .capsules
                .len();
            let caps = &self.caps[b * k..b * k + nc];
            let hist: &mut [Vec3] = if wall_fric {
                &mut wall_hist[b * k * nw * 2..(b + 1) * k * nw * 2]
            } else {
                &mut []
            };
            for (w, wall) in self.walls.iter().enumerate() {
                body_wall_contacts(
                    caps,
                    wall,
                    w,
                    nw,
                    hist,
                    kb,
                    &self.coef,
                    self.features.rotation,
                    0.0,
                    &mut ws,
                    |c| {
                        let n = -c.hit.into_wall;
                        let fnorm = c.force.dot(&n);
                        out.push(ContactRecord {
                            body_i: b as u32,
                            body_j: None,
                            wall: Some(w as u32),
                            point_m: c.point,
                            normal: n,
                            fn_n: fnorm,
                            ft_n: c.force - n * fnorm,
                            overlap_m: c.hit.overlap,
                        });
                    },
                );
            }
        }
        out
    }
}
