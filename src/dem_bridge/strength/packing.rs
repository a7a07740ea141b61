//! Every particle of a packing under its contact forces: the per-body load sets and their
//! strength analysis.
//!
//! A body's load set is the list of its contacts (point, force on the body), moved into a frame
//! centred on the body's centre of mass with the world's axes and converted to mm and N, times
//! the load scale the verdict applies. The analysis does not care how the forces were made
//! (linear scaling of a pour, a piston held at rest): it takes the list.
//!
//! `fast` analyses every body with the frame model; `paper` then re-analyses the `top_n` bodies
//! with the largest `fast` failure probability by FE, and their FE results replace the frame's.

use super::fe::FeOptions;
use super::frame;
use super::loads::ContactLoad;
use super::material::Material;
use super::particle::{
    ExportField, Particle, ParticleStrength, StrengthModel, analyse, analyse_keep,
};
use crate::dem::Packing;
use crate::dem_bridge::analysis::contact_forces;
use crate::error::Result;
use crate::geometry::{Capsule, Vec3};
use rayon::prelude::*;

/// One body as the strength models see it.
#[derive(Clone, Debug)]
pub struct BodyLoads {
    pub body: usize,
    pub particle: Particle,
    pub loads: Vec<ContactLoad>,
    /// The body's centre in the world, m (add to the particle's mm frame / 1e3).
    pub centre_m: Vec3,
}

/// Each body's particle and load set at `scale` × the packing's forces.
pub fn body_loads(packing: &Packing, scale: f64) -> Vec<BodyLoads> {
    let mut out: Vec<BodyLoads> = packing
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let c = b.position_m;
            let capsules = b
                .capsules
                .iter()
                .map(|k| Capsule::new((k.a_m - c) * 1e3, (k.b_m - c) * 1e3, k.radius_m * 1e3))
                .collect();
            BodyLoads {
                body: i,
                particle: Particle {
                    capsules,
                    volume_mm3: b.volume_m3 * 1e9,
                    centre_mm: Vec3::zeros(),
                },
                loads: Vec::new(),
                centre_m: c,
            }
        })
        .collect();
    let n = out.len();
    for (k, f) in contact_forces(packing).iter().enumerate() {
        let p = Vec3::from(f.point_m);
        let force = Vec3::from(f.force_on_i_n) * scale;
        let wall = packing.contacts[k].wall.is_some();
        let mut push = |body: usize, force: Vec3| {
            if body < n {
                let local = (p - out[body].centre_m) * 1e3;
                out[body].loads.push(ContactLoad {
                    point_mm: [local.x, local.y, local.z],
                    force_n: [force.x, force.y, force.z],
                    wall,
                });
            }
        };
        push(f.body_i, force);
        if let Some(j) = f.body_j {
            push(j, -force);
        }
    }
    out
}

/// A body's result: the `fast` analysis, and the `paper` one where it was run.
#[derive(Clone, Debug)]
pub struct BodyStrength {
    pub body: usize,
    pub fast: ParticleStrength,
    pub paper: Option<ParticleStrength>,
}

impl BodyStrength {
    /// The result the verdict uses: FE where it was run.
    pub fn best(&self) -> &ParticleStrength {
        self.paper.as_ref().unwrap_or(&self.fast)
    }
}

/// The strength of a packing's bodies.
#[derive(Clone, Debug)]
pub struct PackingStrength {
    /// Indexed by body; `None` for bodies without contacts (no load, no stress).
    pub bodies: Vec<Option<BodyStrength>>,
    pub model: StrengthModel,
    pub fe_top_n: usize,
    /// Wall time of the fast pass over all bodies and of the FE pass, s.
    pub fast_wall_s: f64,
    pub paper_wall_s: f64,
    /// FE fields of the bodies the paper pass analysed (for the export).
    pub fields: Vec<(usize, ExportField)>,
}

