//! The numerical-extremes matrix of issue 7, where the stage tests do not already cover it:
//!
//! | axis | range | here / elsewhere |
//! |---|---|---|
//! | shape AR × dp | 1.0 … 20 × 0.1 … 100 mm | `tests/it/geometry_props.rs` (`extremes_of_ar_and_dp_stay_finite_and_closed`, proptests in between) |
//! | layer height | 0.05 mm … the 0.6 mm nozzle, just above it refused | here |
//! | part size | one bead … 1 m | smallest printable cube here; 1 m in `tests/it/slicer_study.rs` (`extremes_give_clear_errors_or_correct_output`) |
//! | furnace ramp | 0.1 … 100 °C/min | here (1 and 50 °C/min in `tests/it/thermal_extremes.rs`) |
//! | DEM restitution | e = 0.01, 0.99 | here |
//! | DEM friction | μ = 0, 2 | here |
//! | DEM time step | tcol/100 … just below the stability limit; just above it refused | here |
//!
//! Each case asserts finite results and the invariant that applies: material conservation in the
//! slicer (sliced volume = part volume, G-code E = reported filament, exact contour volume),
//! monotone bounded mass loss and loss + residual = organic content in debinding, energy never
//! above what was put in and analytic outcomes (restitution, rolling at 5/7 v0) in the DEM.

use aggfab::dem::law::{ContactLaw, ETA_N_MAX, eta_for_restitution_clamped, restitution_clamped};
use aggfab::dem::scene::{BodySpec, time_step};
use aggfab::dem::sim::{BLOWUP_OVERLAP_FRACTION, Integrator, Sim, SimParams};
use aggfab::dem::{BodyTemplate, Quat, SceneConfig, SceneKind, Vec3, Wall};
use aggfab::geometry::{Mesh, Resolution, Shape, ShapeKind};
use aggfab::slicer::{
    self, Overrides, SliceSettings, bead_area_mm2, slice_solid_job, validate_mesh,
};
use aggfab::thermal::debinding::{DebindSettings, DebindingResult, debind};
use aggfab::thermal::sintering::{self, ShrinkageModel};
use aggfab::thermal::{FurnaceProgram, PartGeometry, ThermalMaterial};

// ------------------------------------------------------------------------------------------
// Slicer
// ------------------------------------------------------------------------------------------

fn boxed(x: f64, y: f64, z: f64) -> Mesh {
    Mesh::cuboid([0.0; 3], [x, y, z])
}

fn slice_settings(layer_mm: f64, infill: f64) -> aggfab::Result<SliceSettings> {
    SliceSettings::load(
        &[],
        &Overrides {
            layer_height_mm: Some(layer_mm),
            infill_density: Some(infill),
            ..Default::default()
        },
    )
}

/// Sum of the E increases of extruding moves (absolute E, reset by G92).
fn gcode_filament_mm(g: &str) -> f64 {
    let (mut e, mut total) = (0.0, 0.0);
    for line in g.lines() {
        let code = line.split(';').next().unwrap().trim();
        if code.starts_with("G92") {
            e = 0.0;
        }
        if code.starts_with("G1") {
            let xy = code.contains('X') || code.contains('Y');
            if let Some(v) = code
                .split_whitespace()
                .find_map(|w| w.strip_prefix('E').and_then(|v| v.parse::<f64>().ok()))
            {
                if xy && v > e {
                    total += v - e;
                }
                e = v;
            }
        }
    }
    total
}

