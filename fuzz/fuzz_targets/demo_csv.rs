//! Demonstration CSV text (SPEC §9), and the same bytes as an observation log.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| btr_fuzz::demo_csv(data));
