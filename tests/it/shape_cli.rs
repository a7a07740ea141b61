//! `aggfab shape` through the real binary: the CLI contract of issue 2 and SPEC §1's reference
//! rows.

use std::path::Path;
use std::process::{Command, Output};

fn aggfab(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run aggfab")
}

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

#[test]
fn reference_rows_of_spec_section_1() {
    let dir = tempfile::tempdir().unwrap();
    // Tetrapod AR 4.5 at 733 mm³: dp ≈ 4.00 mm (within 1 %), Ψ ≈ 0.53 (within 0.01).
    let v = json(&aggfab(
        &[
            "shape", "tetrapod", "--ar", "4.5", "--volume", "733", "--json",
        ],
        dir.path(),
    ));
    let dp = v["dp_mm"].as_f64().unwrap();
    assert!((dp / 4.00 - 1.0).abs() < 0.01, "dp {dp}");
    assert!((v["sphericity"].as_f64().unwrap() - 0.53).abs() < 0.01);
    assert!((v["volume_mm3"].as_f64().unwrap() / 733.0 - 1.0).abs() < 1e-6);
    // Star, L/dp 3 tip to tip: Ψ ≈ 0.70 (within 0.01).
    let v = json(&aggfab(
        &["shape", "star", "--ar", "3", "--volume", "733", "--json"],
        dir.path(),
    ));
    assert!((v["sphericity"].as_f64().unwrap() - 0.70).abs() < 0.01);
    // Sphericity → AR: the inverse of the row above.
    let v = json(&aggfab(
        &[
            "shape",
            "tetrapod",
            "--sphericity",
            "0.5267",
            "--volume",
            "733",
            "--json",
        ],
        dir.path(),
    ));
    assert!(
        (v["ar"].as_f64().unwrap() - 4.5).abs() < 0.01,
        "{}",
        v["ar"]
    );
}

#[test]
fn study_tetrahedron_exports_a_closed_stl_and_reports_every_field() {
    let dir = tempfile::tempdir().unwrap();
    let v = json(&aggfab(
        &[
            "shape",
            "tetrahedron",
            "--dp",
            "3",
            "--edge",
            "20",
            "-o",
            "tetra.stl",
            "--json",
        ],
        dir.path(),
    ));
    for key in [
        "kind",
        "ar",
        "dp_mm",
        "volume_mm3",
        "surface_mm2",
        "sphericity",
        "convexity",
        "hull_volume_mm3",
        "bbox_mm",
        "triangles",
        "com_mm",
        "inertia_mm5",
        "pd",
    ] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    assert_eq!(v["kind"], "tetrahedron");
    // SPEC §1: height 16.33 mm between axes, plus the 3 mm rod → 19.33 mm tall; PD = +z.
    assert!((v["bbox_mm"][2].as_f64().unwrap() - 19.33).abs() < 0.01);
    assert_eq!(v["pd"], serde_json::json!([0.0, 0.0, 1.0]));
    assert!((v["ar"].as_f64().unwrap() - (20.0 / 3.0 + 1.0)).abs() < 1e-9);
    let data = aggfab::geometry::stl::read_stl_file(&dir.path().join("tetra.stl")).unwrap();
    let mesh = aggfab::geometry::Mesh::from_soup(&data.triangles);
    assert!(mesh.topology().is_closed_manifold());
    assert_eq!(
        mesh.triangles.len() as u64,
        v["triangles"].as_u64().unwrap()
    );
    // The mesh is inscribed: slightly below the exact volume, within 2 % at standard.
    let exact = v["volume_mm3"].as_f64().unwrap();
    let mv = mesh.signed_volume_mm3();
    assert!(mv < exact && mv / exact > 0.98, "mesh {mv} vs {exact}");
}

