//! Fuzz target `side_file`: see `dpend_fuzz::side_file` (fuzz/src/lib.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| dpend_fuzz::side_file(data));
