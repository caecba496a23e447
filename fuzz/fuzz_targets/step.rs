//! Replay steps with arbitrary observations on arbitrary small models (the bytes
//! decode to a `btr_fuzz::StepInput`).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| btr_fuzz::step_bytes(data));