/// Layer heights from 0.05 mm to the nozzle (0.6 mm): exact layer counts, the contour's volume
/// exactly the bead model's, the sliced volume equal to the part's, the G-code carrying the
/// reported filament; at 50 % infill the laid-down material within 10 % of the asked density.
#[test]
fn layer_heights_from_0_05_mm_to_the_nozzle() {
    let a = 12.0; // a multiple of every height below: the stack is exact
    let mesh = boxed(a, a, a);
    let part_mm3 = a * a * a;
    for h in [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6] {
        for infill in [0.0, 0.5] {
            let s = slice_settings(h, infill).unwrap();
            let j = slice_solid_job(validate_mesh(&mesh).unwrap(), &s).unwrap();
            let st = &j.stats;
            let layers = (a / h).round() as usize;
            assert_eq!(st.layers, layers, "h {h}");
            assert_eq!(st.printed_layers, layers, "h {h}: every layer prints");
            for v in [
                st.filament_mm,
                st.extruded_volume_mm3,
                st.perimeter_mm,
                st.infill_mm,
                st.travel_mm,
                st.print_time_s,
            ] {
                assert!(v.is_finite() && v >= 0.0, "h {h}: {v}");
            }
            // The slicer sees the whole part (Σ outline area × layer height).
            assert!(
                (st.sliced_volume_mm3 / part_mm3 - 1.0).abs() < 1e-9,
                "h {h}: sliced {} mm³",
                st.sliced_volume_mm3
            );
            let w = s.extrusion_width_mm;
            let bead = bead_area_mm2(w, h);
            if infill == 0.0 {
                // One mitred square contour of centre-line 4(a − w) per layer (SPEC §2 bead).
                let want = layers as f64 * s.extrusion_multiplier * bead * 4.0 * (a - w);
                assert!(
                    (st.extruded_volume_mm3 / want - 1.0).abs() < 1e-6,
                    "h {h}: {} vs {want} mm³",
                    st.extruded_volume_mm3
                );
            } else {
                // Contour + infill filling the region inside the contour (reaching into it by
                // the overlap) to the density by volume, plus one connecting link per line
                // (the bead model of tests/it/slicer_study.rs): the line-grid quantisation of a
                // 12 mm part stays within 10 %.
                let b = a - 2.0 * w + 2.0 * s.infill_overlap * w;
                let links = if s.infill_connect { b } else { 0.0 };
                let want = layers as f64
                    * s.extrusion_multiplier
                    * bead
                    * (4.0 * (a - w) + infill * b * b * h / bead + links);
                let err = st.extruded_volume_mm3 / want - 1.0;
                assert!(err.abs() < 0.10, "h {h}: {err:+.3}");
            }
            let mut g = Vec::new();
            slicer::write_gcode(&mut g, &j.toolpaths, &s, st, "cube").unwrap();
            let g = String::from_utf8(g).unwrap();
            for line in g.lines() {
                let code = line.split(';').next().unwrap();
                assert!(
                    !code.contains("NaN") && !code.contains("inf"),
                    "h {h}: {line}"
                );
            }
            let e = gcode_filament_mm(&g);
            assert!(
                (e - st.filament_mm).abs() <= 1e-3 * st.filament_mm,
                "h {h}: G-code E {e} vs {}",
                st.filament_mm
            );
        }
    }
    // Just above the nozzle: refused with the limit named.
    let e = slice_settings(0.6001, 0.5).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("nozzle diameter"), "{e}");
}

/// From no bead to a few beads: a cube below one 0.6 mm bead is refused with the reason, and
/// from the first printable size on every cube prints one square contour per layer whose length
/// is exactly 4 (a − w) (the centre line half a bead inside the outline).
#[test]
fn parts_from_below_one_bead_to_a_few_beads() {
    let s = slice_settings(0.5, 0.5).unwrap();
    let w = s.extrusion_width_mm;
    let mut first_ok = None;
    for k in 0..=16 {
        let a = 0.5 + 0.05 * k as f64; // 0.5 … 1.3 mm
        match slice_solid_job(validate_mesh(&boxed(a, a, 1.0)).unwrap(), &s) {
            Ok(j) => {
                first_ok.get_or_insert(a);
                assert_eq!(j.stats.layers, 2);
                assert!(
                    (j.stats.perimeter_mm - 2.0 * 4.0 * (a - w)).abs() < 1e-6,
                    "a {a}: perimeter {}",
                    j.stats.perimeter_mm
                );
                assert!(j.stats.print_time_s.is_finite() && j.stats.print_time_s > 0.0);
            }
            Err(e) => {
                assert!(
                    first_ok.is_none(),
                    "a {a} mm refused after a smaller cube printed: {e}"
                );
                assert_eq!(e.exit_code(), 2);
                assert!(e.to_string().contains("bead"), "a {a}: {e}");
            }
        }
    }
    // The first printable cube is wider than one bead and at most a bead and a bit.
    let a0 = first_ok.expect("a 1.3 mm cube prints");
    assert!(a0 >= w && a0 <= w + 0.15, "first printable {a0} mm");
}

