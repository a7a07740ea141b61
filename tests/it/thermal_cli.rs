//! The `aggfab thermal` / `aggfab compensate` command lines: the JSON contract, the output files,
//! and every bad-input case of tests/corpus/thermal/ (exit 2, one line naming the file and
//! field, no output file, no panic).

use std::path::{Path, PathBuf};
use std::process::Command;

fn aggfab(args: &[&str], dir: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run aggfab");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn thermal_json_has_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = aggfab(&["thermal", "--infill", "0", "--json"], dir.path());
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "mass_loss_partial_debind_pct",
        "mass_loss_total_pct",
        "shrinkage_ld_pct",
        "shrinkage_pd_pct",
        "shrinkage_ld_sd_pct",
        "shrinkage_pd_sd_pct",
        "peak_mass_loss_rate_pct_per_min",
        "defect_risk",
        "shrinkage_model",
    ] {
        assert!(
            v.get(key).is_some_and(|x| !x.is_null()),
            "missing {key}: {out}"
        );
    }
    // Issue 13's contract: which model ran and why; the residual distortion is there, null for
    // a part given by numbers (no shape to distort).
    assert!(
        v["shrinkage_model"]
            .as_str()
            .unwrap()
            .starts_with("empirical (auto)"),
        "{}",
        v["shrinkage_model"]
    );
    assert!(v.get("residual_distortion_mm").is_some_and(|x| x.is_null()));
    // Hollow walls in the optimised program: SPEC §3 values, within one SD.
    let partial = v["mass_loss_partial_debind_pct"].as_f64().unwrap();
    assert!((partial - 4.7).abs() < 0.3, "{partial}");
    assert_eq!(v["defect_risk"], "low");
    assert!((v["shrinkage_ld_pct"].as_f64().unwrap() - 17.2).abs() < 0.5);
}

#[test]
fn thermal_writes_csv_and_svg_and_refuses_other_plot_formats() {
    let dir = tempfile::tempdir().unwrap();
    let tga = repo().join("profiles/furnace/tga-5c-per-min.toml");
    let (code, _, err) = aggfab(
        &[
            "thermal",
            "--infill",
            "1",
            "--program",
            tga.to_str().unwrap(),
            "--csv",
            "c.csv",
            "--plot",
            "p.svg",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(dir.path().join("c.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_min,temp_c,mass_loss_pct,mass_loss_rate_pct_per_min,shrinkage_ld_pct,shrinkage_pd_pct"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // 5 °C/min to 600 °C: 115 min, sampled every 30 s.
    assert!((rows.last().unwrap()[0] - 115.0).abs() < 1e-6 && rows.len() > 200);
    assert!((rows.last().unwrap()[1] - 600.0).abs() < 1e-6);
    let svg = std::fs::read_to_string(dir.path().join("p.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("mass loss") && svg.contains("PD"));
    let (code, _, err) = aggfab(&["thermal", "--plot", "p.png"], dir.path());
    assert_eq!(code, 2);
    assert!(err.contains(".svg"), "{err}");
    assert!(!dir.path().join("p.png").exists());
}

#[test]
fn corpus_cases_fail_cleanly() {
    let corpus = repo().join("tests/corpus/thermal");
    let readme = std::fs::read_to_string(corpus.join("README.md")).unwrap();
    let mut n = 0;
    for line in readme.lines().filter(|l| l.starts_with("- `")) {
        let parts: Vec<&str> = line.split(" — ").collect();
        assert_eq!(parts.len(), 4, "README line format: {line}");
        let file = parts[0].trim_start_matches("- `").trim_end_matches('`');
        let flag = parts[1].trim_matches('`');
        let fragment = parts[3].trim_matches('`');
        let path = corpus.join(file);
        assert!(path.exists(), "{file} listed but missing");
        let dir = tempfile::tempdir().unwrap();
        let (code, out, err) = aggfab(
            &[
                "thermal",
                flag,
                path.to_str().unwrap(),
                "--csv",
                "o.csv",
                "--plot",
                "o.svg",
                "--json",
            ],
            dir.path(),
        );
        assert_eq!(code, 2, "{file}: exit {code}, stderr {err}");
        assert!(out.is_empty(), "{file}: printed {out}");
        assert_eq!(err.trim_end().lines().count(), 1, "{file}: {err}");
        assert!(
            err.contains(file),
            "{file}: message does not name the file: {err}"
        );
        assert!(err.contains(fragment), "{file}: no '{fragment}' in {err}");
        assert!(err.contains("fix:"), "{file}: no fix in {err}");
        assert!(!err.contains("panic"), "{file}: {err}");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "{file}: wrote a file"
        );
        if flag == "--program" {
            let (code, _, err) = aggfab(
                &[
                    "compensate",
                    "nonexistent.stl",
                    "--shrinkage-model",
                    "kinetic",
                    "--program",
                    path.to_str().unwrap(),
                ],
                dir.path(),
            );
            assert_eq!(code, 2, "{file} (compensate): {err}");
        }
        n += 1;
    }
    // Every fixture is documented.
    let files = std::fs::read_dir(&corpus)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "toml")
        })
        .count();
    assert_eq!(n, files, "README and corpus disagree");
    assert!(n >= 20);
}

#[test]
fn bad_flags_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    for (args, fragment) in [
        (vec!["thermal", "--infill", "1.5"], "--infill"),
        (vec!["thermal", "--infill", "NaN"], "--infill"),
        (
            vec!["thermal", "--infill", "0", "--wall-mm", "-1"],
            "thickness_mm",
        ),
        (vec!["thermal", "--wall-mm", "0.6"], "--wall-mm"),
        (vec!["thermal", "--fidelity", "exact"], "fidelity"),
        (vec!["thermal", "--program", "missing.toml"], "missing.toml"),
    ] {
        let (code, _, err) = aggfab(&args, dir.path());
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(fragment), "{args:?}: {err}");
    }
}

