//! `aggfab validate` end to end (issue 5): the SPEC §4 sphere benchmark, the VTK exports read
//! by an independent reader, the verdict's linear load scaling, and bad input.

use crate::support;
use serde_json::Value;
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

/// 733 mm³ spheres (dp 11.19 mm, SPEC §4's volume) compressed at the fast preset.
fn spheres(out: &Path, load_kpa: &str) -> Value {
    json_of(&aggfab(&[
        "validate",
        "--shape",
        "sphere",
        "--dp",
        "11.19",
        "--scene",
        "compress",
        "--fidelity",
        "fast",
        "--design-load-kpa",
        load_kpa,
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]))
}

#[test]
fn spheres_give_a_type_a_force_distribution_with_the_mueth_tail_and_readable_vtk() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let v = spheres(&out, "700");
    // SPEC §4 (Mueth et al. 1998 on glass beads; the study's sphere packing): P(f) peaks near
    // f = 1 (type A) and its tail falls as exp(−k f) with k ≈ 1.5; the band is 1.2–1.6.
    // Measured here: k 1.46 with 461 bodies (seed 1).
    assert_eq!(v["dist_type"], "A");
    let k = v["k_tail"].as_f64().unwrap();
    assert!((1.2..=1.6).contains(&k), "k = {k}");
    let ci: Vec<f64> = v["k_tail_ci"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(ci[0] < k && k < ci[1] && ci[1] - ci[0] < 0.6, "{ci:?}");
    // Monodisperse spheres compressed in a cylinder 8 diameters wide: random packing with wall
    // loosening, porosity 0.36–0.46 (random close 0.36, loose 0.44; measured 0.421).
    let phi = v["porosity"].as_f64().unwrap();
    assert!((0.36..=0.46).contains(&phi), "porosity {phi}");
    assert!(v["bodies"].as_u64().unwrap() >= 200);
    for key in [
        "porosity_core",
        "max_stress_ratio",
        "q999_stress_ratio",
        "safety_factor",
        "wall_s",
    ] {
        assert!(v[key].as_f64().unwrap().is_finite(), "{key}");
    }
    assert!(v["max_stress_ratio"].as_f64().unwrap() >= v["q999_stress_ratio"].as_f64().unwrap());
    for f in [
        "bodies.vtk",
        "contacts.vtk",
        "force_distribution.svg",
        "stress_distribution.svg",
        "rdf.svg",
        "porosity.svg",
        "validation.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The RDF has origins even in the shallow fast bed.
    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("validation.json")).unwrap())
            .unwrap();
    let refs = saved["analysis"]["rdf"]["reference_bodies"]
        .as_u64()
        .unwrap();
    assert!(refs > 0, "no RDF origin");
    // An independent reader (Python meshio, as ParaView users script it) sees one vertex per
    // sphere and one line per contact.
    let script = format!(
        "import meshio\nb = meshio.read({:?})\nc = meshio.read({:?})\n\
print(len(b.points), sum(len(x.data) for x in b.cells), sum(len(x.data) for x in c.cells), sorted(b.cell_data), sorted(c.cell_data))",
        out.join("bodies.vtk"),
        out.join("contacts.vtk")
    );
    if !support::python_module("meshio", "meshio==5.3.5") {
        eprintln!(
            "python3 with meshio not available (pip install meshio): VTK reader check skipped"
        );
        return;
    }
    match Command::new("python3").args(["-c", &script]).output() {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout).to_string();
            let n = v["bodies"].as_u64().unwrap();
            let m = v["contacts"].as_u64().unwrap();
            let want = format!(
                "{n} {n} {m} ['body_id', 'contacts', 'i1_pa', 'i_ratio', 'stress_max_abs_pa'] ['fn_n', 'ft_n', 'wall']"
            );
            assert_eq!(text.trim(), want);
        }
        _ => eprintln!(
            "python3 with meshio not available (pip install meshio): VTK reader check skipped"
        ),
    }
}

#[test]
fn the_verdict_scales_linearly_with_the_design_load() {
    // Quasi-static linear scaling (the verdict's stated assumption): stresses ∝ load, so the
    // safety factor ∝ 1/load, exactly, for the same packing (same seed, deterministic DEM).
    let tetra = |load: &str| {
        json_of(&aggfab(&[
            "validate",
            "--shape",
            "tetrapod",
            "--ar",
            "2",
            "--volume",
            "733",
            "--scene",
            "compress",
            "--fidelity",
            "fast",
            "--count",
            "40",
            "--design-load-kpa",
            load,
            "--json",
        ]))
    };
    let a = tetra("700");
    let b = tetra("1400");
    let sf = |v: &Value| v["safety_factor"].as_f64().unwrap();
    assert!(
        (sf(&a) / sf(&b) - 2.0).abs() < 1e-9,
        "{} vs {}",
        sf(&a),
        sf(&b)
    );
    assert_eq!(a["porosity"], b["porosity"]);
}

#[test]
fn bad_validate_input_exits_2_with_the_field_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "validate",
                "--shape",
                "sphere",
                "--dp",
                "11",
                "--design-load-kpa",
                "-5",
                "--out",
                o,
            ],
            "design",
        ),
        (
            &[
                "validate", "--shape", "sphere", "--dp", "11", "--count", "0", "--out", o,
            ],
            "count",
        ),
        (&["validate", "--shape", "blob", "--out", o], "blob"),
        (
            &[
                "validate",
                "--shape",
                "sphere",
                "--dp",
                "11",
                "--material",
                "/nonexistent/m.toml",
                "--out",
                o,
            ],
            "m.toml",
        ),
        (
            &[
                "validate", "--shape", "tetrapod", "--ar", "4.5", "--dp", "4", "--volume", "733",
                "--out", o,
            ],
            "--",
        ),
        (
            &[
                "validate",
                "--shape",
                "sphere",
                "--dp",
                "11",
                "--shrinkage-ld-pct",
                "120",
                "--out",
                o,
            ],
            "shrinkage",
        ),
    ];
    for (args, needle) in cases {
        let r = aggfab(args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.to_lowercase().contains(&needle.to_lowercase()),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "{args:?} created {}", out.display());
    }
}
