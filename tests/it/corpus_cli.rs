//! Runs every case of the bad-input corpus (`tests/corpus/cases.toml`) through the CLI:
//! exit status 2, exactly one line on stderr naming the problem, no panic, no output file,
//! input untouched (issue 7).

use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    file: String,
    args: Vec<String>,
    expect: String,
    why: String,
}

#[derive(Deserialize)]
struct Cases {
    case: Vec<Case>,
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")
}

#[test]
fn every_corpus_case_is_refused_cleanly() {
    let manifest = std::fs::read_to_string(corpus_dir().join("cases.toml")).unwrap();
    let cases: Cases = toml::from_str(&manifest).unwrap();
    assert!(
        cases.case.len() >= 150,
        "the corpus lost cases: {}",
        cases.case.len()
    );
    let mut failures = Vec::new();
    for case in &cases.case {
        let input = corpus_dir().join(&case.file);
        assert!(input.is_file(), "missing corpus file {}", input.display());
        let before = std::fs::read(&input).unwrap();
        let scratch = tempfile::tempdir().unwrap();
        let out = scratch.path().join("out.file");
        let args: Vec<String> = case
            .args
            .iter()
            .map(|a| {
                a.replace("{file}", &input.display().to_string())
                    .replace("{out}", &out.display().to_string())
                    .replace("{dir}", &scratch.path().display().to_string())
                    .replace("{corpus}", &corpus_dir().display().to_string())
            })
            .collect();
        let result = Command::new(env!("CARGO_BIN_EXE_aggfab"))
            .args(&args)
            .current_dir(scratch.path())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&result.stderr).to_string();
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        let mut problems = Vec::new();
        if result.status.code() != Some(2) {
            problems.push(format!("exit status {:?}", result.status.code()));
        }
        if stderr.contains("panicked") {
            problems.push("panicked".to_string());
        }
        if lines.len() != 1 || !lines[0].starts_with("error:") {
            problems.push(format!("{} stderr lines", lines.len()));
        }
        if !stderr.to_lowercase().contains(&case.expect.to_lowercase()) {
            problems.push(format!("error does not mention '{}'", case.expect));
        }
        if out.exists() {
            problems.push("an output file was created".to_string());
        }
        let leftovers: Vec<_> = std::fs::read_dir(scratch.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        if !leftovers.is_empty() && !case.args.iter().any(|a| a.contains("{dir}")) {
            problems.push(format!(
                "files left in the working directory: {leftovers:?}"
            ));
        }
        if std::fs::read(&input).unwrap() != before {
            problems.push("the input was modified".to_string());
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{} ({}): {} — stderr: {}",
                case.file,
                case.why,
                problems.join(", "),
                stderr.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} corpus cases failed:\n{}",
        failures.len(),
        cases.case.len(),
        failures.join("\n")
    );
}
