//! The Palabos deck: written, built, run under `mpirun -np 2` and read back, where Palabos is
//! installed (Debian's libplb-dev with MPI); skipped with the reason printed otherwise.

use super::support::flow::{sphere_packing, write};
use std::path::Path;
use std::process::{Command, Output};

fn aggfab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args(args)
        .output()
        .unwrap()
}

fn palabos_missing() -> Option<String> {
    if !Path::new("/usr/include/palabos/palabos3D.h").exists() {
        return Some(
            "Palabos headers (/usr/include/palabos, Debian libplb-dev) not installed".into(),
        );
    }
    for tool in ["mpicxx", "mpirun"] {
        if Command::new("which")
            .arg(tool)
            .output()
            .map(|o| !o.status.success())
            .unwrap_or(true)
        {
            return Some(format!(
                "{tool} not found (Debian libopenmpi-dev / openmpi-bin)"
            ));
        }
    }
    None
}

/// Builds the deck's program once per version of its source and keeps it in the test target
/// directory: compiling Palabos's headers takes minutes, the run seconds.
fn cached_program(deck: &Path) -> std::path::PathBuf {
    let src = std::fs::read(deck.join("permeability.cpp")).unwrap();
    let build = std::fs::read(deck.join("build.sh")).unwrap();
    let key = blake3::hash(&[src, build].concat()).to_hex()[..16].to_string();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("palabos-{key}"));
    let exe = dir.join("permeability");
    if !exe.exists() {
        let staging = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
        for f in ["permeability.cpp", "build.sh"] {
            std::fs::copy(deck.join(f), staging.path().join(f)).unwrap();
        }
        let o = Command::new("bash")
            .arg(staging.path().join("build.sh"))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "build.sh failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(staging.path().join("permeability"), &exe).unwrap();
    }
    exe
}

/// aggfab's k and Palabos's on the identical lattice (TRT at Λ = 3/16 both; Palabos fixes
/// ω⁻ = 1.1, aggfab picks τ⁺ for speed: the steady state is Λ's). Measured within 0.1 % on
/// this section (docs/flow.md); 1 % bounds it with margin for the two solvers' different
/// pressure faces and convergence stops.
#[test]
fn a_small_deck_runs_under_mpirun_and_reads_back_next_to_aggfab() {
    if let Some(why) = palabos_missing() {
        eprintln!("skipped: {why}");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("spheres.json");
    write(&sphere_packing(), &p);
    let ps = p.to_str().unwrap();
    let deck = dir.path().join("deck");
    let common = [
        "--section-mm",
        "5,30",
        "--dx-mm",
        "1",
        "--tolerance",
        "1e-5",
    ];
    let mut args = vec!["flow", ps, "--palabos-deck", deck.to_str().unwrap()];
    args.extend(common);
    let o = aggfab(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "geometry.dat",
        "params.txt",
        "permeability.cpp",
        "build.sh",
        "run.sh",
        "manifest.json",
        "README.txt",
    ] {
        assert!(deck.join(f).is_file(), "{f}");
    }
    std::fs::copy(cached_program(&deck), deck.join("permeability")).unwrap();
    let run = Command::new("bash")
        .arg(deck.join("run.sh"))
        .env("NP", "2")
        .env("OVERSUBSCRIBE", "1")
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "run.sh: {}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let back = aggfab(&[
        "flow",
        ps,
        "--from-palabos",
        deck.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        back.status.success(),
        "{}",
        String::from_utf8_lossy(&back.stderr)
    );
    let pal: serde_json::Value = serde_json::from_slice(&back.stdout).unwrap();
    assert!(
        pal["flow"]["run"]["solver"]
            .as_str()
            .unwrap()
            .contains("2 MPI ranks")
    );
    let mut args = vec!["flow", ps, "--json"];
    args.extend(common);
    let own: serde_json::Value = serde_json::from_slice(&aggfab(&args).stdout).unwrap();
    let (kp, ka) = (
        pal["permeability_m2"].as_f64().unwrap(),
        own["permeability_m2"].as_f64().unwrap(),
    );
    assert!(
        (kp / ka - 1.0).abs() < 0.01,
        "Palabos {kp:e} vs aggfab {ka:e}"
    );
    // The geometric half of the report is aggfab's in both.
    assert_eq!(pal["porosity"], own["porosity"]);
    assert_eq!(pal["fluid_nodes"], own["fluid_nodes"]);
    // Another packing is refused against this deck.
    let other = dir.path().join("other.json");
    let mut q = sphere_packing();
    q.bodies.pop();
    write(&q, &other);
    let o = aggfab(&[
        "flow",
        other.to_str().unwrap(),
        "--from-palabos",
        deck.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("not the packing the deck was written for")
    );
}
