//! Fuzz target `slicer`: arbitrary meshes and settings through the whole slicer and the G-code writer.
//! The check itself is `checks::slicer` (fuzz/checks.rs), shared with tests/it/fuzz_regressions.rs.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::slicer::check(data));
