//! Fuzz target `profiles`: arbitrary text as every kind of profile (furnace, material, printer, DEM scene).
//! The check itself is `checks::profiles` (fuzz/checks.rs), shared with tests/it/fuzz_regressions.rs.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::profiles::check(data));
