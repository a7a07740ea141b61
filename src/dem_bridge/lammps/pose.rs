//! A rigid body's pose from its atoms: the least-squares rotation and translation (Kabsch)
//! taking its template's sphere layout onto the atoms LAMMPS moved, and that rotation as a
//! quaternion.

use crate::dem::{Quat, Vec3};
use nalgebra::Matrix3;

/// Rotation taking body-frame points `p` to world points `q` (least squares), and the
/// translation: `q ≈ R p + t`.
pub fn fit_rigid(p: &[Vec3], q: &[Vec3]) -> (Matrix3<f64>, Vec3) {
    let n = p.len().max(1) as f64;
    let pc = p.iter().sum::<Vec3>() / n;
    let qc = q.iter().sum::<Vec3>() / n;
    if p.len() < 2 {
        return (Matrix3::identity(), qc - pc);
    }
    let mut h = Matrix3::zeros();
    for (a, b) in p.iter().zip(q) {
        h += (a - pc) * (b - qc).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v"));
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vec3::new(1.0, 1.0, d)) * u.transpose();
    (r, qc - r * pc)
}

/// The unit quaternion of a rotation matrix (Shepperd's method).
pub fn quat_from_matrix(m: &Matrix3<f64>) -> Quat {
    let tr = m.trace();
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        Quat {
            w: 0.25 * s,
            x: (m[(2, 1)] - m[(1, 2)]) / s,
            y: (m[(0, 2)] - m[(2, 0)]) / s,
            z: (m[(1, 0)] - m[(0, 1)]) / s,
        }
    } else if m[(0, 0)] > m[(1, 1)] && m[(0, 0)] > m[(2, 2)] {
        let s = (1.0 + m[(0, 0)] - m[(1, 1)] - m[(2, 2)]).sqrt() * 2.0;
        Quat {
            w: (m[(2, 1)] - m[(1, 2)]) / s,
            x: 0.25 * s,
            y: (m[(0, 1)] + m[(1, 0)]) / s,
            z: (m[(0, 2)] + m[(2, 0)]) / s,
        }
    } else if m[(1, 1)] > m[(2, 2)] {
        let s = (1.0 + m[(1, 1)] - m[(0, 0)] - m[(2, 2)]).sqrt() * 2.0;
        Quat {
            w: (m[(0, 2)] - m[(2, 0)]) / s,
            x: (m[(0, 1)] + m[(1, 0)]) / s,
            y: 0.25 * s,
            z: (m[(1, 2)] + m[(2, 1)]) / s,
        }
    } else {
        let s = (1.0 + m[(2, 2)] - m[(0, 0)] - m[(1, 1)]).sqrt() * 2.0;
        Quat {
            w: (m[(1, 0)] - m[(0, 1)]) / s,
            x: (m[(0, 2)] + m[(2, 0)]) / s,
            y: (m[(1, 2)] + m[(2, 1)]) / s,
            z: 0.25 * s,
        }
    };
    q.normalized()
}
