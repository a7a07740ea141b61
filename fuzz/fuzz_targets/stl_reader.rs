//! Fuzz target `stl_reader`: arbitrary bytes into the STL reader (binary and ASCII) and the mesh checks.
//! The check itself is `checks::stl_reader` (fuzz/checks.rs), shared with tests/it/fuzz_regressions.rs.
#![no_main]

#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::stl_reader::check(data));
