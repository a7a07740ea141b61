//! One particle under its contact loads: the peak tensile stress, where it is, and the Weibull
//! failure probability, by the `fast` (frame + splitting) or the `paper` (FE) model.
//!
//! `fast`: the frame model of the capsule skeleton ([`super::frame`]) gives the beam stresses of
//! the arms; for compact bodies, where arms are too short to bend, the diametral-compression
//! estimate ([`super::sphere`]) gives the splitting stress. Both are computed and the one with the
//! larger risk of rupture governs (a sphere, AR 1, has no beams: splitting only). `paper`: linear
//! elasticity on a tetrahedral mesh ([`super::fe`]). Both add the Hertz check at the contacts.
//! Every stress is proportional to the loads (positively homogeneous of degree 1).

use super::fe::{self, FeOptions, Supports};
use super::hertz::{self, HertzCheck};
use super::loads::{self, ContactLoad};
use super::material::Material;
use super::weibull;
use super::{fe_field, frame, frame_field, sphere};
use crate::error::{Error, Result};
use crate::geometry::{Capsule, Resolution, Vec3};
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// Which stress model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StrengthModel {
    /// Frame of Timoshenko beams + splitting estimate (+ Hertz).
    Fast,
    /// Linear elasticity on a quadratic tetrahedral mesh (+ Hertz).
    Paper,
}

impl StrengthModel {
    pub fn name(self) -> &'static str {
        match self {
            StrengthModel::Fast => "fast",
            StrengthModel::Paper => "paper",
        }
    }
}

impl FromStr for StrengthModel {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "fast" => Ok(StrengthModel::Fast),
            "paper" => Ok(StrengthModel::Paper),
            _ => Err(Error::input(
                "strength model",
                format!("unknown '{s}'"),
                "use fast (frame of beams) or paper (FE)",
            )),
        }
    }
}

/// A particle: its capsules (mm) in the frame of its loads, its volume and centre of mass.
#[derive(Clone, Debug)]
pub struct Particle {
    pub capsules: Vec<Capsule>,
    pub volume_mm3: f64,
    pub centre_mm: Vec3,
}

impl Particle {
    /// Measures the union (volume, centre of mass) by the geometry stage's quadrature.
    pub fn measure(capsules: Vec<Capsule>, res: Resolution) -> Particle {
        let rmin = capsules
            .iter()
            .map(|c| c.radius_mm)
            .fold(f64::INFINITY, f64::min);
        let m = crate::geometry::metrics::integrate_union(&capsules, res.quadrature(rmin));
        Particle {
            volume_mm3: m.volume_mm3,
            centre_mm: Vec3::from(m.com_mm),
            capsules,
        }
    }

    /// A single capsule with coincident cap centres.
    pub fn is_sphere(&self) -> bool {
        self.capsules.len() == 1
            && self.capsules[0].axis_length_mm() <= 1e-9 * self.capsules[0].radius_mm
    }

    /// Largest distance from the centre to the surface, mm.
    pub fn bounding_radius_mm(&self) -> f64 {
        self.capsules
            .iter()
            .map(|c| {
                ((c.a() - self.centre_mm).norm()).max((c.b() - self.centre_mm).norm()) + c.radius_mm
            })
            .fold(0.0, f64::max)
    }
}

