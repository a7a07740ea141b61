//! `aggfab flow` end to end: the JSON contract, the output files, and bad input refused with
//! the field and the fix (exit 2), never a panic or a half-written output.

use super::support::flow::{GAP_MM, PITCH_MM, sphere_packing, write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn aggfab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args(args)
        .output()
        .unwrap()
}

fn packing(dir: &Path) -> PathBuf {
    let p = dir.join("spheres.json");
    write(&sphere_packing(), &p);
    p
}

#[test]
fn json_carries_the_contract_keys_and_out_writes_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path());
    let before = std::fs::read(&p).unwrap();
    let out = dir.path().join("flow");
    let o = aggfab(&[
        "flow",
        p.to_str().unwrap(),
        "--fidelity",
        "fast",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "porosity",
        "tortuosity_geometric",
        "tortuosity_hydraulic",
        "permeability_m2",
        "permeability_carman_kozeny_m2",
        "dx_mm",
        "fluid_nodes",
        "iterations",
        "mlups",
        "wall_s",
    ] {
        let v = r[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} missing or not a number: {}", r[key]));
        assert!(v.is_finite() && v > 0.0, "{key} = {v}");
    }
    let eps = r["porosity"].as_f64().unwrap();
    assert!(eps > 0.3 && eps < 0.9, "porosity {eps}");
    // At fast, 4 cells per 8 mm sphere.
    assert!((r["dx_mm"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    assert!(r["tortuosity_hydraulic"].as_f64().unwrap() >= 1.0);
    for f in ["flow.json", "velocity_slice.svg", "flow_field.vtk"] {
        assert!(out.join(f).is_file(), "{f} written");
    }
    assert!(
        std::fs::read_to_string(out.join("velocity_slice.svg"))
            .unwrap()
            .contains("<svg")
    );
    let vtk = std::fs::read(out.join("flow_field.vtk")).unwrap();
    assert!(vtk.starts_with(b"# vtk DataFile Version 3.0"));
    let saved: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("flow.json")).unwrap()).unwrap();
    assert_eq!(saved["permeability_m2"], r["permeability_m2"]);
    assert_eq!(std::fs::read(&p).unwrap(), before, "the input is untouched");
    // Tortuosity only: no flow figures, the geometric ones are the same.
    let o = aggfab(&[
        "flow",
        p.to_str().unwrap(),
        "--fidelity",
        "fast",
        "--tortuosity-only",
        "--json",
    ]);
    let t: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(t["permeability_m2"].is_null());
    assert_eq!(t["tortuosity_geometric"], r["tortuosity_geometric"]);
    assert_eq!(t["porosity"], r["porosity"]);
}

/// Each bad input exits 2 with a message naming the flag (or the file) and the fix.
#[test]
fn bad_input_is_refused_with_the_field_and_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path());
    let ps = p.to_str().unwrap();
    let gap = format!("{},{}", GAP_MM[0] + 0.5, GAP_MM[1] - 0.5);
    // A sphere of the lowest layer sits at about (0, 0, 4.4) mm with radius 4: a 2 mm box
    // about its centre is all solid.
    let inside = "-1,1,-1,1,3.5,5.5".to_string();
    let garbage = dir.path().join("garbage.json");
    std::fs::write(&garbage, b"{\"not\": \"a packing\"}").unwrap();
    let existing = dir.path().join("deck");
    std::fs::create_dir(&existing).unwrap();
    let cases: Vec<(Vec<String>, &[&str])> = vec![
        (
            vec!["--section-mm".into(), gap],
            &["holds no aggregate", "fix:"],
        ),
        (
            vec!["--box-mm".into(), inside, "--dx-mm".into(), "0.5".into()],
            &["fully solid", "fix:"],
        ),
        (
            vec!["--section-mm".into(), "500,600".into()],
            &["--section-mm", "outside the bed", "fix:"],
        ),
        (
            vec!["--box-mm".into(), "-30,30,-5,5,10,20".into()],
            &["--box-mm", "outside the container", "fix:"],
        ),
        (
            vec!["--dx-mm".into(), "20".into()],
            &[
                "--dx-mm",
                "larger than the smallest capsule diameter",
                "fix:",
            ],
        ),
        (vec!["--dx-mm".into(), "-1".into()], &["--dx-mm", "fix:"]),
        (
            vec![
                "--fidelity".into(),
                "fast".into(),
                "--max-iterations".into(),
                "10".into(),
            ],
            &["did not converge in 10 iterations", "flux residual", "fix:"],
        ),
        (
            vec!["--palabos-deck".into(), existing.to_str().unwrap().into()],
            &["exists", "fix:"],
        ),
        (vec!["--tau".into(), "0.5".into()], &["--tau", "fix:"]),
        (
            vec!["--section-mm".into(), "30,10".into()],
            &["--section-mm", "increasing", "fix:"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["flow", ps];
        args.extend(extra.iter().map(|s| s.as_str()));
        let o = aggfab(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{extra:?}: '{n}' not in: {err}");
        }
        assert!(!err.contains("panic"), "{err}");
    }
    assert_eq!(
        std::fs::read_dir(&existing).unwrap().count(),
        0,
        "nothing written into the existing deck directory"
    );
    let o = aggfab(&["flow", garbage.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not a packing"));
    let _ = PITCH_MM;
}
