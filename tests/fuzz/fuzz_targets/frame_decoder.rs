//! Arbitrary bytes into the frame decoder and the replay loop
//! ([`vinepilot_tests::fuzz::frame_decoder`]).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vinepilot_tests::fuzz::frame_decoder(data));