/// What one particle's strength analysis found. Stresses in MPa at the loads as given.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ParticleStrength {
    /// `frame`, `sphere`, `fe-quadratic` or `fe-linear`.
    pub model: String,
    /// What governs the failure probability: `beam` (bending, axial, torsion, shear of the
    /// frame), `splitting` (diametral compression) or `fe`.
    pub governing: String,
    pub peak_tensile_stress_mpa: f64,
    pub peak_location_mm: [f64; 3],
    /// The capsule nearest the peak and the peak's position along its axis (0 at `a`, 1 at `b`).
    pub peak_capsule: usize,
    pub peak_axis_fraction: f64,
    /// `joint` (where capsules meet: an arm root), `free end` or `along the capsule`.
    pub peak_region: String,
    /// `∫ (σ₁⁺/σ_peak)^m dV`, mm³.
    pub effective_volume_mm3: f64,
    pub risk_of_rupture: f64,
    pub failure_probability: f64,
    /// The load imbalance removed by inertia relief: force (N), moment about the centre (N·mm),
    /// and its share of the applied forces.
    pub residual_force_n: [f64; 3],
    pub residual_moment_n_mm: [f64; 3],
    pub imbalance: f64,
    /// The fast model's two estimates (MPa), where computed.
    pub beam_peak_mpa: Option<f64>,
    pub splitting_stress_mpa: f64,
    /// Largest principal value magnitude of the averaged tensor (1/V) Σ F ⊗ r, MPa: the old
    /// verdict's stress, a heterogeneity figure.
    pub averaged_stress_mpa: f64,
    pub hertz: Option<HertzCheck>,
    /// FE: the largest principal stress in the contact zones (patch-dependent), MPa; the DOFs.
    pub fe_contact_zone_peak_mpa: Option<f64>,
    pub fe_dofs: Option<usize>,
    pub fe_cell_mm: Option<f64>,
    pub contacts: usize,
    pub wall_s: f64,
}

