//! `aggfab run` end to end (issue 6): stages per goal, cache invalidation of exactly the
//! dependent stages, reuse after an interrupted run, and the report.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn aggfab(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn run(scene: &Path, out: &Path) -> Value {
    let o = aggfab(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        scene.parent().unwrap(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn names(v: &Value, key: &str) -> Vec<String> {
    v[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect()
}

/// A small scene: the study tetrahedron, a 60-body compression at the fast preset (30 bodies
/// are one sparse layer in the fast cylinder: the piston then stalls on a few columns).
fn scene_text(goals: &str, infill: f64, load_kpa: f64) -> String {
    format!(
        "goals = [{goals}]\nfidelity = \"fast\"\n[part]\nshape = \"tetrahedron\"\ndp_mm = 3.0\nedge_mm = 20.0\n\
[print]\ninfill = {infill}\n[packing]\nscene = \"compress\"\ncount = 60\n[verdict]\ndesign_load_kpa = {load_kpa}\n"
    )
}

#[test]
fn each_goal_runs_only_its_stages_and_writes_only_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &[&str], &[&str])] = &[
        ("\"stl\"", &["shape"], &["stl"]),
        ("\"gcode\"", &["shape", "slice"], &["gcode"]),
        (
            "\"thermal\"",
            &["shape", "slice", "thermal"],
            &["thermal_csv", "thermal_plot"],
        ),
        (
            "\"compensated_stl\"",
            &["shape", "slice", "thermal", "compensate"],
            &["compensated_stl"],
        ),
        // A compensated print sinters at nominal size: no slicer, no furnace for the verdict.
        // The verdict publishes the stress fields of its worst particles too (issue 12).
        (
            "\"verdict\"",
            &["shape", "sinter", "pack", "verdict"],
            &["bodies_vtk", "contacts_vtk", "worst_particles_vtk"],
        ),
        // The flow needs the packing only.
        (
            "\"permeability\"",
            &["shape", "sinter", "pack", "flow"],
            &["flow", "velocity_slice"],
        ),
    ];
    for (goals, stages, outputs) in cases {
        let scene = dir.path().join("scene.toml");
        std::fs::write(&scene, scene_text(goals, 0.5, 700.0)).unwrap();
        let out = dir.path().join(format!("out-{}", goals.replace('"', "")));
        let v = run(&scene, &out);
        assert_eq!(
            names(&v, "stages_run"),
            stages.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            "{goals}"
        );
        let published: Vec<String> = v["outputs"]
            .as_object()
            .unwrap()
            .keys()
            .filter(|k| *k != "summary")
            .cloned()
            .collect();
        assert_eq!(
            published,
            outputs.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            "{goals}"
        );
        for o in v["outputs"].as_object().unwrap().values() {
            assert!(Path::new(o.as_str().unwrap()).is_file());
        }
    }
}

#[test]
fn changing_one_input_reruns_exactly_its_dependents() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    let out = dir.path().join("out");
    let all = "\"stl\", \"gcode\", \"thermal\", \"compensated_stl\", \"verdict\", \"report\"";
    std::fs::write(&scene, scene_text(all, 0.5, 700.0)).unwrap();
    let first = run(&scene, &out);
    assert_eq!(names(&first, "stages_reused"), Vec::<String>::new());
    // Nothing changed: everything is reused.
    let again = run(&scene, &out);
    assert_eq!(names(&again, "stages_run"), Vec::<String>::new());
    // Only the design load: only the verdict (and the report that shows it).
    std::fs::write(&scene, scene_text(all, 0.5, 350.0)).unwrap();
    let load = run(&scene, &out);
    assert_eq!(names(&load, "stages_run"), ["verdict", "report"]);
    // The verdict is linear in the load: half the load, twice the safety factor.
    let sf = |v: &Value| v["figures"]["verdict"]["safety_factor"].as_f64().unwrap();
    assert!(
        (sf(&load) / sf(&first) - 2.0).abs() < 1e-9,
        "{} vs {}",
        sf(&load),
        sf(&first)
    );
    // Only the infill: the print and what follows from it; the compensated print's packing is
    // at nominal size and stays.
    std::fs::write(&scene, scene_text(all, 1.0, 350.0)).unwrap();
    let infill = run(&scene, &out);
    assert_eq!(
        names(&infill, "stages_run"),
        ["slice", "thermal", "compensate", "report"]
    );
    assert_eq!(
        names(&infill, "stages_reused"),
        ["shape", "sinter", "pack", "verdict"]
    );
    // The report is one self-contained page.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("Verdict") && !html.contains("src=\"http"));
    // Its compensation section shows the mode used and the predicted sintered part over the
    // nominal one (issue 13 "Report"; predistort is the scene default).
    assert!(html.contains("Compensation") && html.contains("predistort"));
    assert!(
        html.contains("Predicted sintered part against the nominal one"),
        "no sintered-vs-nominal overlay in the report"
    );
    // Superseded stage results are swept from the cache.
    let cached = std::fs::read_dir(out.join(".aggfab-cache"))
        .unwrap()
        .count();
    assert_eq!(cached, 8, "one directory per current stage");
}