#[test]
fn single_capsule_and_sphere_volumes_are_analytic() {
    let dir = tempfile::tempdir().unwrap();
    // Sphere dp 4: V = π·4³/6.
    let v = json(&aggfab(
        &["shape", "sphere", "--dp", "4", "--json"],
        dir.path(),
    ));
    let exact = std::f64::consts::PI * 64.0 / 6.0;
    assert!((v["volume_mm3"].as_f64().unwrap() / exact - 1.0).abs() < 1e-3);
    assert!((v["sphericity"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    // One capsule from a custom file: V = πr²ℓ + 4/3πr³ with r = 1, ℓ = 8.
    std::fs::write(
        dir.path().join("rod.json"),
        r#"{"capsules": [{"a_mm": [0,0,1], "b_mm": [8,0,1], "radius_mm": 1}]}"#,
    )
    .unwrap();
    let v = json(&aggfab(
        &["shape", "custom", "--capsules", "rod.json", "--json"],
        dir.path(),
    ));
    let exact = std::f64::consts::PI * 8.0 + 4.0 / 3.0 * std::f64::consts::PI;
    assert!((v["volume_mm3"].as_f64().unwrap() / exact - 1.0).abs() < 1e-3);
}

#[test]
fn bad_requests_exit_2_with_one_line_and_no_output_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("nan.json"),
        r#"{"capsules": [{"a_mm": [0,0,NaN], "b_mm": [1,0,0], "radius_mm": 1}]}"#,
    )
    .unwrap();
    std::fs::write(
        dir.path().join("zero.json"),
        r#"{"capsules": [{"a_mm": [0,0,0], "b_mm": [1,0,0], "radius_mm": 0}]}"#,
    )
    .unwrap();
    std::fs::write(
        dir.path().join("typo.json"),
        r#"{"capsules": [{"a_mm": [0,0,0], "b_mm": [1,0,0], "radius": 1}]}"#,
    )
    .unwrap();
    let cases: &[&[&str]] = &[
        &["shape", "tetrapod", "--ar", "0.5"],
        &["shape", "tetrapod", "--dp", "-3"],
        &["shape", "tetrapod", "--dp", "0"],
        &[
            "shape", "tetrapod", "--ar", "3", "--dp", "2", "--volume", "100",
        ],
        &[
            "shape",
            "tetrapod",
            "--sphericity",
            "0.05",
            "--volume",
            "733",
        ],
        &["shape", "tetrapod", "--sphericity", "1.5"],
        &["shape", "star", "--edge", "20"],
        &["shape", "sphere", "--ar", "3"],
        &["shape", "blob"],
        &["shape", "tetrapod", "--resolution", "ultra"],
        &["shape", "tetrapod", "--resolution", "-0.1"],
        &["shape", "tetrapod", "--ar", "nan"],
        &["shape", "custom"],
        &["shape", "custom", "--capsules", "missing.json"],
        &["shape", "custom", "--capsules", "nan.json"],
        &["shape", "custom", "--capsules", "zero.json"],
        &["shape", "custom", "--capsules", "typo.json"],
    ];
    for args in cases {
        let mut full: Vec<&str> = args.to_vec();
        full.extend(["-o", "out.stl"]);
        let out = aggfab(&full, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        let first = stderr.lines().next().unwrap_or("");
        assert!(
            first.starts_with("error:") && first.len() > 20,
            "{args:?}: {stderr}"
        );
        assert!(
            !dir.path().join("out.stl").exists(),
            "{args:?} left an output file"
        );
    }
}

#[test]
fn help_is_real() {
    let dir = tempfile::tempdir().unwrap();
    let out = aggfab(&["shape", "--help"], dir.path());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(text.contains("--sphericity") && text.contains("--edge") && text.contains("Examples"));
}

#[test]
fn a_reader_that_closes_the_pipe_early_is_not_a_panic() {
    // `aggfab shape ... | head -1`: the reader leaves before aggfab writes; the write fails
    // with a broken pipe, which must end the run quietly, not in a panic (exit 101).
    for args in [&["shape", "tetrapod", "--json"][..], &["shape", "star"][..]] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_aggfab"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    }
}

#[test]
fn the_same_request_gives_the_same_bits_in_every_process() {
    // Each process seeds its hash maps at random; no metric may depend on that. The hull's
    // edge sum once did: its last bits differed in 12 of 300 processes, so cached and fresh
    // pipeline stages could differ; 60 runs catch that with ~90 % probability.
    let outputs: Vec<Vec<u8>> = (0..60)
        .map(|_| {
            let o = std::process::Command::new(env!("CARGO_BIN_EXE_aggfab"))
                .args(["shape", "tetrapod", "--resolution", "coarse", "--json"])
                .output()
                .unwrap();
            assert!(o.status.success());
            o.stdout
        })
        .collect();
    assert!(
        outputs.windows(2).all(|w| w[0] == w[1]),
        "shape --json differs between runs"
    );
}
