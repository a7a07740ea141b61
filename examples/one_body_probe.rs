//! The trajectory of the first bodies of a validation's pour, every 10 steps, to compare
//! aggfab's DEM with a LAMMPS run of the same deck step by step (docs/lammps.md, "Where the
//! porosity bias comes from"): `cargo run --release --example one_body_probe -- COUNT K PROFILE
//! SEED` prints `t x y z vx vy vz wx wy wz` of body 0 (SI, world frame), as the deck's
//! `fix print` of `xcm`, `vcm` and `omega` of the group does. K = 0 runs the capsule body, K ≥ 2
//! the deck's K glued spheres per capsule at the deck's step (merging as the profile says).
//! The LAMMPS side: write the deck (`aggfab validate ... --count COUNT --lammps-deck d`) and add
//! after its first `thermo_modify` line
//!
//! ```text
//! variable xc equal xcm(clumps,x)    (likewise yc, zc; vxc, vyc, vzc with vcm(clumps,·))
//! compute  wl all rigid/local rig omegax omegay omegaz
//! compute  ws all reduce sum c_wl[1] c_wl[2] c_wl[3]
//! variable wx equal c_ws[1]          (likewise wy, wz with c_ws[2], c_ws[3])
//! fix traj all print 10 "$(time:%.9g) ${xc} ${yc} ${zc} ${vxc} ${vyc} ${vzc} ${wx} ${wy} ${wz}" file traj.txt screen no
//! ```
//!
//! (with COUNT = 1 the group is the one body). The spin comes from `rigid/small` itself:
//! LAMMPS's `omega(group)` solves the group's point-mass inertia, without the spheres' own, and
//! drops the spin about the axis of a body whose spheres are in a line (a rod's). Compare rows of
//! the same step. While a contact force changes, the printed velocities differ by
//! `(f[n+1] − f[n])·dt/2m` by construction: aggfab prints the velocity its next forces will use
//! (the full step's, predicted with the last force), LAMMPS the full step's after its final
//! half kick (and LAMMPS's forces use the half-step velocity).
use aggfab::dem::scene::{BodySpec, RunOptions, SceneRun, in_pool};
use aggfab::dem::{Fidelity, SceneKind};
use aggfab::dem_bridge::lammps::{SpheresPerCapsule, glue_prepared};
use aggfab::dem_bridge::sintered::AnisotropicScale;
use aggfab::dem_bridge::validate::{BodySource, ValidateRequest, prepare};
use aggfab::geometry::{self, Resolution, ShapeKind, ShapeRequest};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let count: usize = a[1].parse().unwrap();
    let k: usize = a[2].parse().unwrap();
    let seed: u64 = a[4].parse().unwrap();
    let shape = geometry::resolve(
        ShapeKind::Tetrapod,
        &ShapeRequest {
            ar: Some(4.5),
            volume_mm3: Some(733.0),
            ..Default::default()
        },
        None,
        Resolution::Standard,
    )
    .unwrap();
    let req = ValidateRequest {
        profile: Some(a[3].clone().into()),
        count: Some(count),
        threads: Some(1),
        seed,
        ..ValidateRequest::study(
            BodySource::Shape {
                shape,
                scale: AnisotropicScale::identity(),
            },
            SceneKind::Pour,
        )
    };
    let mut p = prepare(&req).unwrap();
    if k >= 2 {
        glue_prepared(&mut p, SpheresPerCapsule::Fixed(k)).unwrap();
    }
    let spec = BodySpec::single(p.template.clone(), p.count);
    in_pool(Some(1), |_| {
        let mut run = SceneRun::new(&p.cfg, &spec, seed, Fidelity::Fast).unwrap();
        loop {
            if run.sim.n_bodies() > 0 {
                let (x, v, w) = (
                    run.sim.position(0),
                    run.sim.velocity(0),
                    run.sim.angular_velocity(0),
                );
                println!(
                    "{:.9} {} {} {} {} {} {} {} {} {}",
                    run.sim.time_s(),
                    x.x,
                    x.y,
                    x.z,
                    v.x,
                    v.y,
                    v.z,
                    w.x,
                    w.y,
                    w.z
                );
            }
            if run.run(&mut RunOptions::default(), Some(10)).unwrap() {
                break;
            }
        }
    })
    .unwrap();
}
