//! Unit quaternions for body orientations, and the free rigid-body rotation step of the
//! symplectic integrator.
//!
//! The symplectic step splits the free rotor `H = Σ L_k²/(2 I_k)` into exact rotations about the
//! principal axes, `R1(h/2) R2(h/2) R3(h) R2(h/2) R1(h/2)` (Dullweber, Leimkuhler & McLachlan,
//! J. Chem. Phys. 107 (1997) 5840): each sub-step is an exact rotation, so the world angular
//! momentum is conserved to round-off and the quaternion stays unit to round-off (it is
//! renormalised anyway).
//!
//! What nalgebra has (the quaternion product, the norm, the rotation matrix) is nalgebra's;
//! what it lacks stays here: the free-rotor splitting, the uniform random draw, the
//! derivative and axpy of the Adams–Bashforth update, and a sin/cos for the small angles of one
//! time step. [`Quat`] is the plain-data form that checkpoints and packings store.

use super::Vec3;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// A quaternion `w + x i + y j + z k`; orientations are unit quaternions mapping body → world.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quat {
    pub w: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Quat {
    pub const IDENTITY: Quat = Quat {
        w: 1.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };

    /// As nalgebra's quaternion.
    #[inline]
    pub fn na(&self) -> Quaternion<f64> {
        Quaternion::new(self.w, self.x, self.y, self.z)
    }

    #[inline]
    pub fn from_na(q: &Quaternion<f64>) -> Quat {
        Quat {
            w: q.w,
            x: q.i,
            y: q.j,
            z: q.k,
        }
    }

    #[inline]
    pub fn mul(&self, o: &Quat) -> Quat {
        Quat::from_na(&(self.na() * o.na()))
    }

    #[inline]
    pub fn norm(&self) -> f64 {
        self.na().norm()
    }

    #[inline]
    pub fn normalized(&self) -> Quat {
        Quat::from_na(&self.na().normalize())
    }

    /// Rotation matrix (body → world) of a unit quaternion.
    #[inline]
    pub fn matrix(&self) -> Matrix3<f64> {
        UnitQuaternion::new_unchecked(self.na())
            .to_rotation_matrix()
            .into_inner()
    }

    /// From an axis (unit) and an angle, rad.
    pub fn from_axis_angle(axis: &Vec3, angle: f64) -> Quat {
        let (s, c) = small_sin_cos(0.5 * angle);
        Quat {
            w: c,
            x: axis.x * s,
            y: axis.y * s,
            z: axis.z * s,
        }
    }

    /// A uniformly random orientation from three uniform numbers in [0, 1) (Shoemake 1992).
    pub fn uniform(u1: f64, u2: f64, u3: f64) -> Quat {
        let tau = std::f64::consts::TAU;
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        Quat {
            w: b * (tau * u3).cos(),
            x: a * (tau * u2).sin(),
            y: a * (tau * u2).cos(),
            z: b * (tau * u3).sin(),
        }
    }

    /// `q̇ = ½ (0, ω) ⊗ q` for a world-frame angular velocity.
    #[inline]
    pub fn derivative(&self, w_world: &Vec3) -> Quat {
        let o = Quat {
            w: 0.0,
            x: w_world.x,
            y: w_world.y,
            z: w_world.z,
        };
        let d = o.mul(self);
        Quat {
            w: 0.5 * d.w,
            x: 0.5 * d.x,
            y: 0.5 * d.y,
            z: 0.5 * d.z,
        }
    }

    #[inline]
    pub fn axpy(&self, h: f64, d: &Quat) -> Quat {
        Quat {
            w: self.w + h * d.w,
            x: self.x + h * d.x,
            y: self.y + h * d.y,
            z: self.z + h * d.z,
        }
    }
}

/// `(sin x, cos x)`; Taylor series (exact to round-off) for the small angles of one time step,
/// which is several times cheaper than libm's `sincos`.
#[inline]
pub fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < 0.05 {
        let x2 = x * x;
        let s = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
        let c = 1.0
            - x2 / 2.0
                * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (1.0 - x2 / 90.0))));
        (s, c)
    } else {
        x.sin_cos()
    }
}

/// World angular velocity from world angular momentum: `ω = R I⁻¹ Rᵀ L`.
#[inline]
pub fn omega_from_l(q: &Quat, inv_inertia: &Vec3, l_world: &Vec3) -> Vec3 {
    let r = q.matrix();
    let lb = r.tr_mul(l_world);
    r * lb.component_mul(inv_inertia)
}

/// Free rotation of orientation `q` over `h` with world angular momentum `l_world`
/// (symmetric splitting, exact sub-rotations). Returns the new unit quaternion.
#[inline]
pub fn free_rotation(q: &Quat, inv_inertia: &Vec3, l_world: &Vec3, h: f64) -> Quat {
    let mut lb = q.matrix().tr_mul(l_world);
    let mut q = *q;
    let seq: [(usize, f64); 5] = [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)];
    for (k, frac) in seq {
        let phi = h * frac * lb[k] * inv_inertia[k];
        if phi == 0.0 {
            continue;
        }
        let (s, c) = small_sin_cos(phi);
        // Body-frame L turns by −φ about axis k; the body turns by +φ about its axis k.
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let (li, lj) = (lb[i], lb[j]);
        lb[i] = c * li + s * lj;
        lb[j] = -s * li + c * lj;
        let (hs, hc) = small_sin_cos(0.5 * phi);
        let mut e = Quat {
            w: hc,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        };
        match k {
            0 => e.x = hs,
            1 => e.y = hs,
            _ => e.z = hs,
        }
        q = q.mul(&e);
    }
    q.normalized()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_angle_series_is_exact_to_round_off() {
        for x in [0.0, 1e-6, 1e-3, 0.01, 0.0499, -0.03] {
            let (s, c) = small_sin_cos(x);
            assert!(
                (s - x.sin()).abs() <= 2e-16 * x.abs().max(1e-300) + 1e-300,
                "{x}"
            );
            assert!((c - x.cos()).abs() <= 2.3e-16, "{x}");
        }
    }

    #[test]
    fn matrix_matches_axis_angle() {
        let q = Quat::from_axis_angle(&Vec3::z(), std::f64::consts::FRAC_PI_2);
        let v = q.matrix() * Vec3::x();
        assert!((v - Vec3::y()).norm() < 1e-15);
    }

    #[test]
    fn free_rotation_about_a_principal_axis_is_exact() {
        // L along body axis 2 (= world z at identity): a steady spin at ω = L/I.
        let inv = Vec3::new(1.0, 2.0, 4.0);
        let l = Vec3::new(0.0, 0.0, 0.5);
        let mut q = Quat::IDENTITY;
        for _ in 0..1000 {
            q = free_rotation(&q, &inv, &l, 1e-3);
        }
        let angle = 0.5 * 4.0 * 1.0; // ω t
        let want = Quat::from_axis_angle(&Vec3::z(), angle);
        assert!((q.w - want.w).abs() < 1e-12 && (q.z - want.z).abs() < 1e-12);
        // World L is what ω = R I⁻¹ Rᵀ L gives back.
        assert!((omega_from_l(&q, &inv, &l) - Vec3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
    }
}
