//! `aggfab slice` at the command line: the broken-STL corpus (tests/corpus/stl), the output
//! path contract, flags and their bad values, --json.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn aggfab(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn corpus(sub: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus/stl")
        .join(sub);
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "stl"))
        .collect();
    v.sort();
    v
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

const CUBE: &str = "tests/corpus/stl/repaired/ascii-cube.stl";

#[test]
fn refused_corpus_exits_2_with_one_line_and_no_output() {
    let cases = corpus("refused");
    assert!(cases.len() >= 15, "{} cases", cases.len());
    for case in cases {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join(case.file_name().unwrap());
        std::fs::copy(&case, &input).unwrap();
        let out = aggfab(&["slice", input.to_str().unwrap()], dir.path());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {err}", case.display());
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{}: {err}",
            case.display()
        );
        assert!(err.starts_with("error: ") && err.contains("fix:"), "{err}");
        assert!(
            err.contains(input.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
        // nothing written: only the input remains (no .gcode, no temporary)
        assert_eq!(
            files_in(dir.path()),
            vec![input.file_name().unwrap().to_string_lossy().to_string()]
        );
    }
}

#[test]
fn repaired_corpus_slices_and_says_what_was_repaired() {
    for case in corpus("repaired") {
        let dir = tempfile::tempdir().unwrap();
        let out_path = dir.path().join("out.gcode");
        let out = aggfab(
            &[
                "slice",
                case.to_str().unwrap(),
                "-o",
                out_path.to_str().unwrap(),
                "--json",
            ],
            dir.path(),
        );
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            case.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        // the 10 mm cube after repair: 1000 mm³, 20 layers
        assert!((v["part_volume_mm3"].as_f64().unwrap() - 1000.0).abs() < 1e-3);
        assert_eq!(v["layers"], 20);
        // loops stitched across the repaired faces: 20 layers of a 9.4 mm square perimeter
        assert!((v["perimeter_mm"].as_f64().unwrap() - 20.0 * 4.0 * 9.4).abs() < 1e-3);
        let name = case.file_name().unwrap().to_string_lossy().to_string();
        let repairs = v["repairs"].as_array().unwrap();
        assert_eq!(
            repairs.is_empty(),
            name == "ascii-cube.stl",
            "{name}: {repairs:?}"
        );
        assert!(out_path.exists());
    }
}

#[test]
fn default_output_is_next_to_the_input_and_json_has_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("part.stl");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join(CUBE), &input).unwrap();
    let out = aggfab(&["slice", "part.stl", "--json"], dir.path());
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.path().join("part.gcode").exists());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "layers",
        "filament_mm",
        "extruded_volume_mm3",
        "print_time_s",
        "perimeter_mm",
        "infill_mm",
        "travel_mm",
        "per_layer",
        "wall_thickness",
        "solid_fraction",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["per_layer"][0]["infill_placed"], true);
    // Never over the input: -o naming the input is refused, the input untouched.
    let before = std::fs::read(&input).unwrap();
    let out = aggfab(&["slice", "part.stl", "-o", "./part.stl"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read(&input).unwrap(), before);
    // An input already named .gcode would have itself as the default output: refused.
    std::fs::copy(&input, dir.path().join("weird.gcode")).unwrap();
    let out = aggfab(&["slice", "weird.gcode"], dir.path());
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn flags_override_the_profile_and_bad_values_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cube = Path::new(env!("CARGO_MANIFEST_DIR")).join(CUBE);
    let c = cube.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut a = vec!["slice", c, "-o", "o.gcode", "--json"];
        a.extend_from_slice(extra);
        aggfab(&a, dir.path())
    };
    let out = run(&[
        "--layer-height",
        "0.25",
        "--infill",
        "0",
        "--perimeters",
        "2",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["layers"], 40, "ceil(10 / 0.25)");
    assert_eq!(v["infill_mm"], 0.0);
    // two perimeters of a 10 mm square: 4·(10 − 0.6) + 4·(10 − 1.8) = 70.4 mm per layer
    // (to 1e-3 mm: f32 STL coordinates and i_overlay's integer grid)
    assert!((v["perimeter_mm"].as_f64().unwrap() - 40.0 * 70.4).abs() < 1e-3);
    for bad in [
        &["--layer-height", "0.8"][..],
        &["--layer-height", "0"],
        &["--layer-height", "-0.2"],
        &["--layer-height", "nan"],
        &["--infill", "1.5"],
        &["--infill", "-0.1"],
        &["--perimeters", "-1"],
    ] {
        let _ = std::fs::remove_file(dir.path().join("o.gcode"));
        let out = run(bad);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!dir.path().join("o.gcode").exists());
    }
    // A profile with an unknown [print] key is refused, naming the file; other sections pass.
    std::fs::write(
        dir.path().join("p.toml"),
        "[feedstock]\nanything = 1\n[print]\nlayer_hieght_mm = 0.3\n",
    )
    .unwrap();
    let out = run(&["--profile", "p.toml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("p.toml") && err.contains("layer_hieght_mm"),
        "{err}"
    );
    std::fs::write(
        dir.path().join("q.toml"),
        "[debinding]\nx = 1\n[print]\nlayer_height_mm = 0.4\nfirst_layer_height_mm = 0.4\n",
    )
    .unwrap();
    let out = run(&["--profile", "q.toml"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["layers"], 25, "ceil(10 / 0.4)");
    // the shipped profiles load as --profile files too
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = run(&[
        "--profile",
        root.join("profiles/printer/k8200-0.6.toml")
            .to_str()
            .unwrap(),
        "--profile",
        root.join("profiles/material/alumina-eva-50.toml")
            .to_str()
            .unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
