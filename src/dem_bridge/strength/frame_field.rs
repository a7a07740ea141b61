//! The stress field of a solved frame: its peak tensile stress, its Weibull effective volume and
//! its value at any point of the particle (for the VTK export).
//!
//! Within an element `N, V, T` are constant and `M` is linear, so the largest principal stress
//! is largest at an element's ends on its surface; the peak is searched there (72 points round
//! each end) and at the quadrature points inside. The effective volume
//! `V_eff = ∫ (σ₁⁺/σ_peak)^m dV` is integrated over each beam with Gauss–Legendre points along
//! the axis and across the radius and evenly spaced angles; points inside an earlier capsule are
//! skipped so that the overlap of the union is counted once. The hemispherical end caps carry no
//! beam stress and are left out.

use super::beam::resultants_at;
use super::frame::{Frame, axis_parameter, nearest_capsule};
use crate::geometry::{Capsule, Vec3};

/// Gauss–Legendre nodes and weights on [0, 1].
fn gauss_legendre_01(n: usize) -> Vec<(f64, f64)> {
    // Golub–Welsch would be general; the few orders used are tabulated (Abramowitz & Stegun 25.4).
    let (x, w): (&[f64], &[f64]) = match n {
        4 => (
            &[
                -0.861_136_311_594_052_6,
                -0.339_981_043_584_856_3,
                0.339_981_043_584_856_3,
                0.861_136_311_594_052_6,
            ],
            &[
                0.347_854_845_137_453_9,
                0.652_145_154_862_546_1,
                0.652_145_154_862_546_1,
                0.347_854_845_137_453_9,
            ],
        ),
        _ => (
            &[
                -0.960_289_856_497_536_3,
                -0.796_666_477_413_626_7,
                -0.525_532_409_916_329,
                -0.183_434_642_495_649_8,
                0.183_434_642_495_649_8,
                0.525_532_409_916_329,
                0.796_666_477_413_626_7,
                0.960_289_856_497_536_3,
            ],
            &[
                0.101_228_536_290_376_3,
                0.222_381_034_453_374_5,
                0.313_706_645_877_887_3,
                0.362_683_783_378_362,
                0.362_683_783_378_362,
                0.313_706_645_877_887_3,
                0.222_381_034_453_374_5,
                0.101_228_536_290_376_3,
            ],
        ),
    };
    x.iter()
        .zip(w)
        .map(|(x, w)| (0.5 * (x + 1.0), 0.5 * w))
        .collect()
}

const RING_POINTS: usize = 72;
const ANGLES: usize = 32;

/// Where the peak is.
#[derive(Clone, Copy, Debug)]
pub struct FramePeak {
    pub stress_mpa: f64,
    pub point_mm: Vec3,
    pub capsule: usize,
    /// Position along the capsule's axis, 0 at `a`, 1 at `b`.
    pub axis_fraction: f64,
}

/// A point of an element's section: world position.
fn section_point(frame: &Frame, e: usize, x: f64, y: f64, z: f64) -> Vec3 {
    let el = &frame.elements[e];
    let (a, b) = (frame.nodes_mm[el.nodes[0]], frame.nodes_mm[el.nodes[1]]);
    let (ey, ez): (Vec3, Vec3) = (el.rot.row(1).transpose(), el.rot.row(2).transpose());
    a + (b - a) * x + ey * y + ez * z
}

