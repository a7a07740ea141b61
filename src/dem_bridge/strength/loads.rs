//! The loads on one particle: its contact forces at rest, in the particle's own frame.
//!
//! A particle at rest is in equilibrium: its contact forces (with its weight) sum to zero force
//! and zero moment. The DEM's forces are not exactly balanced (dashpots, a moving piston, the
//! weight that linear load scaling does not scale), nor need a user's load set be. The strength
//! models remove the imbalance by **inertia relief** (d'Alembert): the residual force and moment
//! are balanced by the body force of a rigid-body acceleration of the particle's own mass, and
//! the residual is reported. Under linear scaling of a pour to a design load the residual *is* the
//! particle's weight scaled with the load (the forces of a pour are all made by gravity), so
//! inertia relief then applies exactly the scaled weight.

use crate::error::{Error, Result};
use crate::geometry::Vec3;
use serde::{Deserialize, Serialize};

/// One contact force on the particle. Units: mm, N.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactLoad {
    /// Where the force acts, mm (on or near the particle's surface).
    pub point_mm: [f64; 3],
    /// The force on the particle, N.
    pub force_n: [f64; 3],
    /// The contact partner is a wall (steel) rather than another particle (for the Hertz check).
    #[serde(default)]
    pub wall: bool,
}

impl ContactLoad {
    pub fn point(&self) -> Vec3 {
        Vec3::from(self.point_mm)
    }
    pub fn force(&self) -> Vec3 {
        Vec3::from(self.force_n)
    }
}

/// Residual force (N) and moment about `centre_mm` (N·mm) of a load set.
pub fn residual(loads: &[ContactLoad], centre_mm: &Vec3) -> (Vec3, Vec3) {
    loads
        .iter()
        .fold((Vec3::zeros(), Vec3::zeros()), |(f, m), c| {
            (f + c.force(), m + (c.point() - centre_mm).cross(&c.force()))
        })
}

/// The share of a load set that is unbalanced: `max(|ΣF| / Σ|F|, |ΣM| / (Σ|F| ρ))`, with `ρ`
/// the particle's bounding radius (mm). 0 for a balanced set.
pub fn imbalance(loads: &[ContactLoad], centre_mm: &Vec3, radius_mm: f64) -> f64 {
    let total: f64 = loads.iter().map(|c| c.force().norm()).sum();
    if total <= 0.0 {
        return 0.0;
    }
    let (f, m) = residual(loads, centre_mm);
    (f.norm() / total).max(m.norm() / (total * radius_mm.max(1e-12)))
}

/// Above this imbalance a user's load set is refused unless inertia relief is asked for: a
/// particle at rest is in equilibrium, so a large residual means a wrong load file.
pub const MAX_UNBALANCED_SHARE: f64 = 0.05;

/// Checks a user's load set: finite, at least one force, and (unless `allow_unbalanced`) in
/// equilibrium within [`MAX_UNBALANCED_SHARE`].
pub fn check_loads(
    loads: &[ContactLoad],
    centre_mm: &Vec3,
    radius_mm: f64,
    origin: &str,
    allow_unbalanced: bool,
) -> Result<f64> {
    if loads.is_empty() {
        return Err(Error::input(
            origin,
            "no contact loads: a particle without contacts carries no stress",
            "list the contact forces as [{\"point_mm\": [x, y, z], \"force_n\": [fx, fy, fz]}, ...] (at least two for a particle at rest)",
        ));
    }
    for (i, c) in loads.iter().enumerate() {
        if !c.point_mm.iter().chain(&c.force_n).all(|v| v.is_finite()) {
            return Err(Error::input(
                format!("{origin}: load {i}"),
                "contains NaN or infinity",
                "give finite numbers (mm, N)",
            ));
        }
    }
    let share = imbalance(loads, centre_mm, radius_mm);
    if share > MAX_UNBALANCED_SHARE && !allow_unbalanced {
        let (f, m) = residual(loads, centre_mm);
        return Err(Error::input(
            origin,
            format!(
                "the loads are not in equilibrium: residual force [{:.4}, {:.4}, {:.4}] N, moment [{:.4}, {:.4}, {:.4}] N·mm about the centre of mass ({:.1} % of the applied forces)",
                f.x,
                f.y,
                f.z,
                m.x,
                m.y,
                m.z,
                share * 100.0
            ),
            "give a balanced load set (a particle at rest has ΣF = 0 and Σ r × F = 0), or pass --inertia-relief to balance it by the particle's own inertia (d'Alembert)",
        ));
    }
    Ok(share)
}

/// Reads a loads file: a JSON list of `{"point_mm": [x, y, z], "force_n": [fx, fy, fz]}`
/// (optional `"wall": true`).
pub fn read_loads(path: &std::path::Path) -> Result<Vec<ContactLoad>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable(path, &e))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::input(
            path.display().to_string(),
            format!("not a list of contact loads ({e})"),
            "write [{\"point_mm\": [x, y, z], \"force_n\": [fx, fy, fz]}, ...] in the shape's own frame (mm, N)",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(p: [f64; 3], f: [f64; 3]) -> ContactLoad {
        ContactLoad {
            point_mm: p,
            force_n: f,
            wall: false,
        }
    }

    #[test]
    fn opposed_forces_are_balanced_and_a_couple_is_not() {
        let c = Vec3::zeros();
        let pair = [
            load([0.0, 0.0, 1.0], [0.0, 0.0, -5.0]),
            load([0.0, 0.0, -1.0], [0.0, 0.0, 5.0]),
        ];
        assert!(imbalance(&pair, &c, 1.0) < 1e-15);
        assert!(check_loads(&pair, &c, 1.0, "t", false).is_ok());
        // A couple: ΣF = 0 but ΣM = 2·5 N·mm, share 10/(10·1) = 1.
        let couple = [
            load([1.0, 0.0, 0.0], [0.0, 5.0, 0.0]),
            load([-1.0, 0.0, 0.0], [0.0, -5.0, 0.0]),
        ];
        assert!((imbalance(&couple, &c, 1.0) - 1.0).abs() < 1e-12);
        let e = check_loads(&couple, &c, 1.0, "loads.json", false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("not in equilibrium") && e.contains("--inertia-relief"),
            "{e}"
        );
        assert!(check_loads(&couple, &c, 1.0, "t", true).is_ok());
        assert!(
            check_loads(&[], &c, 1.0, "t", true)
                .unwrap_err()
                .to_string()
                .contains("no contact loads")
        );
    }
}