// ------------------------------------------------------------------------------------------
// Thermal
// ------------------------------------------------------------------------------------------

/// Round-off allowance on mass balances, % of the part (integrator rtol 1e-4 on ~19 %).
const SLACK_PCT: f64 = 1e-5;

fn check_debinding(r: &DebindingResult, what: &str) {
    let mut prev = 0.0;
    for p in &r.curve {
        assert!(
            p.mass_loss_pct.is_finite() && p.rate_pct_per_min.is_finite() && p.temp_c.is_finite(),
            "{what}: non-finite {p:?}"
        );
        assert!(
            p.mass_loss_pct >= prev - SLACK_PCT,
            "{what}: mass loss fell at {} min",
            p.time_min
        );
        assert!(
            p.mass_loss_pct <= r.organic_pct + SLACK_PCT,
            "{what}: lost more than the binder"
        );
        prev = p.mass_loss_pct;
    }
    // Mass conservation: what left plus what is left is the binder the feedstock had.
    assert!(
        (r.mass_loss_total_pct + r.residual_binder_pct - r.organic_pct).abs() < 1e-3,
        "{what}: lost {} + residual {} ≠ organic {}",
        r.mass_loss_total_pct,
        r.residual_binder_pct,
        r.organic_pct
    );
    assert!(r.defect.index.is_finite() && r.defect.index >= 0.0);
}

/// 0.1 and 100 °C/min to 700 °C on a filament piece: stable, complete, mass-conserving; the
/// DTG peak moves up with the rate (Kissinger) and the fast ramp is the defect risk.
#[test]
fn ramps_of_0_1_and_100_c_per_min() {
    let m = ThermalMaterial::study();
    let part = PartGeometry::filament_piece();
    let run = |rate: f64| {
        let p = FurnaceProgram::constant_ramp(rate, 700.0, 25.0).unwrap();
        // About 300 samples whatever the duration (6750 min at 0.1 °C/min, 6.75 min at 100).
        let s = DebindSettings {
            sample_dt_s: p.timeline().duration_s() / 300.0,
            ..DebindSettings::default()
        };
        let r = debind(&m, &p, &part, false, &s).unwrap();
        check_debinding(&r, &format!("{rate} °C/min"));
        r
    };
    let slow = run(0.1);
    let fast = run(100.0);
    for r in [&slow, &fast] {
        assert!(
            (r.mass_loss_total_pct - r.organic_pct).abs() < 0.05,
            "all binder leaves by 700 °C: {} of {}",
            r.mass_loss_total_pct,
            r.organic_pct
        );
    }
    // Kissinger: ln(β/Tp²) linear in 1/Tp; 1000× the rate moves the peak up by well over 50 °C.
    assert!(
        fast.peak_rate_temp_c > slow.peak_rate_temp_c + 50.0,
        "{} vs {}",
        fast.peak_rate_temp_c,
        slow.peak_rate_temp_c
    );
    assert!(fast.defect.index > slow.defect.index);
    // The stiff integrator stays efficient at both ends.
    assert!(slow.stats.accepted < 50_000 && fast.stats.accepted < 50_000);
}

