//! The thermal stage fed by the slicer (issue 3 "thickness from the slicer's output"): the part
//! sliced from an STL, or read back from aggfab's own G-code, gives the same furnace prediction.

use std::path::Path;
use std::process::Command;

fn aggfab(args: &[&str], dir: &Path) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null)
}

#[test]
fn sliced_part_and_its_gcode_give_the_same_prediction() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    aggfab(
        &[
            "shape",
            "tetrahedron",
            "--resolution",
            "coarse",
            "-o",
            "tetra.stl",
        ],
        d,
    );
    aggfab(&["slice", "tetra.stl", "-o", "tetra.gcode"], d);
    let from_stl = aggfab(
        &[
            "thermal",
            "--part",
            "tetra.stl",
            "--shrinkage-model",
            "empirical",
            "--json",
        ],
        d,
    );
    let from_gcode = aggfab(
        &[
            "thermal",
            "--gcode",
            "tetra.gcode",
            "--shrinkage-model",
            "empirical",
            "--json",
        ],
        d,
    );
    for key in [
        "mass_loss_partial_debind_pct",
        "mass_loss_total_pct",
        "defect_risk_index",
    ] {
        let (a, b) = (
            from_stl[key].as_f64().unwrap(),
            from_gcode[key].as_f64().unwrap(),
        );
        // The G-code carries the same measurements (JSON round-trips f64 exactly); the integrator
        // may differ in the last bits.
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1.0),
            "{key}: {a} vs {b}"
        );
    }
    // The shrinkages are box changes of the sintered shape: of the mesh's vertices from the STL,
    // of the region outlines (simplified in the G-code's region comments) from the G-code. The
    // same strain field, two point sets: the outlines reach the apex only layer by layer
    // (measured: LD 0.006, PD 0.085 points apart), far inside the calibration SD (~0.4 %).
    for key in ["shrinkage_ld_pct", "shrinkage_pd_pct"] {
        let (a, b) = (
            from_stl[key].as_f64().unwrap(),
            from_gcode[key].as_f64().unwrap(),
        );
        let sd = from_stl[&format!("{}_sd_pct", key.trim_end_matches("_pct"))]
            .as_f64()
            .unwrap();
        assert!((a - b).abs() < 0.25 * sd, "{key}: {a} vs {b} (SD {sd})");
    }
    // The study tetrahedron at 50 %: upright rods hollow, horizontal rods infilled, so the
    // partial-debinding loss lies between SPEC's 100 % (3.4 %) and hollow (4.5–4.9 %) cuboids.
    let loss = from_stl["mass_loss_partial_debind_pct"].as_f64().unwrap();
    assert!(loss > 3.2 && loss < 5.0, "{loss}");
    // A hollow print of the same part loses more than the 100 % infill one (thinner walls).
    let hollow = aggfab(
        &[
            "thermal",
            "--part",
            "tetra.stl",
            "--infill",
            "0",
            "--shrinkage-model",
            "empirical",
            "--json",
        ],
        d,
    );
    let full = aggfab(
        &[
            "thermal",
            "--part",
            "tetra.stl",
            "--infill",
            "1",
            "--shrinkage-model",
            "empirical",
            "--json",
        ],
        d,
    );
    assert!(
        hollow["mass_loss_partial_debind_pct"].as_f64().unwrap()
            > full["mass_loss_partial_debind_pct"].as_f64().unwrap()
    );
    // Compensation slices the part too: hollow prints shrink more, so they are scaled up more.
    let c_hollow = aggfab(
        &[
            "compensate",
            "tetra.stl",
            "--infill",
            "0",
            "-o",
            "h.stl",
            "--json",
        ],
        d,
    );
    let c_full = aggfab(
        &[
            "compensate",
            "tetra.stl",
            "--infill",
            "1",
            "-o",
            "f.stl",
            "--json",
        ],
        d,
    );
    assert!(c_hollow["scale_pd"].as_f64().unwrap() > c_full["scale_pd"].as_f64().unwrap());
}
