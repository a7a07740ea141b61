//! A Timoshenko beam of circular section: element stiffness and the stress field of a section.
//!
//! Units: mm, N, MPa (N/mm²). Local axes: `x` along the element from its first node, `y`, `z`
//! any right-handed perpendicular pair (the section is round).
//!
//! Stiffness: the 12×12 two-node element with shear deformation (Przemieniecki, *Theory of
//! Matrix Structural Analysis*, 1968, §5.6), exact for end loads; shear coefficient of a solid
//! circle `κ = 6(1+ν)/(7+6ν)` (Cowper, J. Appl. Mech. 33 (1966) 335).
//!
//! Section stresses under the resultants `N, V_y, V_z, T, M_y, M_z` (those the part beyond the
//! section exerts on the part before it): axial `σ = N/A + (M_y z − M_z y)/I`; torsion
//! `τ = T ρ/J`; transverse shear by Saint-Venant's exact solution for the circular cantilever
//! (Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed., §124):
//! `τ_xz = (3+2ν)/(8(1+ν)) · V_z/I · (r² − z² − (1−2ν)/(3+2ν) y²)`,
//! `τ_xy = −(1+2ν)/(4(1+ν)) · V_z/I · y z` (and the same turned for `V_y`). The largest principal
//! stress of that state is `σ/2 + sqrt(σ²/4 + τ_xy² + τ_xz²)`.

use crate::geometry::Vec3;
use nalgebra::{Matrix3, SMatrix, SVector};

pub type Mat12 = SMatrix<f64, 12, 12>;
pub type Vec12 = SVector<f64, 12>;

/// A circular section of diameter `2 r` in an isotropic material.
#[derive(Clone, Copy, Debug)]
pub struct Section {
    pub radius_mm: f64,
    pub youngs_mpa: f64,
    pub poisson: f64,
}

impl Section {
    pub fn area_mm2(&self) -> f64 {
        std::f64::consts::PI * self.radius_mm.powi(2)
    }
    /// Second moment of area about a diameter, mm⁴.
    pub fn inertia_mm4(&self) -> f64 {
        std::f64::consts::PI * self.radius_mm.powi(4) / 4.0
    }
    /// Polar moment, mm⁴.
    pub fn polar_mm4(&self) -> f64 {
        2.0 * self.inertia_mm4()
    }
    pub fn shear_modulus_mpa(&self) -> f64 {
        self.youngs_mpa / (2.0 * (1.0 + self.poisson))
    }
    /// Cowper's shear coefficient of a solid circle.
    pub fn shear_coefficient(&self) -> f64 {
        6.0 * (1.0 + self.poisson) / (7.0 + 6.0 * self.poisson)
    }

    /// Section resultants `[N, Vy, Vz, T, My, Mz]` (N, N·mm) → stress at `(y, z)` on the section:
    /// `(σ_xx, τ_xy, τ_xz)`, MPa.
    pub fn stress_at(&self, s: &[f64; 6], y: f64, z: f64) -> (f64, f64, f64) {
        let (a, i, j) = (self.area_mm2(), self.inertia_mm4(), self.polar_mm4());
        let (r, nu) = (self.radius_mm, self.poisson);
        let [n, vy, vz, t, my, mz] = *s;
        let sigma = n / a + (my * z - mz * y) / i;
        let c1 = (3.0 + 2.0 * nu) / (8.0 * (1.0 + nu));
        let c2 = (1.0 - 2.0 * nu) / (3.0 + 2.0 * nu);
        let c3 = (1.0 + 2.0 * nu) / (4.0 * (1.0 + nu));
        let txy = -t * z / j + c1 * vy / i * (r * r - y * y - c2 * z * z) - c3 * vz / i * y * z;
        let txz = t * y / j + c1 * vz / i * (r * r - z * z - c2 * y * y) - c3 * vy / i * y * z;
        (sigma, txy, txz)
    }

    /// Largest principal stress at `(y, z)`, MPa.
    pub fn max_principal_at(&self, s: &[f64; 6], y: f64, z: f64) -> f64 {
        let (sg, txy, txz) = self.stress_at(s, y, z);
        0.5 * sg + (0.25 * sg * sg + txy * txy + txz * txz).sqrt()
    }
}

/// Local axes of an element from `a` to `b`: rows `x, y, z` of the rotation global → local.
pub fn local_axes(a: &Vec3, b: &Vec3) -> Matrix3<f64> {
    let x = (b - a).normalize();
    let helper = if x.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let y = x.cross(&helper).normalize();
    let z = x.cross(&y);
    Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()])
}