/// Analyses the bodies of `loads` (those with contacts), `fast` for all, then `paper` for the
/// `top_n` with the largest fast risk of rupture when `model` is `Paper`.
pub fn analyse_bodies(
    loads: &[BodyLoads],
    material: &Material,
    model: StrengthModel,
    top_n: usize,
    fe_opts: &FeOptions,
) -> Result<PackingStrength> {
    let start = std::time::Instant::now();
    let fast: Vec<Result<Option<ParticleStrength>>> = loads
        .par_iter()
        .map(|b| {
            if b.loads.is_empty() {
                return Ok(None);
            }
            analyse(
                &b.particle,
                &b.loads,
                material,
                StrengthModel::Fast,
                fe_opts,
            )
            .map(Some)
        })
        .collect();
    let mut bodies: Vec<Option<BodyStrength>> = Vec::with_capacity(loads.len());
    for (b, r) in loads.iter().zip(fast) {
        bodies.push(r?.map(|fast| BodyStrength {
            body: b.body,
            fast,
            paper: None,
        }));
    }
    let fast_wall_s = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let mut fields = Vec::new();
    if model == StrengthModel::Paper {
        let mut order: Vec<usize> = (0..bodies.len()).filter(|&i| bodies[i].is_some()).collect();
        order.sort_by(|&a, &b| {
            let r = |i: usize| bodies[i].as_ref().map_or(0.0, |s| s.fast.risk_of_rupture);
            r(b).total_cmp(&r(a)).then(a.cmp(&b))
        });
        order.truncate(top_n);
        // One FE at a time: each holds a factorisation of ~10⁵ DOFs.
        for i in order {
            let b = &loads[i];
            let (r, field) = analyse_keep(
                &b.particle,
                &b.loads,
                material,
                StrengthModel::Paper,
                fe_opts,
            )?;
            if let Some(s) = bodies[i].as_mut() {
                s.paper = Some(r);
            }
            if let Some(f) = field {
                fields.push((i, f));
            }
        }
    }
    let paper_wall_s = start.elapsed().as_secs_f64();
    Ok(PackingStrength {
        bodies,
        model,
        fe_top_n: top_n,
        fast_wall_s,
        paper_wall_s,
        fields,
    })
}

/// The frame model's field of one body for the export: the union's surface mesh (mm, body
/// frame) with the beam field at its vertices (a sphere: its splitting estimate everywhere).
pub fn frame_export_field(
    b: &BodyLoads,
    material: &Material,
    fe_opts: &FeOptions,
) -> Result<ExportField> {
    let caps = &b.particle.capsules;
    let rmin = caps
        .iter()
        .map(|c| c.radius_mm)
        .fold(f64::INFINITY, f64::min);
    let mesh = crate::geometry::isosurface::mesh_union(caps, rmin / 3.0)?;
    let nodes: Vec<Vec3> = mesh.vertices.iter().map(|v| Vec3::from(*v)).collect();
    let stress: Vec<f64> = if b.particle.is_sphere() || b.loads.is_empty() {
        let s = analyse(
            &b.particle,
            &b.loads,
            material,
            StrengthModel::Fast,
            fe_opts,
        )
        .map_or(0.0, |r| r.peak_tensile_stress_mpa);
        vec![s; nodes.len()]
    } else {
        let fr = frame::solve(
            caps,
            &b.loads,
            material.youngs_modulus_mpa,
            material.poissons_ratio,
        )?;
        nodes
            .iter()
            .map(|p| super::frame_field::stress_at(&fr, caps, p))
            .collect()
    };
    Ok(ExportField::Surface {
        nodes_mm: nodes,
        triangles: mesh.triangles,
        stress_mpa: stress,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem_bridge::strength::fe::DEFAULT_FE;
    use crate::dem_bridge::strength::weibull;

    #[test]
    fn a_body_without_contacts_has_no_stress_and_counts_as_unbroken() {
        // Stated fallback (issue 12 "bad input"): no contacts, no load, no result; the verdict
        // counts it in the denominator with zero risk.
        let caps = vec![Capsule::new(Vec3::zeros(), Vec3::new(10.0, 0.0, 0.0), 1.0)];
        let particle = Particle {
            capsules: caps,
            volume_mm3: 35.6,
            centre_mm: Vec3::new(5.0, 0.0, 0.0),
        };
        let bend = |p: [f64; 3], f: f64| ContactLoad {
            point_mm: p,
            force_n: [0.0, 0.0, f],
            wall: false,
        };
        let loaded = BodyLoads {
            body: 0,
            particle: particle.clone(),
            loads: vec![
                bend([1.0, 0.0, -1.0], 5.0),
                bend([9.0, 0.0, -1.0], 5.0),
                bend([5.0, 0.0, 1.0], -10.0),
            ],
            centre_m: Vec3::zeros(),
        };
        let free = BodyLoads {
            body: 1,
            particle,
            loads: vec![],
            centre_m: Vec3::zeros(),
        };
        let material = crate::dem_bridge::strength::study_strength()
            .material(false)
            .unwrap();
        let s = analyse_bodies(
            &[loaded, free],
            &material,
            StrengthModel::Fast,
            0,
            &DEFAULT_FE,
        )
        .unwrap();
        let r = s.bodies[0].as_ref().unwrap().fast.risk_of_rupture;
        assert!(r > 0.0 && s.bodies[1].is_none());
        let risks = [r, 0.0];
        let half = weibull::failure_probability(r) / 2.0;
        assert!(
            (weibull::broken_fraction(&risks, material.weibull_modulus, 1.0) - half).abs() < 1e-15
        );
    }
}
