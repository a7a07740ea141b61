//! The trajectory of the first bodies of a validation's pour, every 10 steps, to compare
//! aggfab's DEM with a LAMMPS run of the same deck step by step (docs/lammps.md, "Where the
//! porosity bias comes from"): `cargo run --release --example one_body_probe -- COUNT K PROFILE
//! SEED [EVERY [DT [all]]]` prints `t x y z vx vy vz wx wy wz step v½x v½y v½z Lx Ly Lz i` of
//! body i = 0 (`all`: of every body, one row each; SI, world frame) every EVERY steps (default
//! 10), as the deck's `fix print` of `xcm`, `vcm` and `omega` of the group does. The half-step
//! velocity and the angular momentum give the body's force and torque (`m·Δv½/dt`, `ΔL/dt`
//! between rows of EVERY = 1), to compare with `compute rigid/local ... fx fy fz tqx tqy tqz`
//! (docs/lammps.md, "The single impact, force by force"). DT replaces the step (s), for the
//! decks of a profile with `[time] dt_s` at `--fidelity paper`. K = 0 runs the capsule body,
//! K ≥ 2 the deck's K glued spheres per capsule at the deck's step (merging as the profile
//! says).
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
    let every: u64 = a.get(5).map_or(10, |e| e.parse().unwrap());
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
    if let Some(dt) = a.get(6) {
        p.cfg.time.dt_s = Some(dt.parse().unwrap());
    }
    let all = a.get(7).is_some_and(|w| w == "all");
    let spec = BodySpec::single(p.template.clone(), p.count);
    in_pool(Some(1), |_| {
        let mut run = SceneRun::new(&p.cfg, &spec, seed, Fidelity::Fast).unwrap();
        loop {
            let shown = if all {
                run.sim.n_bodies()
            } else {
                run.sim.n_bodies().min(1)
            };
            for i in 0..shown {
                let (x, v, w) = (
                    run.sim.position(i),
                    run.sim.velocity(i),
                    run.sim.angular_velocity(i),
                );
                let b = run.sim.body_state(i);
                println!(
                    "{:.9} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {i}",
                    run.sim.time_s(),
                    x.x,
                    x.y,
                    x.z,
                    v.x,
                    v.y,
                    v.z,
                    w.x,
                    w.y,
                    w.z,
                    run.sim.steps(),
                    b.v_half.x,
                    b.v_half.y,
                    b.v_half.z,
                    b.l.x,
                    b.l.y,
                    b.l.z
                );
            }
            if run.run(&mut RunOptions::default(), Some(every)).unwrap() {
                break;
            }
        }
    })
    .unwrap();
}
