//! Replays the fuzzers' kept inputs through the fuzz targets' own checks (`fuzz/checks.rs`,
//! included by path): every minimised crasher under `tests/fixtures/fuzz/<target>/` (fixed, so it
//! must pass now), every seed under `fuzz/seeds/<target>/`, and the repository fixtures that
//! `scripts/fuzz.sh` seeds the target with (the corpus, the profiles). A failure names the file.
//! New findings come from `scripts/fuzz.sh` (docs/robustness.md).

#[path = "../../fuzz/checks.rs"]
mod checks;

use std::path::{Path, PathBuf};

/// The extra seed folders of `scripts/fuzz.sh` (keep the two lists alike).
fn extra_seeds(target: &str) -> &'static [&'static str] {
    match target {
        "stl_reader" => &["tests/corpus/stl/refused", "tests/corpus/stl/repaired"],
        "profiles" => &[
            "profiles/furnace",
            "profiles/material",
            "profiles/printer",
            "profiles/scenes",
            "tests/corpus/thermal",
            "tests/corpus/dem",
        ],
        "scene_parser" => &["profiles/scenes", "tests/corpus/run", "tests/corpus/dem"],
        "capsule_json" => &["tests/corpus/shape"],
        _ => &[],
    }
}

fn inputs(target: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    let mut dirs = vec![
        root.join("tests/fixtures/fuzz").join(target),
        root.join("fuzz/seeds").join(target),
    ];
    dirs.extend(extra_seeds(target).iter().map(|d| root.join(d)));
    for dir in dirs {
        if let Ok(entries) = std::fs::read_dir(&dir) {
            files.extend(
                entries
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.is_file() && p.extension().is_none_or(|x| x != "md")),
            );
        }
    }
    files.sort();
    files
}

/// Runs `check` on every kept input of `target`; returns how many ran.
fn replay(target: &str, check: fn(&[u8])) -> usize {
    let files = inputs(target);
    let mut failed = Vec::new();
    for f in &files {
        let data = std::fs::read(f).unwrap();
        if std::panic::catch_unwind(|| check(&data)).is_err() {
            failed.push(f.display().to_string());
        }
    }
    assert!(failed.is_empty(), "{target}: findings again on {failed:?}");
    files.len()
}

#[test]
fn stl_reader_regressions() {
    assert!(replay("stl_reader", checks::stl_reader::check) >= 10);
}

#[test]
fn scene_parser_regressions() {
    assert!(replay("scene_parser", checks::scene_parser::check) >= 30);
}

#[test]
fn slicer_regressions() {
    assert!(
        replay("slicer", checks::slicer::check) >= 3,
        "the slicer seeds are gone"
    );
}

#[test]
fn profiles_regressions() {
    assert!(replay("profiles", checks::profiles::check) >= 20);
}

#[test]
fn capsule_json_regressions() {
    assert!(replay("capsule_json", checks::capsule_json::check) >= 2);
}
