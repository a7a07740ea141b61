//! Shared helpers of the integration tests.

pub mod flow;

use std::process::Command;

/// Makes a Python module available to the independent-reader checks: imports it, and where
/// that fails installs the pinned requirement with pip (PyPI is reachable on the project's
/// machines), so `cargo test --release` on a fresh machine needs no manual step. Returns
/// whether the module imports (false only where python3 or pip are missing or pip fails).
pub fn python_module(module: &str, requirement: &str) -> bool {
    let imports = || {
        Command::new("python3")
            .args(["-c", &format!("import {module}")])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if imports() {
        return true;
    }
    eprintln!("python3 module {module} missing: installing {requirement} with pip");
    let _ = Command::new("python3")
        .args(["-m", "pip", "install", "--quiet", requirement])
        .status();
    imports()
}
