//! Arbitrary event streams into the navigator, through the wire
//! ([`vinepilot_tests::fuzz::navigator`]).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vinepilot_tests::fuzz::navigator(data));