#[test]
fn an_interrupted_run_keeps_finished_stages_and_resumes_from_them() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    let out = dir.path().join("out");
    // A packing large enough to be killed in the middle of.
    let text = scene_text("\"compensated_stl\", \"verdict\"", 0.5, 700.0)
        .replace("count = 60", "count = 400");
    std::fs::write(&scene, text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let cache = out.join(".aggfab-cache");
    let started = std::time::Instant::now();
    let finished = |prefix: &str| {
        std::fs::read_dir(&cache).map_or(false, |d| {
            d.flatten()
                .any(|e| e.file_name().to_string_lossy().starts_with(prefix))
        })
    };
    while !(finished("compensate-") && finished("sinter-")) {
        assert!(
            started.elapsed().as_secs() < 120,
            "the early stages did not finish"
        );
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = child.try_wait().unwrap().is_none();
    child.kill().ok();
    child.wait().ok();
    if !killed {
        eprintln!("the run finished before it could be killed; the resume check is trivial");
    }
    // The rerun (smaller packing, so the test stays quick) reuses the finished stages.
    let text = scene_text("\"compensated_stl\", \"verdict\"", 0.5, 700.0);
    std::fs::write(&scene, text).unwrap();
    let v = run(&scene, &out);
    let reused = names(&v, "stages_reused");
    for s in ["shape", "slice", "thermal", "compensate", "sinter"] {
        assert!(
            reused.contains(&s.to_string()),
            "{s} not reused: {reused:?}"
        );
    }
    assert!(names(&v, "stages_run").contains(&"pack".to_string()));
    // No temporary stage directory survives a completed run.
    let leftovers: Vec<_> = std::fs::read_dir(&cache)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn invalid_scenes_exit_2_naming_file_and_key_before_any_output() {
    // Issue 6: unknown goal, missing profile, contradictory parameters, unreadable STL.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("broken.stl"), "solid x\nfacet junk\n").unwrap();
    let cases = [
        ("goals = [\"stl\", \"fly\"]\n", "goals"),
        (
            "goals = [\"gcode\"]\n[part]\nshape = \"tetrapod\"\n[print]\nprinter = \"missing.toml\"\n",
            "missing.toml",
        ),
        (
            "goals = [\"stl\"]\n[part]\nshape = \"tetrapod\"\nar = 4.5\ndp_mm = 4.0\nvolume_mm3 = 733.0\n",
            "[part]",
        ),
        (
            "goals = [\"gcode\"]\n[part]\nstl = \"broken.stl\"\n",
            "broken.stl",
        ),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let scene = dir.path().join(format!("bad-{i}.toml"));
        std::fs::write(&scene, text).unwrap();
        let out = dir.path().join(format!("out-{i}"));
        let o = aggfab(
            &[
                "run",
                scene.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(
            err.contains(needle) && err.contains("fix:"),
            "{text}: {err}"
        );
        assert!(!out.exists(), "{text}: an output directory was made");
    }
}

#[test]
fn a_stage_computed_from_cached_inputs_equals_one_computed_from_fresh_inputs() {
    // The cache must not change results: the thermal stage reads the slice stats back from
    // JSON when the slice is reused, and has to get the very same bits (found by the kill test:
    // serde_json's default float parser can be 1 ulp off; the crate enables float_roundtrip).
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "goals = [\"thermal\"]\n[part]\nshape = \"tetrapod\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    run(&scene, &out);
    let cache = out.join(".aggfab-cache");
    let thermal = std::fs::read_dir(&cache)
        .unwrap()
        .flatten()
        .find(|e| e.file_name().to_string_lossy().starts_with("thermal-"))
        .unwrap()
        .path();
    // Bit for bit: a stage result records no wall-clock time.
    let read = |p: &std::path::Path| std::fs::read(p).unwrap();
    let fresh = read(&thermal.join("result.json"));
    std::fs::remove_dir_all(&thermal).unwrap();
    let v = run(&scene, &out);
    assert_eq!(names(&v, "stages_run"), ["thermal"]);
    assert!(
        read(&thermal.join("result.json")) == fresh,
        "thermal from the cached slice differs"
    );
}
