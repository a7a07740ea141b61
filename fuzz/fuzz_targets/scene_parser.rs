//! Fuzz target `scene_parser`: arbitrary text into the `aggfab run` scene parser and its preflight.
//! The check itself is `checks::scene_parser` (fuzz/checks.rs), shared with tests/it/fuzz_regressions.rs.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::scene_parser::check(data));
