//! Fuzz target `torque_table`: see `dpend_fuzz::torque_table` (fuzz/src/lib.rs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| dpend_fuzz::torque_table(data));
