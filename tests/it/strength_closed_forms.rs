//! The particle stress models against closed forms (issue 12 §3): cantilever and three-point
//! bending of a capsule (frame and FE), a sphere in diametral compression, a tetrapod with four
//! equal inward arm-tip forces. Measured values of the FE at its default cell (dp/6) are in
//! docs/strength.md; the tolerances below are those measurements plus a margin.

use aggfab::dem_bridge::strength::fe::{self, DEFAULT_FE, FeOptions, Supports};
use aggfab::dem_bridge::strength::{
    ContactLoad, Particle, StrengthModel, analyse, fe_field, frame, frame_field, study_strength,
};
use aggfab::geometry::{Capsule, Resolution, Shape, ShapeKind, Vec3};
use std::f64::consts::PI;

const E_MPA: f64 = 383e3;
const NU: f64 = 0.23;

fn load(p: Vec3, f: Vec3) -> ContactLoad {
    ContactLoad {
        point_mm: [p.x, p.y, p.z],
        force_n: [f.x, f.y, f.z],
        wall: false,
    }
}

/// Bending stress of a round bar, 32 M/(π d³) (SPEC §5's `32 F ℓ/(π dp³)`).
fn bending_mpa(moment_n_mm: f64, d: f64) -> f64 {
    32.0 * moment_n_mm / (PI * d * d * d)
}

/// A capsule of dp 2 mm along x, axis 0..l.
fn bar(l: f64) -> Vec<Capsule> {
    vec![Capsule::new(Vec3::zeros(), Vec3::new(l, 0.0, 0.0), 1.0)]
}

#[test]
fn frame_cantilever_and_three_point_bend_give_beam_theory_exactly() {
    // Cantilever of ℓ 10 mm clamped at x = 0, tip force 1 N: σ(x) = 32 F (ℓ − x)/(π d³)
    // (Euler–Bernoulli = Timoshenko for the bending stress; the frame is exact for end loads).
    let caps = bar(10.0);
    let tip = [load(Vec3::new(10.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0))];
    let fr = frame::solve_with(&caps, &tip, E_MPA, NU, Some((0, 0.0))).unwrap();
    let pk = frame_field::peak(&fr);
    assert!(
        (pk.stress_mpa / bending_mpa(10.0, 2.0) - 1.0).abs() < 1e-9,
        "{}",
        pk.stress_mpa
    );
    assert!(
        pk.point_mm.x.abs() < 1e-9 && (pk.point_mm.z - 1.0).abs() < 1e-9,
        "root, top fibre"
    );
    for x in [2.0, 5.0, 8.0] {
        let s = frame_field::stress_at(&fr, &caps, &Vec3::new(x, 0.0, 1.0));
        assert!(
            (s / bending_mpa(10.0 - x, 2.0) - 1.0).abs() < 1e-9,
            "x {x}: {s}"
        );
    }
    // Free bar on supports 16 mm apart, 1 N at mid-span: M = F L/4, σ = 8 F L/(π d³) at the
    // bottom fibre under the load; inertia relief leaves the clamp reaction at round-off.
    let caps = bar(20.0);
    let three = three_point_loads();
    let fr = frame::solve(&caps, &three, E_MPA, NU).unwrap();
    let pk = frame_field::peak(&fr);
    assert!(
        (pk.stress_mpa / bending_mpa(4.0, 2.0) - 1.0).abs() < 1e-9,
        "{}",
        pk.stress_mpa
    );
    assert!(
        (pk.point_mm - Vec3::new(10.0, 0.0, -1.0)).norm() < 1e-9,
        "{:?}",
        pk.point_mm
    );
    assert!(fr.clamp_reaction_n < 1e-12 && fr.residual_force_n.norm() < 1e-15);
}

fn three_point_loads() -> Vec<ContactLoad> {
    vec![
        load(Vec3::new(2.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 0.5)),
        load(Vec3::new(18.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 0.5)),
        load(Vec3::new(10.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0)),
    ]
}

