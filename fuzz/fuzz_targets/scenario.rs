//! Fuzz target `scenario`: see `dpend_fuzz::scenario` (fuzz/src/lib.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| dpend_fuzz::scenario(data));
