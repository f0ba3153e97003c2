//! Fuzz target `protocol`: see `dpend_fuzz::protocol` (fuzz/src/lib.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| dpend_fuzz::protocol(data));
