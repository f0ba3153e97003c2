//! Fuzz target `npy`: see `dpend_fuzz::npy` (fuzz/src/lib.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| dpend_fuzz::npy(data));
