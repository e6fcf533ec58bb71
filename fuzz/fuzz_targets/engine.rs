#![no_main]
//! See `gyrofix_fuzz::engine` for what the input means and which invariants are checked.
libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrofix_fuzz::engine(data));
