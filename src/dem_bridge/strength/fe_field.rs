//! The stress field of a solved FE particle: a recovered (nodally averaged) stress field, its
//! peak tensile stress and its Weibull effective volume.
//!
//! Recovery: the elements cut from the grid and snapped to the surface include some of poor
//! shape, whose own stresses scatter; the largest principal stress of single elements (and, with
//! m ≈ 10, the Weibull integral, which weighs the largest values most) would follow that scatter
//! (measured: up to +40 % in three-point bending at the finest cell). The field is therefore
//! recovered by averaging, at every mesh vertex, the stress tensors of the elements that share
//! it, evaluated there and weighted by element volume (nodal averaging, Zienkiewicz & Zhu, Int.
//! J. Numer. Meth. Eng. 24 (1987) 337), and interpolated linearly inside each element. The peak
//! is the largest principal stress at the vertices (surface vertices carry the surface value),
//! the effective volume is integrated at the Gauss points of the recovered field.
//!
//! Contact zones — within [`super::fe::FeOptions::contact_zone_dp`] capsule diameters (at least
//! two patch radii) of a contact — are reported apart: there the field is that of
//! the patch chosen to spread the force (the mesh cannot resolve a Hertz contact tens of µm
//! wide), and contact damage is judged by the Hertz check.

use super::fe::{FeSolution, Order, gauss4, lame};
use crate::geometry::Vec3;
use nalgebra::Matrix3;