#[test]
fn fe_cantilever_bends_and_deflects_as_timoshenko() {
    // Quadratic tetrahedra at dp/6, the capsule's hemispherical root cap clamped (x ≤ 0).
    // Measured: surface stress +4.4 % at x = 2, 4, 6 mm (the straight-edged mesh's chordal
    // section is 1.4 % thinner: +2.8 % expected from it), tip deflection +3.4 %.
    let caps = bar(10.0);
    let tip = [load(Vec3::new(10.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0))];
    let sol = fe::solve(
        &caps,
        &tip,
        E_MPA,
        NU,
        &DEFAULT_FE,
        &Supports::Clamped(|p| p.x <= 1e-9),
    )
    .unwrap();
    let f = fe_field::field(&sol);
    let h = sol.mesh.cell_mm;
    for x0 in [2.0, 4.0, 6.0] {
        let s = f
            .corners
            .iter()
            .filter(|s| (s.point_mm.x - x0).abs() < 0.5 * h)
            .map(|s| s.max_principal_mpa)
            .fold(f64::MIN, f64::max);
        let want = bending_mpa(10.0 - x0, 2.0);
        assert!((s / want - 1.0).abs() < 0.07, "x {x0}: {s} vs {want}");
    }
    // δ = F ℓ³/(3 E I) + F ℓ/(κ G A), κ = 6(1+ν)/(7+6ν) (Cowper 1966).
    let (i, a, g) = (PI / 4.0, PI, E_MPA / (2.0 * (1.0 + NU)));
    let kappa = 6.0 * (1.0 + NU) / (7.0 + 6.0 * NU);
    let want = 1000.0 / (3.0 * E_MPA * i) + 10.0 / (kappa * g * a);
    let k = (0..sol.mesh.nodes_mm.len())
        .min_by(|&p, &q| {
            let d = |n: usize| (sol.mesh.nodes_mm[n] - Vec3::new(10.0, 0.0, 0.0)).norm();
            d(p).total_cmp(&d(q))
        })
        .unwrap();
    let got = -sol.displacement_mm[k].z;
    assert!((got / want - 1.0).abs() < 0.06, "tip {got} vs {want}");
}

#[test]
fn fe_three_point_bend_peaks_at_the_bottom_fibre_with_beam_theory() {
    // Free capsule, supports 16 mm apart, loads spread over one-cell patches, inertia relief.
    // Measured at dp/6: +0.2 % (dp/4: +3.3 %, dp/8: −1.5 %).
    let caps = bar(20.0);
    let sol = fe::solve(
        &caps,
        &three_point_loads(),
        E_MPA,
        NU,
        &DEFAULT_FE,
        &Supports::Free,
    )
    .unwrap();
    let f = fe_field::field(&sol);
    let (peak, at) = fe_field::bulk_peak(&f).unwrap();
    let want = bending_mpa(4.0, 2.0);
    assert!((peak / want - 1.0).abs() < 0.05, "{peak} vs {want}");
    assert!((at - Vec3::new(10.0, 0.0, -1.0)).norm() < 0.5, "{at:?}");
    assert!(sol.residual_force_n.norm() < 1e-12);
}

