//! Demo-set JSON documents (SPEC §9) through the loader.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| btr_fuzz::demo_set_json(data));
