//! The trilinear brick element of linear elasticity with an eigenstrain (the inherent-strain
//! method: a strain the material takes up by itself, here its sintering shrinkage).
//!
//! Node `a` of a brick `hx × hy × hz` sits at `(ξ_a, η_a, ζ_a) ∈ {−1, 1}³`, numbered x fastest
//! ([`CORNERS`]); degrees of freedom `3a + {0, 1, 2}` (x, y, z). Isotropic material of unit
//! Young's modulus (the scale cancels: only stiffness ratios between elements matter) and
//! Poisson's ratio ν. Integration: 2 × 2 × 2 Gauss points (exact for the brick's stiffness).

use nalgebra::{SMatrix, SVector};

/// Corner signs of the 8 nodes, x fastest, then y, then z.
pub const CORNERS: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [-1.0, 1.0, 1.0],
    [1.0, 1.0, 1.0],
];

/// Element stiffness, 24 × 24.
pub type Stiffness = SMatrix<f64, 24, 24>;
/// Nodal forces of unit eigenstrains: column 0 for `ε* = (1, 1, 0)` (the layer plane), column 1
/// for `ε* = (0, 0, 1)` (the build axis), no shear.
pub type EigenLoad = SMatrix<f64, 24, 2>;

/// Stiffness and unit eigenstrain loads of one brick size.
#[derive(Clone, Debug)]
pub struct Brick {
    pub k: Stiffness,
    pub load: EigenLoad,
}

/// Isotropic elasticity matrix (Voigt: xx, yy, zz, yz, xz, xy; engineering shears), E = 1.
fn elasticity(nu: f64) -> SMatrix<f64, 6, 6> {
    let lambda = nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mu = 1.0 / (2.0 * (1.0 + nu));
    let mut d = SMatrix::<f64, 6, 6>::zeros();
    for i in 0..3 {
        for j in 0..3 {
            d[(i, j)] = lambda;
        }
        d[(i, i)] += 2.0 * mu;
        d[(i + 3, i + 3)] = mu;
    }
    d
}

impl Brick {
    /// The brick `h = [hx, hy, hz]` (mm) of Poisson's ratio `nu` (−1 < ν < ½).
    pub fn new(h: [f64; 3], nu: f64) -> Brick {
        let d = elasticity(nu);
        let g = 1.0 / 3f64.sqrt();
        let det_j = h[0] * h[1] * h[2] / 8.0;
        let mut k = Stiffness::zeros();
        let mut load = EigenLoad::zeros();
        let unit_ld = SVector::<f64, 6>::from_column_slice(&[1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let unit_pd = SVector::<f64, 6>::from_column_slice(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        for gp in CORNERS {
            let (xi, eta, zeta) = (gp[0] * g, gp[1] * g, gp[2] * g);
            let mut b = SMatrix::<f64, 6, 24>::zeros();
            for (a, c) in CORNERS.iter().enumerate() {
                // ∂N_a/∂x = (∂N_a/∂ξ)·(2/hx), N_a = (1 + ξ_a ξ)(1 + η_a η)(1 + ζ_a ζ)/8
                let dx = c[0] * (1.0 + c[1] * eta) * (1.0 + c[2] * zeta) / 8.0 * 2.0 / h[0];
                let dy = c[1] * (1.0 + c[0] * xi) * (1.0 + c[2] * zeta) / 8.0 * 2.0 / h[1];
                let dz = c[2] * (1.0 + c[0] * xi) * (1.0 + c[1] * eta) / 8.0 * 2.0 / h[2];
                let col = 3 * a;
                b[(0, col)] = dx;
                b[(1, col + 1)] = dy;
                b[(2, col + 2)] = dz;
                b[(3, col + 1)] = dz;
                b[(3, col + 2)] = dy;
                b[(4, col)] = dz;
                b[(4, col + 2)] = dx;
                b[(5, col)] = dy;
                b[(5, col + 1)] = dx;
            }
            let bt_d = b.transpose() * d;
            k += &bt_d * b * det_j;
            let l = &bt_d * det_j;
            load.set_column(0, &(load.column(0) + &l * unit_ld));
            load.set_column(1, &(load.column(1) + &l * unit_pd));
        }
        Brick { k, load }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A uniform eigenstrain is taken up by the free brick without stress: the nodal field
    /// `u = ε*·x` solves `K u = f`, and a rigid motion costs nothing.
    #[test]
    fn free_brick_takes_a_uniform_eigenstrain_stress_free() {
        let h = [1.0, 0.7, 0.5];
        let br = Brick::new(h, 0.25);
        for (col, e) in [(0usize, [1.0, 1.0, 0.0]), (1, [0.0, 0.0, 1.0])] {
            let mut u = SVector::<f64, 24>::zeros();
            for (a, c) in CORNERS.iter().enumerate() {
                for k in 0..3 {
                    u[3 * a + k] = e[k] * 0.5 * h[k] * c[k];
                }
            }
            let r = br.k * u - br.load.column(col);
            assert!(r.norm() < 1e-12 * br.k.norm(), "{}", r.norm());
        }
        let mut rigid = SVector::<f64, 24>::zeros();
        for (a, c) in CORNERS.iter().enumerate() {
            // rotation about z: (−y, x, 0)
            rigid[3 * a] = -0.5 * h[1] * c[1];
            rigid[3 * a + 1] = 0.5 * h[0] * c[0];
        }
        assert!((br.k * rigid).norm() < 1e-12 * br.k.norm());
        // Symmetric, positive semi-definite with 6 rigid modes.
        assert!((br.k - br.k.transpose()).norm() < 1e-12 * br.k.norm());
        let ev = br.k.symmetric_eigenvalues();
        let zero = ev.iter().filter(|v| v.abs() < 1e-10 * br.k.norm()).count();
        assert_eq!(zero, 6);
        assert!(ev.iter().all(|v| *v > -1e-10 * br.k.norm()));
    }
}