/// Sintering ramps of 0.1 and 100 °C/min to 1600 °C with the kinetic model: finite, never
/// beyond full density, the slower program densifies more; the empirical table, measured on
/// another program, is refused with an input error, and the default (auto) runs the kinetic model.
#[test]
fn sintering_ramps_of_0_1_and_100_c_per_min() {
    let m = ThermalMaterial::study();
    let part = PartGeometry::calibration_cuboid(false, aggfab::thermal::CuboidPose::Upright);
    let predict = |rate: f64| {
        let p = FurnaceProgram::constant_ramp(rate, 1600.0, 25.0).unwrap();
        let s = DebindSettings {
            sample_dt_s: p.timeline().duration_s() / 300.0,
            ..DebindSettings::default()
        };
        let d = debind(&m, &p, &part, false, &s).unwrap();
        check_debinding(&d, &format!("{rate} °C/min to 1600 °C"));
        let k = sintering::predict(&m, &p, &part, ShrinkageModel::Kinetic, Some(&d)).unwrap();
        let e = sintering::predict(&m, &p, &part, ShrinkageModel::Empirical, None).unwrap_err();
        assert!(matches!(e, aggfab::Error::Input { .. }), "{e}");
        let a = sintering::predict(&m, &p, &part, ShrinkageModel::Auto, Some(&d)).unwrap();
        assert_eq!(a.model, ShrinkageModel::Kinetic);
        for v in [
            k.ld.total_pct,
            k.pd.total_pct,
            a.ld.total_pct,
            a.pd.total_pct,
        ] {
            assert!(v.is_finite(), "{rate} °C/min: {v}");
        }
        let rho = k.relative_density.unwrap();
        assert!(rho.is_finite() && rho <= 1.0 + 1e-12, "{rho}");
        for pt in k.curve.as_ref().unwrap() {
            assert!(pt.ld_pct.is_finite() && pt.pd_pct.is_finite());
        }
        k
    };
    let slow = predict(0.1);
    let fast = predict(100.0);
    assert!(
        slow.ld.total_pct > fast.ld.total_pct && slow.pd.total_pct > fast.pd.total_pct,
        "slow {} / {} vs fast {} / {}",
        slow.ld.total_pct,
        slow.pd.total_pct,
        fast.ld.total_pct,
        fast.pd.total_pct
    );
}

// ------------------------------------------------------------------------------------------
// DEM
// ------------------------------------------------------------------------------------------

fn sphere(dp_mm: f64) -> BodyTemplate {
    let s = Shape::build(ShapeKind::Sphere, 1.0, dp_mm).unwrap();
    BodyTemplate::from_shape(&s, 1000.0, Resolution::Standard).unwrap()
}

fn floor() -> Wall {
    Wall::Plane {
        point_m: Vec3::zeros(),
        normal: Vec3::z(),
        velocity_m_per_s: Vec3::zeros(),
    }
}

fn sim_params(law: ContactLaw, dt: f64, g: f64) -> SimParams {
    SimParams {
        law,
        dt_s: dt,
        gravity_m_per_s2: Vec3::new(0.0, 0.0, -g),
        integrator: Integrator::Verlet,
        skin_m: 1e-3,
        blowup_overlap_fraction: BLOWUP_OVERLAP_FRACTION,
        merge_contacts: true,
        dashpot_velocity: Default::default(),
    }
}