#[test]
fn compensate_cli_round_trip_default_name_and_no_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = aggfab(
        &[
            "shape",
            "tetrahedron",
            "--dp",
            "3",
            "--edge",
            "20",
            "--resolution",
            "coarse",
            "-o",
            "tetra.stl",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    // Affine mode (fast numerics: 1.5 mm strain-field cells): the print is the nominal part
    // scaled by the two factors.
    let (code, out, err) = aggfab(
        &[
            "compensate",
            "tetra.stl",
            "--mode",
            "affine",
            "--fidelity",
            "fast",
            "--json",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "scale_ld",
        "scale_pd",
        "predicted_sintered_bbox_mm",
        "nominal_bbox_mm",
        "shrinkage_model",
        "residual_distortion_mm",
        "mode",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["mode"], "affine");
    assert!(
        v["shrinkage_model"]
            .as_str()
            .unwrap()
            .starts_with("empirical (auto)"),
        "{}",
        v["shrinkage_model"]
    );
    // The local strains differ between the hollow rods and the infilled ring: a uniform scale
    // leaves a residual (docs/thermal.md: ~0.05 mm on this part), and it is reported.
    let residual_affine = v["residual_distortion_mm"].as_f64().unwrap();
    assert!(
        residual_affine > 0.01 && residual_affine < 0.5,
        "{residual_affine}"
    );
    let out_path = dir.path().join("tetra-compensated.stl");
    assert!(out_path.exists());
    // Re-measure the written file: its bbox is the nominal one scaled by the factors.
    let comp = aggfab::geometry::Mesh::from_soup(
        &aggfab::geometry::stl::read_stl_file(&out_path)
            .unwrap()
            .triangles,
    );
    let (lo, hi) = comp.aabb().unwrap();
    let nominal: Vec<f64> = v["nominal_bbox_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let sl = v["scale_ld"].as_f64().unwrap();
    let sp = v["scale_pd"].as_f64().unwrap();
    let got = [hi.x - lo.x, hi.y - lo.y, hi.z - lo.z];
    for (k, f) in [sl, sl, sp].into_iter().enumerate() {
        assert!((got[k] / (nominal[k] * f) - 1.0).abs() < 1e-5, "axis {k}");
        // The affine print, re-sliced and solved on its own, sinters to the nominal box up to
        // its residual distortion (an extent moves by at most twice the largest surface
        // deviation; measured: 0.023 mm on PD against a residual of ~0.05 mm).
        let pred = v["predicted_sintered_bbox_mm"][k].as_f64().unwrap();
        assert!(
            (pred - nominal[k]).abs() <= 2.0 * residual_affine,
            "axis {k}: {pred} vs {}",
            nominal[k]
        );
    }
    // Never over the input, and bad --pd is an input error.
    let before = std::fs::read(dir.path().join("tetra.stl")).unwrap();
    let (code, _, err) = aggfab(
        &["compensate", "tetra.stl", "-o", "./tetra.stl"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert_eq!(std::fs::read(dir.path().join("tetra.stl")).unwrap(), before);
    let (code, _, err) = aggfab(
        &["compensate", "tetra.stl", "--pd", "0,0,0", "-o", "x.stl"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--pd") && !dir.path().join("x.stl").exists());
    std::fs::write(
        dir.path().join("broken.stl"),
        b"solid x\nfacet normal 0 0 1\n",
    )
    .unwrap();
    let (code, _, err) = aggfab(&["compensate", "broken.stl"], dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(!dir.path().join("broken-compensated.stl").exists());
}
