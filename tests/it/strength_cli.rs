//! `aggfab strength` and the strength verdict of `aggfab validate` end to end (issue 12): the
//! CLI contract's keys, a tetrapod pressed on its top against the closed form, the powder-bed
//! factor, and bad input (no Weibull data, m ≤ 0, no contacts, an unbalanced load set).

use crate::support;
use serde_json::{Value, json};
use std::f64::consts::PI;
use std::path::Path;
use std::process::{Command, Output};

fn aggfab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args(args)
        .output()
        .unwrap()
}

fn json_of(o: &Output) -> Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn write(dir: &Path, name: &str, v: &Value) -> String {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(v).unwrap()).unwrap();
    p.display().to_string()
}

/// The study tetrapod (AR 4.5, dp 4 mm) as `aggfab shape` builds it: resting on its three lower
/// tips, the fourth arm up. Loads: `f` down on the top tip, `f/3` up under each lower tip.
fn pressed_tetrapod(f: f64) -> (Value, f64, f64) {
    let (dp, ar) = (4.0f64, 4.5f64);
    let (r, axis) = (dp / 2.0, (ar - 1.0) * dp);
    let centre = [0.0, 0.0, axis / 3.0 + r];
    let s = 8f64.sqrt() / 3.0;
    let mut loads =
        vec![json!({"point_mm": [0.0, 0.0, centre[2] + axis + r], "force_n": [0.0, 0.0, -f]})];
    for az in [0.0f64, 120.0, 240.0] {
        let (c, sn) = (az.to_radians().cos(), az.to_radians().sin());
        let tip = [s * c * axis, s * sn * axis, centre[2] - axis / 3.0];
        loads.push(
            json!({"point_mm": [tip[0], tip[1], tip[2] - r], "force_n": [0.0, 0.0, f / 3.0]}),
        );
    }
    (Value::Array(loads), axis, dp)
}

#[test]
fn strength_of_a_tetrapod_pressed_on_its_top_is_the_arm_root_bending_stress() {
    // Each lower arm carries f/3 upwards at its tip: at the root (the joint at the centre) the
    // bending moment is (f/3)·ℓ_h with ℓ_h = (√8/3)·axis the arm's horizontal reach, and the
    // arm is compressed by (f/3)·(1/3) along its axis. Largest tension at the root's fibre:
    // 32 M/(π d³) − 4 (f/9)/(π d²) (SPEC §5's 32 F ℓ/(π dp³), with the axial part). The frame
    // model is exact for it.
    let dir = tempfile::tempdir().unwrap();
    let f = 30.0;
    let (loads, axis, d) = pressed_tetrapod(f);
    let path = write(dir.path(), "loads.json", &loads);
    let base = [
        "strength", "--shape", "tetrapod", "--ar", "4.5", "--dp", "4", "--loads", &path, "--json",
    ];
    let v = json_of(&aggfab(&base));
    for key in [
        "peak_tensile_stress_mpa",
        "peak_location_mm",
        "failure_probability",
        "residual_force_n",
        "model",
    ] {
        assert!(!v[key].is_null(), "{key} missing: {v}");
    }
    assert_eq!(v["model"], "frame");
    let m = f / 3.0 * 8f64.sqrt() / 3.0 * axis;
    let want = 32.0 * m / (PI * d * d * d) - 4.0 * (f / 9.0) / (PI * d * d);
    let peak = v["peak_tensile_stress_mpa"].as_f64().unwrap();
    assert!((peak / want - 1.0).abs() < 1e-6, "{peak} vs {want}");
    assert_eq!(v["peak_region"], "joint");
    let pf = v["failure_probability"].as_f64().unwrap();
    assert!(pf > 0.0 && pf < 1.0, "{pf}");
    let residual: f64 = v["residual_force_n"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap().abs())
        .sum();
    assert!(residual < 1e-9, "balanced set: {residual}");
    // The FE resolves the joint: the tension concentrates in the crotch between the arms, a
    // re-entrant edge (singular in linear elasticity, rounded at the mesh cell), so the FE peak
    // grows with refinement: 1.10× the frame's root value at dp/4, 1.63× at dp/6
    // (docs/strength.md).
    let mut paper: Vec<&str> = base.to_vec();
    paper.extend(["--fidelity", "paper", "--fe-cell-dp", "0.25"]);
    let fe = json_of(&aggfab(&paper));
    assert_eq!(fe["model"], "fe-quadratic");
    let fe_peak = fe["peak_tensile_stress_mpa"].as_f64().unwrap();
    assert!(
        fe_peak > 0.9 * want && fe_peak < 1.4 * want,
        "FE {fe_peak} vs frame {want}"
    );
}