/// Drops a sphere 0.3 m onto the floor and returns the restitution of its first bounce from the
/// apex of the rebound, `e = sqrt(h_rebound / h_drop)` (exact in free flight, and free of the
/// half-step offset of the leapfrog velocities), checking on every step that kinetic +
/// potential energy never exceeds what was put in.
fn bounce(law: ContactLaw, dt: f64) -> f64 {
    let t = sphere(11.19);
    let r = t.capsules[0].radius_m;
    let drop_m = 0.3;
    let mut sim = Sim::new(sim_params(law, dt, 9.81), vec![t], vec![floor()]).unwrap();
    sim.add_body(
        0,
        1.0,
        Vec3::new(0.0, 0.0, r + drop_m),
        Quat::IDENTITY,
        Vec3::zeros(),
        Vec3::zeros(),
    )
    .unwrap();
    let mut touched = false;
    let mut apex = f64::NEG_INFINITY;
    loop {
        sim.step().unwrap();
        sim.check_energy(1e-3).unwrap();
        let (z, vz) = (sim.position(0).z, sim.velocity(0).z);
        assert!(z.is_finite() && vz.is_finite());
        touched |= z < r;
        if touched && z > r {
            if z < apex {
                return ((apex - r) / drop_m).sqrt();
            }
            apex = z;
        }
        assert!(sim.time_s() < 2.0, "no bounce");
    }
}

/// The time-step limit of a scene whose lightest body is `t`, from the library's own check.
fn dt_limit_s(law: ContactLaw, t: &BodyTemplate, integrator: Integrator) -> f64 {
    let mut cfg = SceneConfig::spec(SceneKind::Pour);
    cfg.contact.damping = aggfab::dem::scene::Damping::EtaN(law.eta_n);
    cfg.contact.kn_n_per_m = law.kn_n_per_m;
    cfg.particles.polydispersity = 0.0;
    cfg.time.integrator = integrator;
    cfg.time.dt_s = Some(1e-12); // any step below the limit: only the limit is wanted
    time_step(&cfg, &BodySpec::single(t.clone(), 1))
        .unwrap()
        .dt_stable_max_s
}

/// e = 0.99 and the least restitution the floored law has (0.1355 at ηn = 0.999; e = 0.01
/// cannot be asked of it and is refused, see below), at time steps from tcol/100 to just below
/// the stability limit: the run stays finite and never holds more energy than the drop put
/// in; the bounce gives e back to 3 % at tcol/100 (the restitution of a contact resolved in 10
/// steps or fewer is only bounded, not accurate, near the limit: e within [0, 1]).
#[test]
fn restitution_extremes_at_time_steps_up_to_the_stability_limit() {
    let t = sphere(11.19);
    for eta in [eta_for_restitution_clamped(0.99), ETA_N_MAX] {
        let law = ContactLaw {
            eta_n: eta,
            ..ContactLaw::SPEC_POUR
        };
        let e_want = restitution_clamped(eta);
        // The undamped collision time of the sphere on the floor: at ηn = 0.999 SPEC's damped
        // tcol is 22× longer, and tcol/100 of it would not resolve the contact.
        let tcol = ContactLaw { eta_n: 0.0, ..law }.tcol_s(t.mass_kg);
        let limit = dt_limit_s(law, &t, Integrator::Verlet);
        for dt in [tcol / 100.0, tcol / 20.0, 0.99 * limit] {
            let e = bounce(law, dt);
            assert!(
                (0.0..=1.0).contains(&e),
                "e {e_want:.4}, dt {dt:.3e} s (limit {limit:.3e} s): measured {e:.4}"
            );
            if dt <= tcol / 100.0 {
                // The dashpot's force jumps to c·v at first touch; resolving that jump is a
                // first-order error, ~ω0·dt ≈ 3 % at ηn = 0.999 (measured 0.1323 vs 0.1355),
                // 1e-4 at e = 0.99.
                assert!(
                    (e / e_want - 1.0).abs() < 0.03,
                    "e {e_want:.4} at tcol/100: measured {e:.4}"
                );
            }
        }
    }
    // e = 0.01 in a scene profile: refused, with the least restitution named.
    let err = SceneConfig::parse("[contact]\nrestitution = 0.01\n", "low.toml", None).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    let msg = err.to_string();
    assert!(
        msg.contains("restitution") && msg.contains("0.1355"),
        "{msg}"
    );
    // e = 0.99 and the least one are accepted and solved for ηn.
    for e in [0.99, 0.1356] {
        let cfg = SceneConfig::parse(&format!("[contact]\nrestitution = {e}\n"), "ok.toml", None)
            .unwrap();
        assert!((cfg.law().restitution_effective() / e - 1.0).abs() < 1e-6);
    }
}