/// The largest principal stress of the frame and where it is.
pub fn peak(frame: &Frame) -> FramePeak {
    let mut best = FramePeak {
        stress_mpa: f64::NEG_INFINITY,
        point_mm: frame.centre_mm,
        capsule: 0,
        axis_fraction: 0.0,
    };
    let stations: Vec<f64> = [0.0, 1.0]
        .into_iter()
        .chain(gauss_legendre_01(4).into_iter().map(|p| p.0))
        .collect();
    for (e, el) in frame.elements.iter().enumerate() {
        let Some(c) = el.capsule else { continue };
        let (s0, s1) = &frame.resultants[e];
        let r = el.section.radius_mm;
        for &x in &stations {
            let s = resultants_at(s0, s1, x);
            let mut consider = |y: f64, z: f64| {
                let v = el.section.max_principal_at(&s, y, z);
                if v > best.stress_mpa {
                    best = FramePeak {
                        stress_mpa: v,
                        point_mm: section_point(frame, e, x, y, z),
                        capsule: c,
                        axis_fraction: el.t[0] + (el.t[1] - el.t[0]) * x,
                    };
                }
            };
            for k in 0..RING_POINTS {
                let th = k as f64 / RING_POINTS as f64 * std::f64::consts::TAU;
                consider(r * th.cos(), r * th.sin());
            }
            // Shear peaks inside (torsion-free transverse shear is largest on the neutral axis).
            consider(0.0, 0.0);
            for k in 0..8 {
                let th = k as f64 / 8.0 * std::f64::consts::TAU;
                consider(0.5 * r * th.cos(), 0.5 * r * th.sin());
            }
        }
    }
    best
}

/// `∫ (σ₁⁺/peak)^m dV` over the beams, mm³ (0 for a field without tension).
pub fn effective_volume_mm3(frame: &Frame, capsules: &[Capsule], m: f64, peak_mpa: f64) -> f64 {
    if !(peak_mpa > 0.0) {
        return 0.0;
    }
    let along = gauss_legendre_01(8);
    let radial = gauss_legendre_01(8);
    let mut total = 0.0;
    for (e, el) in frame.elements.iter().enumerate() {
        let Some(c) = el.capsule else { continue };
        let (s0, s1) = &frame.resultants[e];
        let r = el.section.radius_mm;
        for &(x, wx) in &along {
            let s = resultants_at(s0, s1, x);
            for &(u, wu) in &radial {
                let rho = u * r;
                for k in 0..ANGLES {
                    let th = (k as f64 + 0.5) / ANGLES as f64 * std::f64::consts::TAU;
                    let (y, z) = (rho * th.cos(), rho * th.sin());
                    let v = el.section.max_principal_at(&s, y, z);
                    if v <= 0.0 {
                        continue;
                    }
                    let p = section_point(frame, e, x, y, z);
                    if capsules[..c].iter().any(|o| o.sdf(&p) < 0.0) {
                        continue;
                    }
                    let dv =
                        wx * el.length_mm * wu * r * rho * std::f64::consts::TAU / ANGLES as f64;
                    total += (v / peak_mpa).powf(m) * dv;
                }
            }
        }
    }
    total
}

/// The largest principal stress of the beam field at a point of the particle (mm): the section
/// through the point's projection on the nearest capsule's axis, at the point's offset (clamped
/// to the section's radius).
pub fn stress_at(frame: &Frame, capsules: &[Capsule], p: &Vec3) -> f64 {
    let c = nearest_capsule(capsules, p);
    let t = axis_parameter(&capsules[c], p);
    let Some((e, el)) = frame
        .elements
        .iter()
        .enumerate()
        .filter(|(_, el)| el.capsule == Some(c))
        .min_by(|(_, a), (_, b)| {
            let d = |el: &&super::frame::Element| {
                let (lo, hi) = (el.t[0].min(el.t[1]), el.t[0].max(el.t[1]));
                (lo - t).max(t - hi).max(0.0)
            };
            d(a).total_cmp(&d(b))
        })
    else {
        return 0.0;
    };
    let span = el.t[1] - el.t[0];
    let x = if span.abs() > 0.0 {
        ((t - el.t[0]) / span).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let axis = section_point(frame, e, x, 0.0, 0.0);
    let d = p - axis;
    let (ey, ez): (Vec3, Vec3) = (el.rot.row(1).transpose(), el.rot.row(2).transpose());
    let (mut y, mut z) = (d.dot(&ey), d.dot(&ez));
    let rho = (y * y + z * z).sqrt();
    let r = el.section.radius_mm;
    if rho > r {
        y *= r / rho;
        z *= r / rho;
    }
    let (s0, s1) = &frame.resultants[e];
    el.section.max_principal_at(&resultants_at(s0, s1, x), y, z)
}
