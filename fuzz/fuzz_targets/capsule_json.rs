//! Fuzz target `capsule_json`: arbitrary bytes as a custom capsule file, then meshing and measuring.
//! The check itself is `checks::capsule_json` (fuzz/checks.rs), shared with tests/it/fuzz_regressions.rs.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::capsule_json::check(data));
