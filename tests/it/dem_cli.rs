//! `aggfab pack` end to end: JSON contract, bad input (tests/corpus/dem), kill + resume.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn aggfab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_aggfab"))
}

const CORPUS: &[(&str, &str)] = &[
    ("negative_dt.toml", "[time] dt_s"),
    ("unstable_dt.toml", "stability limit"),
    ("wrong_type.toml", "kn_n_per_m"),
    ("unknown_key.toml", "kn"),
    ("nan_friction.toml", "mu"),
    ("unknown_section.toml", "pouring"),
    ("eta_and_restitution.toml", "restitution"),
    ("truncated.toml", "line"),
    ("compress_section_in_pour.toml", "[compress]"),
    ("zero_density.toml", "density_kg_per_m3"),
    ("infinite_gravity.toml", "gravity_m_per_s2"),
    ("overdamped.toml", "eta_n"),
    ("unknown_scene.toml", "kind"),
    ("insertion_above_container.toml", "insertion_height_mm"),
    ("unknown_integrator.toml", "integrator"),
    ("density-in-g-per-cm3.toml", "density_g_per_cm3"),
    ("dt-in-ms.toml", "dt_ms"),
    ("heavy-damping-auto-dt.toml", "stability limit"),
    ("mu-too-large.toml", "mu"),
    ("negative-mu.toml", "mu"),
    ("restitution-below-least.toml", "0.1355"),
];

#[test]
fn bad_scene_profiles_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/dem");
    let listed = std::fs::read_dir(&corpus)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "toml")
        })
        .count();
    assert_eq!(listed, CORPUS.len(), "every corpus file has a case here");
    for (file, fragment) in CORPUS {
        let out = dir.path().join("out.json");
        let o = aggfab()
            .args(["pack", "--shape", "sphere", "--count", "10", "--profile"])
            .arg(corpus.join(file))
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{file}: one line: {err}");
        assert!(
            err.contains(fragment) && err.contains("fix:"),
            "{file}: {err}"
        );
        assert!(!out.exists(), "{file}: no output file");
    }
}

#[test]
fn bad_flags_fail_cleanly() {
    for args in [
        vec!["--shape", "sphere", "--count", "0"],
        vec!["--shape", "sphere", "--count", "10", "--dt=-1"],
        vec!["--shape", "sphere", "--count", "10", "--dt", "0.01"],
        vec!["--shape", "sphere", "--count", "10", "--dp", "nan"],
        vec!["--shape", "sphere", "--count", "10", "--threads", "0"],
        vec!["--shape", "tetrapod", "--count", "10", "--ar", "0.5"],
        vec!["--shape", "sphere", "--count", "10", "--dp", "200"],
    ] {
        let o = aggfab().arg("pack").args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("fix:") && err.trim().lines().count() == 1,
            "{args:?}: {err}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.ckpt");
    for (head, says) in [
        (&b"AGGFAB-DEM-CHECKPOINT v7\n"[..], "damaged or truncated"),
        (&b"AGGFAB-DEM-CHECKPOINT v6\n"[..], "older aggfab (v6"),
        (&b"AGGFAB-DEM-CHECKPOINT v5\n"[..], "older aggfab (v5"),
        (&b"AGGFAB-DEM-CHECKPOINT v4\n"[..], "older aggfab (v4"),
        (&b"AGGFAB-DEM-CHECKPOINT v3\n"[..], "older aggfab (v3"),
    ] {
        std::fs::write(&junk, [head, b"\x01\x02"].concat()).unwrap();
        let o = aggfab()
            .args(["pack", "--resume"])
            .arg(&junk)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(says), "{err}");
    }
}

#[test]
fn json_has_the_contract_keys() {
    let o = aggfab()
        .args([
            "pack",
            "--shape",
            "tetrapod",
            "--count",
            "12",
            "--threads",
            "1",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "bodies",
        "capsules",
        "steps",
        "simulated_s",
        "wall_s",
        "body_steps_per_s",
        "capsule_steps_per_s",
        "porosity",
        "porosity_core",
        "max_overlap_dp",
        "kinetic_energy_j",
    ] {
        assert!(
            v.get(key).is_some_and(|x| x.is_number()),
            "missing {key}: {v}"
        );
    }
    assert_eq!(v["bodies"], 12);
    assert_eq!(v["capsules"], 48);
    // 12 bodies = 2 batches of 9 and 3 at 0.11 s, plus settling.
    assert!(v["simulated_s"].as_f64().unwrap() > 0.11 + 0.2);
    assert!(v["max_overlap_dp"].as_f64().unwrap() < 0.3);
    // The pair counters: some listed pair-steps skipped as apart, never more than were listed.
    let listed = v["pair_steps_listed"].as_u64().unwrap();
    let skipped = v["pair_steps_skipped"].as_u64().unwrap();
    assert!(
        listed > 0 && skipped > 0 && skipped <= listed,
        "{listed} {skipped}"
    );
}

/// Runs a pour with checkpoints every 0.2 s, kills it (SIGKILL) after a checkpoint exists,
/// resumes, and compares with an uninterrupted run: the bodies and contacts are identical.
#[test]
fn killed_and_resumed_run_is_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "pack",
        "--shape",
        "sphere",
        "--count",
        "300",
        "--threads",
        "1",
        "--seed",
        "7",
    ];
    let full = dir.path().join("full.json");
    let o = aggfab().args(base).arg("-o").arg(&full).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let ckpt = dir.path().join("run.ckpt");
    let mut child = aggfab()
        .args(base)
        .arg("--checkpoint")
        .arg(&ckpt)
        .args(["--checkpoint-every", "0.2"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !ckpt.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no checkpoint written"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let finished_early = child.try_wait().unwrap().is_some();
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    assert!(
        !finished_early,
        "the run finished before it could be killed: make it longer"
    );

    let resumed = dir.path().join("resumed.json");
    let o = aggfab()
        .args(["pack", "--threads", "1", "--resume"])
        .arg(&ckpt)
        .arg("-o")
        .arg(&resumed)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a: serde_json::Value = serde_json::from_slice(&std::fs::read(&full).unwrap()).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(&resumed).unwrap()).unwrap();
    assert_eq!(a["stats"]["steps"], b["stats"]["steps"]);
    assert_eq!(a["bodies"], b["bodies"], "bodies differ after resume");
    assert_eq!(a["contacts"], b["contacts"], "contacts differ after resume");
    assert_eq!(a["stats"]["porosity"], b["stats"]["porosity"]);
}
