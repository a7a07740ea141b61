//! Packings for the flow tests, built in code (no DEM run): deterministic, fast, and the
//! geometry is known exactly.

use aggfab::dem::packing::{BodyRecord, Container, Packing, RunStats, WorldCapsule};
use aggfab::dem::rotation::Quat;
use aggfab::dem::{BodyTemplate, SceneConfig, SceneKind, Vec3};
use aggfab::geometry::{Capsule, Resolution, ShapeKind, ShapeRequest};
use std::path::Path;

/// Sphere diameter of [`sphere_packing`], mm.
pub const SPHERE_D_MM: f64 = 8.0;
/// Container radius of the synthetic packings, mm.
pub const RADIUS_MM: f64 = 26.0;
/// Layer pitch of [`sphere_packing`], mm: spheres 0.8 mm apart.
pub const PITCH_MM: f64 = 8.8;
/// [`sphere_packing`] leaves layer 4 out: no sphere reaches into these heights, mm.
pub const GAP_MM: [f64; 2] = [35.2, 43.6];

/// A tiny deterministic generator (an LCG) for jitter and orientations.
pub struct Lcg(u64);

impl Lcg {
    pub fn new(seed: u64) -> Lcg {
        Lcg(seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407))
    }
    /// Uniform in [-1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn packing(templates: Vec<BodyTemplate>, bodies: Vec<BodyRecord>) -> Packing {
    let top = bodies
        .iter()
        .flat_map(|b| b.capsules.iter())
        .map(|c| c.a_m.z.max(c.b_m.z) + c.radius_m)
        .fold(0.0, f64::max);
    Packing {
        templates,
        container: Container {
            radius_m: RADIUS_MM * 1e-3,
            floor_z_m: 0.0,
            height_m: top,
            piston_z_m: None,
            piston_force_n: None,
            floor_force_n: 0.0,
        },
        contacts: vec![],
        stats: RunStats {
            bodies: bodies.len(),
            bed_height_m: top,
            ..Default::default()
        },
        bodies,
        scene: SceneConfig::spec(SceneKind::Pour),
    }
}

/// Spheres of [`SPHERE_D_MM`] on a jittered simple cubic lattice of pitch [`PITCH_MM`] in the
/// container, 8 layers from the floor with layer 4 left out (the empty [`GAP_MM`]).
pub fn sphere_packing() -> Packing {
    let r = SPHERE_D_MM / 2.0;
    let t = BodyTemplate::from_capsules(
        "sphere",
        &[Capsule::new(Vec3::zeros(), Vec3::zeros(), r)],
        1000.0,
        Resolution::Coarse,
    )
    .unwrap();
    let mut rng = Lcg::new(7);
    let mut bodies = Vec::new();
    for k in 0..8 {
        if k == 4 {
            continue;
        }
        for i in -3i32..=3 {
            for j in -3i32..=3 {
                let (x, y) = (
                    i as f64 * PITCH_MM + 0.3 * rng.next(),
                    j as f64 * PITCH_MM + 0.3 * rng.next(),
                );
                let z = r + 0.4 + k as f64 * PITCH_MM + 0.3 * rng.next();
                if (x * x + y * y).sqrt() + r + 0.3 > RADIUS_MM {
                    continue;
                }
                let p = Vec3::new(x, y, z) * 1e-3;
                bodies.push(BodyRecord {
                    template: 0,
                    scale: 1.0,
                    position_m: p,
                    orientation: Quat::IDENTITY,
                    velocity_m_per_s: Vec3::zeros(),
                    angular_velocity_rad_per_s: Vec3::zeros(),
                    mass_kg: t.mass_kg,
                    volume_m3: t.volume_m3,
                    capsules: vec![WorldCapsule {
                        a_m: p,
                        b_m: p,
                        radius_m: r * 1e-3,
                    }],
                });
            }
        }
    }
    packing(vec![t], bodies)
}

/// Tetrapods (AR 3, 733 mm³) at the points of a jittered lattice, randomly turned.
pub fn tetrapod_packing() -> Packing {
    let shape = aggfab::geometry::resolve(
        ShapeKind::Tetrapod,
        &ShapeRequest {
            ar: Some(3.0),
            volume_mm3: Some(733.0),
            ..Default::default()
        },
        None,
        Resolution::Coarse,
    )
    .unwrap();
    let t = BodyTemplate::from_shape(&shape, 1000.0, Resolution::Coarse).unwrap();
    let com = t.com_shape_m * 1e3;
    let mut rng = Lcg::new(11);
    let mut bodies = Vec::new();
    let pitch = 17.0;
    for k in 0..4 {
        for i in -1i32..=1 {
            for j in -1i32..=1 {
                let c = Vec3::new(
                    i as f64 * pitch + rng.next(),
                    j as f64 * pitch + rng.next(),
                    10.0 + k as f64 * pitch + rng.next(),
                );
                let axis = Vec3::new(rng.next(), rng.next(), rng.next() + 0.1).normalize();
                let q = Quat::from_axis_angle(&axis, 3.0 * rng.next());
                let m = q.matrix();
                let capsules = shape
                    .capsules
                    .iter()
                    .map(|cap| {
                        let f = |p: Vec3| (c + m * (p - com)) * 1e-3;
                        WorldCapsule {
                            a_m: f(cap.a()),
                            b_m: f(cap.b()),
                            radius_m: cap.radius_mm * 1e-3,
                        }
                    })
                    .collect();
                bodies.push(BodyRecord {
                    template: 0,
                    scale: 1.0,
                    position_m: c * 1e-3,
                    orientation: q,
                    velocity_m_per_s: Vec3::zeros(),
                    angular_velocity_rad_per_s: Vec3::zeros(),
                    mass_kg: t.mass_kg,
                    volume_m3: t.volume_m3,
                    capsules,
                });
            }
        }
    }
    packing(vec![t], bodies)
}

/// Writes a packing as `aggfab pack -o` does.
pub fn write(p: &Packing, path: &Path) {
    std::fs::write(path, serde_json::to_vec(p).unwrap()).unwrap();
}
