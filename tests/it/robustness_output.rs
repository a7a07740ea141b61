//! Output safety under SIGKILL (issue 7): runs are killed many times at random moments — and on
//! purpose while the output is being written — and afterwards
//! - the final output path holds either nothing, the previous complete file, or the complete new
//!   one, byte for byte: never a partial or corrupt file;
//! - any other file in the output directory is a hidden temporary `.<name>.aggfab-tmp-<pid>` of
//!   `aggfab::output::write_atomic`, and the next complete run removes it;
//! - inputs are byte-identical to what they were;
//! - DEM checkpoints stay readable through every kill, and a chain of killed-and-resumed runs ends
//!   bit-identical to an uninterrupted one (one kill: `tests/it/dem_cli.rs`,
//!   `killed_and_resumed_run_is_bit_identical`).
//!
//! The moments come from a generator seeded by the clock; the seed is in every failure message.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn aggfab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_aggfab"))
}

/// SplitMix64: enough randomness for kill moments, no dependency.
struct Rng(u64);

impl Rng {
    fn from_clock() -> Rng {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap();
        Rng(t.as_nanos() as u64)
    }
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn run_ok(cmd: &mut Command) -> Duration {
    let t0 = Instant::now();
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    t0.elapsed()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

/// Is `name` a temporary of `write_atomic` for the output `target`?
fn is_temporary(name: &str, target: &str) -> bool {
    name.strip_prefix(&format!(".{target}.aggfab-tmp-"))
        .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
}

/// Checks the directory after a kill. `allowed` are the complete contents the output may have;
/// `keep` are the other files that must be there unchanged (inputs). Returns whether a
/// temporary of the output was left (the kill landed inside the write).
fn check_after_kill(
    dir: &Path,
    target: &str,
    allowed: &[&[u8]],
    keep: &[(&str, &[u8])],
    what: &str,
) -> bool {
    let mut temporary = false;
    for name in names(dir) {
        if name == target {
            let got = std::fs::read(dir.join(&name)).unwrap();
            assert!(
                allowed.contains(&got.as_slice()),
                "{what}: {target} is neither the previous nor the complete new output ({} bytes)",
                got.len()
            );
        } else if is_temporary(&name, target) {
            temporary = true;
        } else if let Some((_, bytes)) = keep.iter().find(|(n, _)| *n == name) {
            assert!(
                std::fs::read(dir.join(&name)).unwrap() == *bytes,
                "{what}: the input {name} was modified"
            );
        } else {
            panic!("{what}: unexpected file {name} in the output directory");
        }
    }
    for (name, _) in keep {
        assert!(dir.join(name).exists(), "{what}: the input {name} is gone");
    }
    temporary
}

fn kill(mut child: Child) -> bool {
    let finished = child.try_wait().unwrap().is_some();
    let _ = child.kill(); // SIGKILL on Unix
    child.wait().unwrap();
    !finished
}

/// Waits until a temporary of `target` appears in `dir` (the write has begun) or the child has
/// exited; returns false in the second case.
fn wait_for_temporary(child: &mut Child, dir: &Path, target: &str, limit: Duration) -> bool {
    let t0 = Instant::now();
    loop {
        if names(dir).iter().any(|n| is_temporary(n, target)) {
            return true;
        }
        if child.try_wait().unwrap().is_some() || t0.elapsed() > limit {
            return false;
        }
        std::thread::sleep(Duration::from_micros(300));
    }
}

/// `aggfab shape --resolution fine --ascii -o part.stl` (a 39 MB file, written in ~0.1–0.3 s)
/// over a previous complete file: 12 kills at random moments of the run, 8 kills while the
/// temporary is being filled. The output is always the old or the new complete file.
#[test]
fn shape_output_killed_mid_write_is_the_old_or_the_new_file() {
    let mut rng = Rng::from_clock();
    let seed = rng.0;
    let args = |res: &str, out: &Path| {
        let mut c = aggfab();
        c.args(["shape", "tetrapod", "--resolution", res, "--ascii", "-o"])
            .arg(out)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        c
    };
    let reference = tempfile::tempdir().unwrap();
    let ref_path = reference.path().join("part.stl");
    let full = run_ok(&mut args("fine", &ref_path));
    let new = std::fs::read(&ref_path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("part.stl");
    run_ok(&mut args("coarse", &out));
    let old = std::fs::read(&out).unwrap();
    assert_ne!(old, new);

    let mut landed_in_write = 0;
    for k in 0..20 {
        let what = format!("seed {seed}, kill {k}");
        let mut child = args("fine", &out).spawn().unwrap();
        if k < 12 {
            std::thread::sleep(full.mul_f64(1.1 * rng.uniform()));
        } else if wait_for_temporary(&mut child, dir.path(), "part.stl", 20 * full) {
            // Somewhere inside the write (it takes a good part of the run: ~0.1–0.3 s).
            std::thread::sleep(full.mul_f64(0.2 * rng.uniform()));
        }
        let killed = kill(child);
        let temp = check_after_kill(dir.path(), "part.stl", &[&old, &new], &[], &what);
        if killed && temp {
            landed_in_write += 1;
        }
    }
    eprintln!("shape: seed {seed}, 20 kills, {landed_in_write} inside the write");
    assert!(
        landed_in_write >= 1,
        "seed {seed}: no kill landed inside a write, the test proved nothing"
    );
    // The next complete run writes the new file and removes the temporaries of the dead runs.
    run_ok(&mut args("fine", &out));
    assert_eq!(std::fs::read(&out).unwrap(), new);
    assert_eq!(names(dir.path()), vec!["part.stl".to_string()]);
}

/// `aggfab slice` on a 165 000-triangle mesh, killed 10 times, at random moments and as the
/// G-code's temporary appears: the input STL is untouched, the G-code is absent or complete.
#[test]
fn slice_killed_at_random_moments_leaves_the_input_untouched() {
    let mut rng = Rng::from_clock();
    let seed = rng.0;
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("tetrapod.stl");
    run_ok(
        aggfab()
            .args(["shape", "tetrapod", "--resolution", "fine", "-o"])
            .arg(&stl)
            .stdout(Stdio::null()),
    );
    let input = std::fs::read(&stl).unwrap();
    let reference = tempfile::tempdir().unwrap();
    let ref_out = reference.path().join("tetrapod.gcode");
    let slice = |out: &Path| {
        let mut c = aggfab();
        c.arg("slice")
            .arg(&stl)
            .arg("-o")
            .arg(out)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        c
    };
    let full = run_ok(&mut slice(&ref_out));
    // The G-code names its input, not its own path: the reference is the expected content.
    let new = std::fs::read(&ref_out).unwrap();
    let out = dir.path().join("tetrapod.gcode");
    let (mut in_write, mut finished) = (0, 0);
    for k in 0..10 {
        let what = format!("seed {seed}, kill {k}");
        let mut child = slice(&out).spawn().unwrap();
        if k % 2 == 0 {
            std::thread::sleep(full.mul_f64(rng.uniform()));
        } else {
            // The G-code is written in about a millisecond: kill as soon as it starts.
            wait_for_temporary(&mut child, dir.path(), "tetrapod.gcode", 20 * full);
        }
        let killed = kill(child);
        let temp = check_after_kill(
            dir.path(),
            "tetrapod.gcode",
            &[&new],
            &[("tetrapod.stl", &input)],
            &what,
        );
        in_write += (killed && temp) as usize;
        finished += (!killed) as usize;
    }
    eprintln!(
        "slice: seed {seed}, 10 kills, {in_write} inside the write, {finished} after the end"
    );
    run_ok(&mut slice(&out));
    assert_eq!(
        names(dir.path()),
        vec!["tetrapod.gcode".to_string(), "tetrapod.stl".to_string()]
    );
    assert_eq!(std::fs::read(&stl).unwrap(), input);
}

/// A DEM pour with checkpoints every 50 ms of wall time, killed at random moments and resumed
/// from the surviving checkpoint, four times over: every checkpoint left reads back, and the
/// chain ends bit-identical to the uninterrupted run.
#[test]
fn dem_checkpoints_survive_repeated_kills_and_the_chain_resumes_bit_identically() {
    let mut rng = Rng::from_clock();
    let seed = rng.0;
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "pack",
        "--shape",
        "sphere",
        "--count",
        "150",
        "--threads",
        "1",
        "--seed",
        "11",
    ];
    let full_json = dir.path().join("full.json");
    let full = run_ok(aggfab().args(base).arg("-o").arg(&full_json));
    let ckpt = |i: usize| dir.path().join(format!("run{}.ckpt", i % 2));
    let out = dir.path().join("resumed.json");
    // `from`: the checkpoint this leg resumes from (None: a fresh start).
    let mut from: Option<PathBuf> = None;
    let mut kills = 0;
    let mut leg = 0;
    while kills < 4 {
        let what = format!("seed {seed}, leg {leg}");
        let mut cmd = aggfab();
        match &from {
            None => cmd.args(base),
            Some(p) => cmd.args(["pack", "--threads", "1", "--resume"]).arg(p),
        };
        let child = cmd
            .arg("--checkpoint")
            .arg(ckpt(leg))
            .args(["--checkpoint-every", "0.05", "-o"])
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(full.mul_f64(0.05 + 0.15 * rng.uniform()));
        if !kill(child) {
            break; // this leg finished on its own: the output is complete
        }
        kills += 1;
        if out.exists() {
            break; // killed between the rename of its output and its exit: the output is whole
        }
        for name in names(dir.path()) {
            let p = dir.path().join(&name);
            if name.ends_with(".ckpt") {
                aggfab::dem::checkpoint::read(&p)
                    .unwrap_or_else(|e| panic!("{what}: {name} does not read back: {e}"));
            } else {
                assert!(
                    name == "full.json"
                        || is_temporary(&name, "run0.ckpt")
                        || is_temporary(&name, "run1.ckpt"),
                    "{what}: unexpected file {name}"
                );
            }
        }
        // Resume from this leg's checkpoint if it wrote one, else from the previous one.
        if ckpt(leg).exists() {
            from = Some(ckpt(leg));
            leg += 1;
        }
    }
    if !out.exists() {
        let mut cmd = aggfab();
        match &from {
            None => cmd.args(base),
            Some(p) => cmd.args(["pack", "--threads", "1", "--resume"]).arg(p),
        };
        run_ok(cmd.arg("-o").arg(&out));
    }
    let a: serde_json::Value = serde_json::from_slice(&std::fs::read(&full_json).unwrap()).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let what = format!("seed {seed}, {kills} kills");
    eprintln!("dem: {what}, {leg} checkpoints resumed from");
    assert_eq!(a["stats"]["steps"], b["stats"]["steps"], "{what}");
    assert_eq!(
        a["bodies"], b["bodies"],
        "{what}: bodies differ after the resumes"
    );
    assert_eq!(a["contacts"], b["contacts"], "{what}: contacts differ");
}

/// Every file under `dir`, relative path → bytes.
fn tree(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if let Ok(bytes) = std::fs::read(&p) {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().to_string();
                out.insert(rel, bytes);
            }
        }
    }
    out
}