#[test]
fn a_sphere_in_diametral_compression_has_hiramatsu_okas_tension() {
    // Hiramatsu & Oka (1966), SPEC §5: σ_t ≈ 0.9 F/d². The fast model reproduces it exactly from
    // the averaged tensor; the FE's tension at the centre is 0.79–0.83 F/d² at dp/6–dp/12
    // (the formula is the point-load test's approximation; the contact patch lowers it a little).
    let (d, f) = (2.0, 5.0);
    let caps = vec![Capsule::new(Vec3::zeros(), Vec3::zeros(), d / 2.0)];
    let loads = vec![
        load(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -f)),
        load(Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.0, f)),
    ];
    let particle = Particle::measure(caps.clone(), Resolution::Standard);
    let material = study_strength().material(false).unwrap();
    let fast = analyse(
        &particle,
        &loads,
        &material,
        StrengthModel::Fast,
        &DEFAULT_FE,
    )
    .unwrap();
    assert_eq!(fast.model, "sphere");
    assert!((fast.peak_tensile_stress_mpa / (0.9 * f / (d * d)) - 1.0).abs() < 1e-3);
    let paper = analyse(
        &particle,
        &loads,
        &material,
        StrengthModel::Paper,
        &DEFAULT_FE,
    )
    .unwrap();
    let ratio = paper.peak_tensile_stress_mpa / (0.9 * f / (d * d));
    assert!((0.8..1.1).contains(&ratio), "FE / Hiramatsu–Oka = {ratio}");
    let at = Vec3::from(paper.peak_location_mm);
    assert!(
        at.norm() < 0.25 * d,
        "peak near the centre, not at a contact: {at:?}"
    );
}

#[test]
fn a_tetrapod_with_equal_inward_tip_forces_is_symmetric_and_its_arms_are_in_compression() {
    // Four equal forces along the arms towards the centre: balanced, every arm carries the axial
    // force −F (stress −F/A), no bending (frame: exact; FE at dp/4: each arm's mid-length axial
    // stress within 9 % of −F/A — the straight-edged section is up to h²/(4r²) = 6 % smaller than
    // the circle; measured +2.8…+5.6 % — and the four arms within 5 % of each other, measured
    // 2.8 %: the grid is not symmetric about the tetrapod).
    let shape = Shape::build(ShapeKind::Tetrapod, 4.5, 4.0).unwrap();
    let caps = shape.capsules.clone();
    let f = 10.0;
    let loads: Vec<ContactLoad> = caps
        .iter()
        .map(|k| {
            let dir = (k.b() - k.a()).normalize();
            load(k.b() + dir * k.radius_mm, -dir * f)
        })
        .collect();
    let fr = frame::solve(&caps, &loads, E_MPA, NU).unwrap();
    for (s0, s1) in &fr.resultants {
        assert!(
            (s0[0] + f).abs() < 1e-9 && (s1[0] + f).abs() < 1e-9,
            "N {} {}",
            s0[0],
            s1[0]
        );
        for k in 1..6 {
            assert!(
                s0[k].abs() < 1e-9 && s1[k].abs() < 1e-9,
                "no shear, torsion, bending"
            );
        }
    }
    assert!(
        frame_field::peak(&fr).stress_mpa.abs() < 1e-9,
        "no tension anywhere"
    );
    let opts = FeOptions {
        cell_dp: 0.25,
        ..DEFAULT_FE
    };
    let sol = fe::solve(&caps, &loads, E_MPA, NU, &opts, &Supports::Free).unwrap();
    let axial: Vec<f64> = caps
        .iter()
        .map(|k| {
            let t = (k.b() - k.a()).normalize();
            let mid = (k.a() + k.b()) / 2.0;
            let (mut sum, mut vol) = (0.0, 0.0);
            for e in 0..sol.mesh.elements.len() {
                let c = sol.mesh.point(e, &[0.25; 4]);
                if (c - mid).norm() < k.radius_mm {
                    let (gl, v) = sol.mesh.geometry(e);
                    let s = fe_field::stress_at(&sol, e, &[0.25; 4], &gl);
                    sum += (t.transpose() * s * t)[(0, 0)] * v;
                    vol += v;
                }
            }
            sum / vol
        })
        .collect();
    let want = -f / (PI * 4.0);
    for a in &axial {
        assert!((a / want - 1.0).abs() < 0.09, "{axial:?} vs {want}");
    }
    let (lo, hi) = axial
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), a| {
            (l.min(*a), h.max(*a))
        });
    assert!((hi - lo) / want.abs() < 0.05, "arms differ: {axial:?}");
}