#[test]
fn strength_refuses_bad_loads_and_profiles_with_the_field_and_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let (loads, _, _) = pressed_tetrapod(30.0);
    let ok = write(dir.path(), "ok.json", &loads);
    let run = |loads: &str, extra: &[&str]| {
        let mut a = vec![
            "strength", "--shape", "tetrapod", "--ar", "4.5", "--dp", "4", "--loads", loads,
            "--json",
        ];
        a.extend_from_slice(extra);
        aggfab(&a)
    };
    let fails = |o: &Output, needle: &str| {
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(needle) && e.contains("fix:"), "{needle}: {e}");
        assert!(o.stdout.is_empty());
    };
    // A particle with no contacts carries no stress: refused, not a silent P_f = 0.
    fails(
        &run(&write(dir.path(), "none.json", &json!([])), &[]),
        "no contact loads",
    );
    // An unbalanced set (one force alone) is refused...
    let one = write(
        dir.path(),
        "one.json",
        &json!([{"point_mm": [0.0, 0.0, 0.0], "force_n": [0.0, 0.0, -5.0]}]),
    );
    fails(&run(&one, &[]), "not in equilibrium");
    // ... or balanced by inertia relief on request, the residual reported.
    let v = json_of(&run(&one, &["--inertia-relief"]));
    assert!((v["residual_force_n"][2].as_f64().unwrap() + 5.0).abs() < 1e-12);
    assert!((v["imbalance"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    // Material profiles: the old one without Weibull data, and m ≤ 0.
    let profile = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/profiles/material/alumina-eva-50.toml"
    ))
    .unwrap();
    let old = profile.replace("weibull_modulus = 10.0\n", "");
    let p = dir.path().join("old.toml");
    std::fs::write(&p, old).unwrap();
    fails(
        &run(&ok, &["--material", p.to_str().unwrap()]),
        "no Weibull data",
    );
    for m in ["0.0", "-2.0"] {
        let p = dir.path().join("m.toml");
        std::fs::write(
            &p,
            profile.replace("weibull_modulus = 10.0", &format!("weibull_modulus = {m}")),
        )
        .unwrap();
        fails(
            &run(&ok, &["--material", p.to_str().unwrap()]),
            "weibull_modulus",
        );
    }
    let p = dir.path().join("legacy.toml");
    std::fs::write(
        &p,
        profile.replace(
            "allowed_broken_fraction = 0.001",
            "allowed_broken_fraction = 0.001\nrequired_safety_factor = 1.0",
        ),
    )
    .unwrap();
    fails(
        &run(&ok, &["--material", p.to_str().unwrap()]),
        "required_safety_factor",
    );
}

fn validate(extra: &[&str]) -> Value {
    let mut a = vec![
        "validate",
        "--shape",
        "tetrapod",
        "--ar",
        "4.5",
        "--volume",
        "733",
        "--scene",
        "compress",
        "--fidelity",
        "fast",
        // 80: sparser beds put the deepest contact at the piston's 0.20 dp guard (40 bodies:
        // 0.201 dp; 60: 0.188 dp with the merge of sessions ≤ 13, over 0.20 with the
        // continuous one), where any change to the contact model tips them over; 80 give
        // 0.132 dp and 0.109 dp.
        "--count",
        "80",
        "--design-load-kpa",
        "700",
        "--json",
    ];
    a.extend_from_slice(extra);
    json_of(&aggfab(&a))
}

#[test]
fn validate_carries_the_strength_verdict_and_the_powder_bed_moves_it_as_the_profile_says() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let v = validate(&["--out", out.to_str().unwrap()]);
    assert!(out.join("broken_fraction.svg").is_file());
    worst_vtk_is_readable(&out.join("worst_particles.vtk"), 10);
    for key in [
        "strength_model",
        "broken_fraction",
        "load_at_0p1pct_broken_kpa",
        "load_at_1pct_broken_kpa",
        "pass",
        "worst_particles",
    ] {
        assert!(!v[key].is_null(), "{key} missing");
    }
    assert_eq!(v["strength_model"], "fast");
    let w = v["worst_particles"].as_array().unwrap();
    assert_eq!(w.len(), 10);
    let pf: Vec<f64> = w
        .iter()
        .map(|p| p["failure_probability"].as_f64().unwrap())
        .collect();
    assert!(pf.windows(2).all(|x| x[0] >= x[1]), "worst first: {pf:?}");
    for p in w {
        for key in [
            "body",
            "peak_tensile_stress_mpa",
            "averaged_stress_mpa",
            "failure_probability",
        ] {
            assert!(!p[key].is_null(), "{key}");
        }
    }
    // SPEC §5: for the study tetrapod the local peak at an arm root is about 100× the averaged
    // stress; the worst particles here are 20–100× (their loads are not all at the tips).
    let ratio = w[0]["peak_tensile_stress_mpa"].as_f64().unwrap()
        / w[0]["averaged_stress_mpa"].as_f64().unwrap();
    assert!(ratio > 10.0, "peak / averaged = {ratio}");
    let broken = v["broken_fraction"].as_f64().unwrap();
    assert_eq!(
        v["pass"].as_bool().unwrap(),
        broken < v["verdict"]["allowed_broken_fraction"].as_f64().unwrap()
    );
    // Powder-bed debinding: σ0 × 2 (the profile's powder_bed_factor). Every particle's risk
    // falls by 2^m, so the load at which 0.1 % break doubles exactly, and the broken share falls.
    let bed = validate(&["--powder-bed"]);
    let l = |v: &Value| v["load_at_0p1pct_broken_kpa"].as_f64().unwrap();
    assert!(
        (l(&bed) / l(&v) - 2.0).abs() < 1e-6,
        "{} vs {}",
        l(&bed),
        l(&v)
    );
    assert!(bed["broken_fraction"].as_f64().unwrap() < broken);
    assert_eq!(bed["porosity"], v["porosity"], "same packing");
}

/// The worst particles' VTK, read by an independent reader (meshio, as ParaView users script
/// it): the stress field of each of the `bodies` particles, with its body id.
fn worst_vtk_is_readable(path: &Path, bodies: usize) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains("max_principal_stress_mpa") && text.contains("body_id"));
    if !support::python_module("meshio", "meshio==5.3.5") {
        eprintln!("python3 with meshio not available: VTK reader check skipped");
        return;
    }
    let script = format!(
        "import meshio, numpy\nm = meshio.read({path:?})\nb = numpy.concatenate([x.ravel() for x in m.cell_data['body_id']])\ns = numpy.concatenate([x.ravel() for x in m.cell_data['max_principal_stress_mpa']])\nprint(len(set(b.tolist())), int(numpy.isfinite(s).all()), float(s.max()) > 0)"
    );
    let o = Command::new("python3")
        .args(["-c", &script])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "meshio refused the file: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        format!("{bodies} 1 True")
    );
}