fn arr(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Where on the particle a point is: nearest capsule, axis fraction, region.
pub fn locate(capsules: &[Capsule], p: &Vec3) -> (usize, f64, String) {
    let c = frame::nearest_capsule(capsules, p);
    let cap = &capsules[c];
    let t = frame::axis_parameter(cap, p);
    let axis = cap.a() + (cap.b() - cap.a()) * t;
    let mut joints = Vec::new();
    for i in 0..capsules.len() {
        for j in i + 1..capsules.len() {
            let (ci, cj) = (&capsules[i], &capsules[j]);
            let (s, u) = frame::closest_parameters(&ci.a(), &ci.b(), &cj.a(), &cj.b());
            let (pi, pj) = (
                ci.a() + (ci.b() - ci.a()) * s,
                cj.a() + (cj.b() - cj.a()) * u,
            );
            if (pi - pj).norm() < ci.radius_mm + cj.radius_mm {
                joints.push((pi + pj) / 2.0);
            }
        }
    }
    let r = cap.radius_mm;
    let region = if joints.iter().any(|q| (q - axis).norm() < 1.5 * r) {
        "joint"
    } else if (t <= 0.0 || t >= 1.0) || (axis - cap.a()).norm().min((axis - cap.b()).norm()) < r {
        "free end"
    } else {
        "along the capsule"
    };
    (c, t, region.to_string())
}

/// A particle's stress field for the VTK export, mm in the particle's frame, MPa.
#[derive(Clone, Debug)]
pub enum ExportField {
    /// FE: corner nodes, tetrahedra, each element's largest principal stress.
    Volume {
        nodes_mm: Vec<Vec3>,
        tets: Vec<[u32; 4]>,
        stress_mpa: Vec<f64>,
    },
    /// Frame: the union's surface with the beam field's largest principal stress at its vertices.
    Surface {
        nodes_mm: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        stress_mpa: Vec<f64>,
    },
}

/// Analyses one particle. `fe_opts` is read by the `paper` model only.
pub fn analyse(
    particle: &Particle,
    loads: &[ContactLoad],
    material: &Material,
    model: StrengthModel,
    fe_opts: &FeOptions,
) -> Result<ParticleStrength> {
    analyse_keep(particle, loads, material, model, fe_opts).map(|r| r.0)
}

/// [`analyse`], keeping the FE field (`paper` only) for an export.
pub fn analyse_keep(
    particle: &Particle,
    loads: &[ContactLoad],
    material: &Material,
    model: StrengthModel,
    fe_opts: &FeOptions,
) -> Result<(ParticleStrength, Option<ExportField>)> {
    let start = std::time::Instant::now();
    if loads.is_empty() {
        return Err(Error::input(
            "particle",
            "has no contacts: it carries no load",
            "give at least one contact load",
        ));
    }
    let caps = &particle.capsules;
    let avg = sphere::averaged_tensor(loads, &particle.centre_mm, particle.volume_mm3);
    let (lo, hi) = sphere::principal_range(&avg);
    let averaged = lo.abs().max(hi.abs());
    let split = sphere::splitting_stress_mpa(&avg);
    let imbalance = loads::imbalance(loads, &particle.centre_mm, particle.bounding_radius_mm());
    let (rf, rm) = loads::residual(loads, &particle.centre_mm);
    let hertz = hertz::check(caps, loads, material);
    let m = material.weibull_modulus;
    let mut out = ParticleStrength {
        model: String::new(),
        governing: String::new(),
        peak_tensile_stress_mpa: 0.0,
        peak_location_mm: arr(&particle.centre_mm),
        peak_capsule: 0,
        peak_axis_fraction: 0.0,
        peak_region: String::new(),
        effective_volume_mm3: 0.0,
        risk_of_rupture: 0.0,
        failure_probability: 0.0,
        residual_force_n: arr(&rf),
        residual_moment_n_mm: arr(&rm),
        imbalance,
        beam_peak_mpa: None,
        splitting_stress_mpa: split,
        averaged_stress_mpa: averaged,
        hertz,
        fe_contact_zone_peak_mpa: None,
        fe_dofs: None,
        fe_cell_mm: None,
        contacts: loads.len(),
        wall_s: 0.0,
    };
    let split_veff =
        sphere::effective_volume_ratio(m, material.poissons_ratio) * particle.volume_mm3;
    let split_risk = weibull::risk_of_rupture(material, split, split_veff);
    let mut kept = None;
    let (peak, point, veff, risk, governing) = match model {
        StrengthModel::Fast if particle.is_sphere() => {
            out.model = "sphere".into();
            (
                split,
                particle.centre_mm,
                split_veff,
                split_risk,
                "splitting",
            )
        }
        StrengthModel::Fast => {
            out.model = "frame".into();
            let fr = frame::solve(
                caps,
                loads,
                material.youngs_modulus_mpa,
                material.poissons_ratio,
            )?;
            let pk = frame_field::peak(&fr);
            let veff = frame_field::effective_volume_mm3(&fr, caps, m, pk.stress_mpa);
            let risk = weibull::risk_of_rupture(material, pk.stress_mpa, veff);
            out.beam_peak_mpa = Some(pk.stress_mpa);
            if risk >= split_risk {
                (pk.stress_mpa, pk.point_mm, veff, risk, "beam")
            } else {
                (
                    split,
                    particle.centre_mm,
                    split_veff,
                    split_risk,
                    "splitting",
                )
            }
        }
        StrengthModel::Paper => {
            let sol = fe::solve(
                caps,
                loads,
                material.youngs_modulus_mpa,
                material.poissons_ratio,
                fe_opts,
                &Supports::Free,
            )?;
            let field = fe_field::field(&sol);
            out.model = match fe_opts.order {
                fe::Order::Quadratic => "fe-quadratic",
                fe::Order::Linear => "fe-linear",
            }
            .into();
            out.fe_contact_zone_peak_mpa =
                Some(fe_field::contact_zone_peak(&field)).filter(|v| v.is_finite());
            out.fe_dofs = Some(sol.dofs);
            out.fe_cell_mm = Some(sol.mesh.cell_mm);
            let (pk, at) = fe_field::bulk_peak(&field).unwrap_or((0.0, particle.centre_mm));
            let veff = fe_field::effective_volume_mm3(&field, m, pk);
            kept = Some(ExportField::Volume {
                nodes_mm: sol.mesh.nodes_mm[..sol.mesh.corners].to_vec(),
                tets: sol
                    .mesh
                    .elements
                    .iter()
                    .map(|e| [e[0], e[1], e[2], e[3]])
                    .collect(),
                stress_mpa: field.element_max_mpa,
            });
            (
                pk,
                at,
                veff,
                weibull::risk_of_rupture(material, pk, veff),
                "fe",
            )
        }
    };
    let (c, t, region) = locate(caps, &point);
    out.governing = governing.into();
    out.peak_tensile_stress_mpa = peak;
    out.peak_location_mm = arr(&point);
    out.peak_capsule = c;
    out.peak_axis_fraction = t;
    out.peak_region = if governing == "splitting" {
        "centre (splitting)".into()
    } else {
        region
    };
    out.effective_volume_mm3 = veff;
    out.risk_of_rupture = risk;
    out.failure_probability = weibull::failure_probability(risk);
    out.wall_s = start.elapsed().as_secs_f64();
    Ok((out, kept))
}
