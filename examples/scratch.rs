use aggfab::dem::law::*;
use aggfab::dem::sim::*;
use aggfab::dem::*;
use aggfab::geometry::{Resolution, Shape, ShapeKind};
fn main() {
    let s = Shape::build(ShapeKind::Sphere, 1.0, 11.19).unwrap();
    let t = BodyTemplate::from_shape(&s, 1000.0, Resolution::Standard).unwrap();
    let r = t.capsules[0].radius_m;
    let eta = eta_for_restitution_clamped(0.99);
    let law = ContactLaw { eta_n: eta, ..ContactLaw::SPEC_POUR };
    let dt = 1.191e-4;
    let p = SimParams { law, dt_s: dt, gravity_m_per_s2: Vec3::new(0.0,0.0,-9.81), integrator: Integrator::Verlet, skin_m: 1e-3, blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION };
    let mut sim = Sim::new(p, vec![t.clone()], vec![Wall::Plane{point_m: Vec3::zeros(), normal: Vec3::z(), velocity_m_per_s: Vec3::zeros()}]).unwrap();
    sim.add_body(0, 1.0, Vec3::new(0.0,0.0,r+0.3), Quat::IDENTITY, Vec3::zeros(), Vec3::zeros()).unwrap();
    let mut k = 0;
    while sim.time_s() < 0.5 {
        sim.step().unwrap();
        let z = sim.position(0).z;
        if (z - r).abs() < 0.003 { k += 1; if k < 40 { println!("t {:.5} z-r {:.3e} vz {:.4} KE {:.5e} PE {:.5e} EL {:.3e} in {:.5e} m g z {:.5e} 0.5mv2 {:.5e}", sim.time_s(), z-r, sim.velocity(0).z, sim.last.kinetic_j, sim.last.potential_j, sim.last.elastic_j, sim.energy_in_j(), sim.mass(0)*9.81*z, 0.5*sim.mass(0)*sim.velocity(0).z.powi(2)); } }
    }
}