/// μ = 0 and μ = 2: a sphere sliding on the floor without spin. Without friction it slides on
/// for ever (speed and energy unchanged to round-off); with μ = 2 it sticks and rolls at 5/7 of
/// its speed, the analytic answer (angular momentum about the contact point is conserved for a
/// solid sphere, I = 2/5 m r²), and loses 2/7 of its kinetic energy, never more than it had.
#[test]
fn friction_0_and_2_slide_and_roll_as_the_analytic_sphere() {
    let t = sphere(11.19);
    let r = t.capsules[0].radius_m;
    let m = t.mass_kg;
    let v0 = 0.5;
    for mu in [0.0, 2.0] {
        let law = ContactLaw {
            mu,
            mu_wall: mu,
            ..ContactLaw::SPEC_POUR
        };
        let dt = law.tcol_s(m) / 50.0;
        let mut sim = Sim::new(sim_params(law, dt, 9.81), vec![t.clone()], vec![floor()]).unwrap();
        sim.add_body(
            0,
            1.0,
            Vec3::new(0.0, 0.0, r),
            Quat::IDENTITY,
            Vec3::new(v0, 0.0, 0.0),
            Vec3::zeros(),
        )
        .unwrap();
        let ke0 = 0.5 * m * v0 * v0;
        let steps = (0.3 / dt) as usize;
        for _ in 0..steps {
            sim.step().unwrap();
            sim.check_energy(1e-3).unwrap();
        }
        let v = sim.velocity(0);
        let w = sim.angular_velocity(0);
        assert!(v.iter().chain(w.iter()).all(|c| c.is_finite()));
        let ke = sim.kinetic_energy_j();
        if mu == 0.0 {
            assert!((v.x / v0 - 1.0).abs() < 1e-9, "μ 0: v {}", v.x);
            assert!(w.norm() < 1e-9, "μ 0: spun up to {w:?}");
            assert!((ke / ke0 - 1.0).abs() < 1e-3, "μ 0: KE {ke} vs {ke0}");
        } else {
            assert!(
                (v.x / (5.0 / 7.0 * v0) - 1.0).abs() < 0.02,
                "μ 2: v {}",
                v.x
            );
            // Rolling without slipping: ω_y r = v_x (spin about +y for motion along +x).
            assert!((w.y * r / v.x - 1.0).abs() < 0.02, "μ 2: ω {w:?}");
            assert!(
                ke <= ke0 && (ke / ke0 - 5.0 / 7.0).abs() < 0.02,
                "μ 2: KE ratio {}",
                ke / ke0
            );
        }
    }
}

