//! The HTML report opens in a real browser (issue 6): headless Chromium renders it, the DOM it
//! builds has every section, and it takes a screenshot. Skips (with a line) where Chromium is
//! not installed (`apt install chromium`); scripts/report_check.sh is the same check by hand.

use std::path::Path;
use std::process::Command;

fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| {
            Command::new(b)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
}

fn headless(bin: &str, profile: &Path, extra: &[&str], page: &Path) -> std::process::Output {
    Command::new("timeout")
        .arg("120")
        .arg(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap()
}

#[test]
fn the_report_renders_in_headless_chromium() {
    let Some(bin) = chromium() else {
        eprintln!("chromium not installed: the browser check is skipped (apt install chromium)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "goals = [\"report\"]\nfidelity = \"fast\"\n[part]\nshape = \"tetrahedron\"\ndp_mm = 3.0\nedge_mm = 20.0\n\
[packing]\nscene = \"compress\"\ncount = 60\n[verdict]\ndesign_load_kpa = 700.0\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_aggfab"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let page = out.join("report.html");
    let profile = dir.path().join("chromium-profile");
    let dom = headless(bin, &profile, &["--dump-dom"], &page);
    assert!(
        dom.status.success(),
        "{}",
        String::from_utf8_lossy(&dom.stderr)
    );
    let html = String::from_utf8_lossy(&dom.stdout);
    for section in [
        "Part",
        "Print (G-code)",
        "Furnace",
        "Compensation",
        "Packing",
        "Verdict",
    ] {
        assert!(html.contains(section), "rendered DOM lacks {section}");
    }
    assert!(
        html.matches("<svg").count() >= 5,
        "figures missing from the rendered page"
    );
    let png = dir.path().join("report.png");
    let shot = headless(
        bin,
        &profile,
        &[
            "--window-size=1200,3000",
            &format!("--screenshot={}", png.display()),
        ],
        &page,
    );
    assert!(
        shot.status.success(),
        "{}",
        String::from_utf8_lossy(&shot.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert!(
        bytes.len() > 50_000 && bytes.starts_with(b"\x89PNG"),
        "screenshot of {} bytes",
        bytes.len()
    );
}