/// Largest eigenvalue of a symmetric 3×3 matrix (trigonometric closed form; Smith, Comm. ACM 4
/// (1961) 168).
pub fn max_eigenvalue(s: &Matrix3<f64>) -> f64 {
    let p1 = s[(0, 1)].powi(2) + s[(0, 2)].powi(2) + s[(1, 2)].powi(2);
    let q = s.trace() / 3.0;
    if p1 <= 1e-30 * (q * q).max(1e-300) {
        return s[(0, 0)].max(s[(1, 1)]).max(s[(2, 2)]);
    }
    let p2 = (s[(0, 0)] - q).powi(2) + (s[(1, 1)] - q).powi(2) + (s[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let b = (s - Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    q + 2.0 * p * (r.acos() / 3.0).cos()
}

/// One sample of the field.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub point_mm: Vec3,
    /// Gauss weight × element volume, mm³ (0 for corner samples).
    pub volume_mm3: f64,
    pub max_principal_mpa: f64,
    pub element: u32,
    pub contact_zone: bool,
}

/// The sampled field.
#[derive(Clone, Debug)]
pub struct FeField {
    pub gauss: Vec<Sample>,
    pub corners: Vec<Sample>,
    /// Largest principal stress of each element (max over its Gauss points and corners), MPa.
    pub element_max_mpa: Vec<f64>,
}

/// Stress tensor of element `e` at barycentric `l`.
pub fn stress_at(sol: &FeSolution, e: usize, l: &[f64; 4], gl: &[Vec3; 4]) -> Matrix3<f64> {
    let mesh = &sol.mesh;
    let g = mesh.gradients(l, gl);
    let mut grad_u = Matrix3::<f64>::zeros();
    for (a, ga) in g.iter().enumerate() {
        grad_u += sol.displacement_mm[mesh.elements[e][a] as usize] * ga.transpose();
    }
    let eps = (grad_u + grad_u.transpose()) * 0.5;
    let (lambda, mu) = lame(sol.youngs_mpa, sol.poisson);
    Matrix3::identity() * (lambda * eps.trace()) + eps * (2.0 * mu)
}

/// Samples the recovered field of a solution.
pub fn field(sol: &FeSolution) -> FeField {
    let mesh = &sol.mesh;
    let in_zone = |p: &Vec3| {
        sol.patches
            .iter()
            .any(|(c, _)| (p - c).norm() < sol.contact_zone_mm)
    };
    let nv = mesh.corners;
    let mut sum = vec![Matrix3::<f64>::zeros(); nv];
    let mut weight = vec![0.0f64; nv];
    let mut geo = Vec::with_capacity(mesh.elements.len());
    for e in 0..mesh.elements.len() {
        let (gl, v) = mesh.geometry(e);
        for k in 0..4 {
            let mut l = [0.0; 4];
            l[k] = 1.0;
            let vert = mesh.elements[e][k] as usize;
            sum[vert] += stress_at(sol, e, &l, &gl) * v;
            weight[vert] += v;
        }
        geo.push(v);
    }
    let nodal: Vec<Matrix3<f64>> = sum
        .iter()
        .zip(&weight)
        .map(|(s, w)| s / w.max(1e-300))
        .collect();
    let quad: Vec<[f64; 4]> = match mesh.order {
        Order::Linear => vec![[0.25; 4]],
        Order::Quadratic => gauss4().to_vec(),
    };
    let w = 1.0 / quad.len() as f64;
    let mut out = FeField {
        gauss: Vec::with_capacity(mesh.elements.len() * quad.len()),
        corners: Vec::with_capacity(nv),
        element_max_mpa: Vec::with_capacity(mesh.elements.len()),
    };
    let vertex_max: Vec<f64> = nodal.iter().map(max_eigenvalue).collect();
    for (k, s) in vertex_max.iter().enumerate() {
        out.corners.push(Sample {
            point_mm: mesh.nodes_mm[k],
            volume_mm3: 0.0,
            max_principal_mpa: *s,
            element: u32::MAX,
            contact_zone: in_zone(&mesh.nodes_mm[k]),
        });
    }
    for (e, v) in geo.iter().enumerate() {
        let el = &mesh.elements[e];
        let mut emax = (0..4)
            .map(|k| vertex_max[el[k] as usize])
            .fold(f64::NEG_INFINITY, f64::max);
        for l in &quad {
            let p = mesh.point(e, l);
            let t: Matrix3<f64> = (0..4).map(|k| nodal[el[k] as usize] * l[k]).sum();
            let s = max_eigenvalue(&t);
            emax = emax.max(s);
            out.gauss.push(Sample {
                point_mm: p,
                volume_mm3: w * v,
                max_principal_mpa: s,
                element: e as u32,
                contact_zone: in_zone(&p),
            });
        }
        out.element_max_mpa.push(emax);
    }
    out
}

/// The bulk peak (outside contact zones): (stress, point); `None` when every sample is in a zone.
pub fn bulk_peak(f: &FeField) -> Option<(f64, Vec3)> {
    f.corners
        .iter()
        .chain(&f.gauss)
        .filter(|s| !s.contact_zone)
        .max_by(|a, b| a.max_principal_mpa.total_cmp(&b.max_principal_mpa))
        .map(|s| (s.max_principal_mpa, s.point_mm))
}

/// The largest principal stress inside the contact zones, MPa.
pub fn contact_zone_peak(f: &FeField) -> f64 {
    f.corners
        .iter()
        .chain(&f.gauss)
        .filter(|s| s.contact_zone)
        .map(|s| s.max_principal_mpa)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// `∫ (σ₁⁺/peak)^m dV` over the Gauss points outside the contact zones, mm³.
pub fn effective_volume_mm3(f: &FeField, m: f64, peak_mpa: f64) -> f64 {
    if !(peak_mpa > 0.0) {
        return 0.0;
    }
    f.gauss
        .iter()
        .filter(|s| !s.contact_zone && s.max_principal_mpa > 0.0)
        .map(|s| (s.max_principal_mpa / peak_mpa).powf(m) * s.volume_mm3)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_eigenvalue_matches_nalgebra() {
        let s = Matrix3::new(3.0, 1.0, -2.0, 1.0, -4.0, 0.5, -2.0, 0.5, 1.0);
        let want = s.symmetric_eigen().eigenvalues.max();
        assert!((max_eigenvalue(&s) - want).abs() < 1e-12);
        let d = Matrix3::from_diagonal(&Vec3::new(-1.0, 5.0, 2.0));
        assert_eq!(max_eigenvalue(&d), 5.0);
    }
}