/// A small heap at the extremes together (least / highest restitution × μ 0 / 2) at a time step
/// just below the limit: every step finite, energy never above the input, overlaps small, no
/// body lost through the walls, the number of bodies and their mass unchanged.
#[test]
fn heaps_at_the_contact_extremes_stay_bounded() {
    let template = {
        let s = Shape::build(ShapeKind::Tetrapod, 2.0, 4.0).unwrap();
        BodyTemplate::from_shape(&s, 1000.0, Resolution::Coarse).unwrap()
    };
    let rb = template.bounding_radius_m;
    let pitch = 2.05 * rb;
    let radius_m = 3.0 * pitch;
    for (eta, mu) in [
        (ETA_N_MAX, 0.0),
        (ETA_N_MAX, 2.0),
        (eta_for_restitution_clamped(0.99), 0.0),
        (eta_for_restitution_clamped(0.99), 2.0),
    ] {
        let law = ContactLaw {
            eta_n: eta,
            mu,
            mu_wall: mu,
            ..ContactLaw::SPEC_POUR
        };
        let dt = 0.99 * dt_limit_s(law, &template, Integrator::Verlet);
        let walls = vec![
            floor(),
            Wall::Cylinder {
                center_x_m: 0.0,
                center_y_m: 0.0,
                radius_m,
            },
        ];
        let mut sim = Sim::new(sim_params(law, dt, 9.81), vec![template.clone()], walls).unwrap();
        for k in 0..27 {
            let (i, j, l) = (k % 3, (k / 3) % 3, k / 9);
            let x = Vec3::new(
                pitch * (i as f64 - 1.0),
                pitch * (j as f64 - 1.0),
                rb * 1.05 + pitch * l as f64,
            );
            let q = Quat::uniform((k as f64 * 0.618) % 1.0, 0.3, 0.9);
            sim.add_body(0, 1.0, x, q, Vec3::new(0.2, -0.1, -0.5), Vec3::zeros())
                .unwrap();
        }
        let mass0: f64 = (0..sim.n_bodies()).map(|i| sim.mass(i)).sum();
        let steps = (0.2 / dt) as usize;
        let what = format!("ηn {eta:.4}, μ {mu}, dt {dt:.2e} s");
        for _ in 0..steps {
            sim.step().unwrap_or_else(|err| panic!("{what}: {err}"));
            sim.check_energy(0.01)
                .unwrap_or_else(|err| panic!("{what}: {err}"));
        }
        assert_eq!(sim.n_bodies(), 27);
        let mass: f64 = (0..sim.n_bodies()).map(|i| sim.mass(i)).sum();
        assert_eq!(mass, mass0);
        assert!(
            sim.max_overlap_dp_run() < 0.1,
            "{what}: overlap {}",
            sim.max_overlap_dp_run()
        );
        for i in 0..sim.n_bodies() {
            let p = sim.position(i);
            let q = sim.orientation(i);
            assert!(p.iter().all(|c| c.is_finite()) && (q.norm() - 1.0).abs() < 1e-9);
            assert!(
                p.z > 0.0 && p.x.hypot(p.y) < radius_m,
                "{what}: body {i} at {p:?}"
            );
        }
    }
}

/// The scene refuses a time step just above the stability limit (exit 2, the limit named) and
/// accepts one just below it, for both integrators; tcol/100 is accepted.
#[test]
fn time_steps_just_above_the_stability_limit_are_refused() {
    let spec = BodySpec::single(sphere(11.19), 10);
    for integrator in [Integrator::Verlet, Integrator::Ab3] {
        let mut cfg = SceneConfig::spec(SceneKind::Pour);
        cfg.time.integrator = integrator;
        cfg.time.dt_s = None;
        let ts = time_step(&cfg, &spec).unwrap();
        let limit = ts.dt_stable_max_s;
        // The limit is the method's fraction of the undamped collision time (SPEC's tcol at
        // ηn = 0: damping lengthens tcol but does not stabilise an explicit step).
        let law = cfg.law();
        let tcol0 = ContactLaw { eta_n: 0.0, ..law }.tcol_s(0.5 * spec.templates[0].mass_kg);
        assert!(
            (limit / (integrator.stable_tcol_fraction() * tcol0) - 1.0).abs() < 1e-12,
            "{integrator:?}"
        );
        assert!(tcol0 < ts.tcol_s);
        for (factor, ok) in [
            (ts.tcol_s / 100.0 / limit, true),
            (0.999, true),
            (1.001, false),
        ] {
            cfg.time.dt_s = Some(factor * limit);
            match time_step(&cfg, &spec) {
                Ok(t) => {
                    assert!(ok, "{integrator:?}: dt {factor} × limit accepted");
                    assert!(t.dt_s.is_finite() && t.dt_s <= limit);
                }
                Err(e) => {
                    assert!(!ok, "{integrator:?}: dt {factor} × limit refused: {e}");
                    assert_eq!(e.exit_code(), 2);
                    assert!(e.to_string().contains("stability limit"), "{e}");
                }
            }
        }
    }
}