/// Local stiffness of an element of length `l` (DOFs `u v w θx θy θz` at each end).
pub fn local_stiffness(sec: &Section, l: f64) -> Mat12 {
    let (e, g) = (sec.youngs_mpa, sec.shear_modulus_mpa());
    let (a, i, j) = (sec.area_mm2(), sec.inertia_mm4(), sec.polar_mm4());
    let phi = 12.0 * e * i / (sec.shear_coefficient() * g * a * l * l);
    let mut k = Mat12::zeros();
    let ea = e * a / l;
    k[(0, 0)] = ea;
    k[(6, 6)] = ea;
    k[(0, 6)] = -ea;
    k[(6, 0)] = -ea;
    let gj = g * j / l;
    k[(3, 3)] = gj;
    k[(9, 9)] = gj;
    k[(3, 9)] = -gj;
    k[(9, 3)] = -gj;
    let c = e * i / ((1.0 + phi) * l * l * l);
    // Bending in x–y (v, θz) and in x–z (w, θy); θy = −dw/dx flips the coupling signs.
    for (v, th, sign) in [(1usize, 5usize, 1.0), (2, 4, -1.0)] {
        let d = [v, th, v + 6, th + 6];
        let m = [
            [12.0, 6.0 * l * sign, -12.0, 6.0 * l * sign],
            [
                6.0 * l * sign,
                (4.0 + phi) * l * l,
                -6.0 * l * sign,
                (2.0 - phi) * l * l,
            ],
            [-12.0, -6.0 * l * sign, 12.0, -6.0 * l * sign],
            [
                6.0 * l * sign,
                (2.0 - phi) * l * l,
                -6.0 * l * sign,
                (4.0 + phi) * l * l,
            ],
        ];
        for r in 0..4 {
            for s in 0..4 {
                k[(d[r], d[s])] = c * m[r][s];
            }
        }
    }
    k
}

/// The 12×12 transformation global → local for local axes `rot`.
pub fn transformation(rot: &Matrix3<f64>) -> Mat12 {
    let mut t = Mat12::zeros();
    for b in 0..4 {
        t.fixed_view_mut::<3, 3>(3 * b, 3 * b).copy_from(rot);
    }
    t
}

/// Section resultants at both ends of an element from its local end forces `f` (forces the nodes
/// exert on the element): at the first end the resultant is `−f₁`, at the second `f₂`; in between
/// `N, V, T` are constant and `M` is linear (no load along the element).
pub fn end_resultants(f: &Vec12) -> ([f64; 6], [f64; 6]) {
    let mut s0 = [0.0; 6];
    let mut s1 = [0.0; 6];
    for k in 0..6 {
        s0[k] = -f[k];
        s1[k] = f[k + 6];
    }
    (s0, s1)
}

/// Resultants at fraction `x ∈ [0, 1]` along the element.
pub fn resultants_at(s0: &[f64; 6], s1: &[f64; 6], x: f64) -> [f64; 6] {
    let mut s = [0.0; 6];
    for k in 0..6 {
        s[k] = s0[k] + (s1[k] - s0[k]) * x;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section() -> Section {
        Section {
            radius_mm: 2.0,
            youngs_mpa: 380e3,
            poisson: 0.23,
        }
    }

    #[test]
    fn a_cantilever_element_deflects_by_bending_plus_shear() {
        // Clamp node 1, tip force P along local y: v = P L³/(3EI) + P L/(κ G A) (Timoshenko).
        let (sec, l, p) = (section(), 10.0, 7.0);
        let k = local_stiffness(&sec, l);
        let kk = k.fixed_view::<6, 6>(6, 6).into_owned();
        let mut f = SVector::<f64, 6>::zeros();
        f[1] = p;
        let u = kk.lu().solve(&f).unwrap();
        let want = p * l.powi(3) / (3.0 * sec.youngs_mpa * sec.inertia_mm4())
            + p * l / (sec.shear_coefficient() * sec.shear_modulus_mpa() * sec.area_mm2());
        assert!((u[1] / want - 1.0).abs() < 1e-12, "{} vs {want}", u[1]);
    }

    #[test]
    fn transverse_shear_integrates_to_the_shear_force_and_vanishes_at_the_extreme_fibre() {
        let sec = section();
        let s = [0.0, 0.0, 3.0, 0.0, 0.0, 0.0];
        // ∫ τ_xz dA over the circle = V_z (polar midpoint quadrature).
        let (nr, nt) = (200, 200);
        let mut total = 0.0;
        for i in 0..nr {
            let rho = (i as f64 + 0.5) / nr as f64 * sec.radius_mm;
            for j in 0..nt {
                let th = (j as f64 + 0.5) / nt as f64 * std::f64::consts::TAU;
                let (_, _, txz) = sec.stress_at(&s, rho * th.cos(), rho * th.sin());
                total +=
                    txz * rho * (sec.radius_mm / nr as f64) * (std::f64::consts::TAU / nt as f64);
            }
        }
        assert!((total / 3.0 - 1.0).abs() < 1e-3, "{total}");
        let (_, txy, txz) = sec.stress_at(&s, 0.0, sec.radius_mm);
        assert!(txy.abs() < 1e-12 && txz.abs() < 1e-12);
        // Bending: M_y = 10 N·mm gives σ = M r / I at z = r.
        let b = [0.0, 0.0, 0.0, 0.0, 10.0, 0.0];
        let (sg, _, _) = sec.stress_at(&b, 0.0, sec.radius_mm);
        assert!((sg - 10.0 * 2.0 / sec.inertia_mm4()).abs() < 1e-12);
    }
}
