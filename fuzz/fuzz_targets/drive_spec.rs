//! Fuzz target `drive_spec`: see `dpend_fuzz::drive_spec` (fuzz/src/lib.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| dpend_fuzz::drive_spec(data));