/// `aggfab run` (shape → slice → thermal → compensate, 3–4 s on a 2-core machine) killed at
/// random moments, every other time with `--force` (finished stages are then replaced), 14 times
/// or more until at least 4 kills have landed inside a run (a run without `--force` over a
/// finished cache ends in milliseconds, so only about half the starts can be caught): after
/// each kill the scene file is untouched, every published output and every finished stage
/// directory (one holding `result.json`) is byte for byte what the completed run ends with, and
/// anything else is a temporary (`.<name>.aggfab-tmp-<pid>` at the top, `.<stage>-….tmp-…` in
/// the cache) that the completed run removes.
#[test]
fn run_killed_at_random_moments_leaves_only_complete_outputs_and_stages() {
    let mut rng = Rng::from_clock();
    let seed = rng.0;
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    let scene_text = "goals = [\"stl\", \"gcode\", \"thermal\", \"compensated_stl\"]\n[part]\nshape = \"tetrapod\"\n";
    std::fs::write(&scene, scene_text).unwrap();
    let out = dir.path().join("out");
    // `aggfab run` of the scene into `dir` (stderr kept for `run_ok`'s message).
    let run_into = |dir: &Path, force: bool| {
        let mut c = aggfab();
        c.arg("run").arg(&scene).arg("--out").arg(dir);
        if force {
            c.arg("--force");
        }
        c.stdout(Stdio::null());
        c
    };
    let run = |force: bool| {
        let mut c = run_into(&out, force);
        c.stderr(Stdio::null());
        c
    };
    let published = [
        "part.stl",
        "part.gcode",
        "thermal.csv",
        "thermal.svg",
        "part-compensated.stl",
        "summary.json",
    ];
    // Complete runs for the timing (in a scratch directory, so the kills start from nothing).
    let scratch = tempfile::tempdir().unwrap();
    let cold = run_ok(&mut run_into(scratch.path(), false));
    // A second, forced run: the first may be slowed by a cold page cache or by the tests beside
    // it, and a draw scaled to a slow run lands mostly after the run has ended.
    let warm = run_ok(&mut run_into(scratch.path(), true));
    let full = cold.min(warm);
    let mut seen: Vec<(String, std::collections::BTreeMap<String, Vec<u8>>)> = Vec::new();
    let mut killed_runs = 0;
    let mut k = 0;
    while k < 14 || (killed_runs < 4 && k < 60) {
        let what = format!("seed {seed}, kill {k}");
        k += 1;
        let child = run(k % 2 == 0).spawn().unwrap();
        std::thread::sleep(full.mul_f64(1.2 * rng.uniform()));
        killed_runs += kill(child) as usize;
        assert_eq!(
            std::fs::read_to_string(&scene).unwrap(),
            scene_text,
            "{what}"
        );
        if !out.exists() {
            continue;
        }
        for name in names(&out) {
            if name == ".aggfab-cache" {
                continue;
            }
            assert!(
                published.contains(&name.as_str())
                    || published.iter().any(|p| is_temporary(&name, p)),
                "{what}: unexpected file {name} in the output directory"
            );
        }
        let cache = out.join(".aggfab-cache");
        if cache.exists() {
            for name in names(&cache) {
                let p = cache.join(&name);
                if name.starts_with('.') {
                    assert!(
                        name.contains(".tmp-"),
                        "{what}: unexpected {name} in the cache"
                    );
                } else if p.join("result.json").is_file() {
                    seen.push((format!(".aggfab-cache/{name}"), tree(&p)));
                } else {
                    panic!("{what}: stage directory {name} without its result.json");
                }
            }
        }
        let top: std::collections::BTreeMap<String, Vec<u8>> = published
            .iter()
            .filter(|p| **p != "summary.json")
            .filter_map(|p| std::fs::read(out.join(p)).ok().map(|b| (p.to_string(), b)))
            .collect();
        seen.push((String::new(), top));
        if let Ok(s) = std::fs::read(out.join("summary.json")) {
            serde_json::from_slice::<serde_json::Value>(&s)
                .unwrap_or_else(|e| panic!("{what}: summary.json is not whole: {e}"));
        }
    }
    eprintln!("run: seed {seed}, {k} starts, {killed_runs} killed before they finished");
    assert!(
        killed_runs >= 4,
        "seed {seed}: too few kills landed inside a run"
    );
    run_ok(&mut run(false));
    let mut left = names(&out);
    left.retain(|n| n != ".aggfab-cache");
    let mut want: Vec<String> = published.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(
        left, want,
        "seed {seed}: temporaries left after a completed run"
    );
    let cache = out.join(".aggfab-cache");
    assert!(
        names(&cache).iter().all(|n| !n.starts_with('.')),
        "seed {seed}"
    );
    for (prefix, files) in &seen {
        let base = if prefix.is_empty() {
            out.clone()
        } else {
            out.join(prefix)
        };
        if !base.exists() {
            continue; // a stage directory superseded since (none here: the scene never changes)
        }
        for (rel, bytes) in files {
            let now = std::fs::read(base.join(rel))
                .unwrap_or_else(|e| panic!("seed {seed}: {prefix}/{rel} gone: {e}"));
            assert!(
                &now == bytes,
                "seed {seed}: {prefix}/{rel} seen after a kill differs from the completed run's"
            );
        }
    }
}
